"""ManiSkill tasks: task specs, object instances, layouts (the tasks' and multi-object scenes'),
envs, demonstrators, the executor, datasets, 3-D scans and segmentation renders.

May import: the shared modules (``config``, ``errors``, ``io``, ``progress``, ``types``); only
``segscenes`` imports ``segment`` (the sample type of its renders), inside its functions. Never
the glue (``pipeline``) or anything above it.
"""
