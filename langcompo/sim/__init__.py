"""ManiSkill tasks: task specs, object instances, layouts (the tasks' and multi-object scenes'),
envs and their cached ``pd_ee_pose`` arm controller, demonstrators, the executor, 3-D scans and
segmentation renders; the datasets they record are ``langcompo.data``'s.

May import: the shared modules (``config``, ``errors``, ``io``, ``progress``, ``types``) and ``data``; only
``segscenes`` imports ``segment`` (the sample type of its renders), inside its functions. Never
the glue (``pipeline``) or anything above it.
"""
