"""Evaluation of the method against the paper's image-based baselines (Sec. V-A, Table I).

Model, data and runner are kept apart (as diffusion_policy does):

- :mod:`~langcompo.evaluate.baselines`: CNN-FiLM, CNN-CNMP, Diffusion Policy, DINO-FiLM models;
- :mod:`~langcompo.evaluate.policies`: every method (ours, ours w/o gating, the baselines) behind
  one ``plan(observation) -> generation`` interface, run by the pipeline's episode runner;
- :mod:`~langcompo.evaluate.data`: the shared training pools and unseen held-out sets;
- :mod:`~langcompo.evaluate.robustness`: incomplete masks, temporal warping, distractors;
- :mod:`~langcompo.evaluate.metrics`: MED on held-out demonstrations, success in ManiSkill;
- :mod:`~langcompo.evaluate.diagnose`: ``langcompo diagnose``, where a run's episodes fail (mask IoUs,
  grasp position and yaw, goal);
- :mod:`~langcompo.evaluate.jobs`: the sweep manifest, one idempotent folder per job;
- :mod:`~langcompo.evaluate.sweep`: local process pool or Ray backends;
- :mod:`~langcompo.evaluate.report`: Table I Markdown, JSON, data-efficiency plots (Fig. 7);
- :mod:`~langcompo.evaluate.methods`: the one registry of the evaluated methods.

May import: ``pipeline`` (ours, the episode runner) and the stage packages; never ``trial``,
``shell`` or the CLI.
"""
