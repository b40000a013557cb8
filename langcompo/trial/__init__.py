"""Scripted multi-object trials: the paper's multi-object, language-conditioned setting (Sec. V-B).

In the paper's real-robot Tasks 2 and 3 a scene holds several objects per category; a language
prompt per object slot ("tennis ball", "blue ball") selects the object to pick and the target, the
prompts give the segmentation masks and the colorized image (Sec. V-B, Fig. "perception
pipeline"), latent search (Algorithm 1) recovers the object latents from it, and the temporal MoE
(Sec. IV-D) generates the trajectory. Each trial performs three executions on one scene, each with
different prompts, and the scene carries on from one execution to the next.

This package scripts that protocol. A *trial script* (YAML) lists scenes; each scene lists its
objects and its steps; each step is one prompt per task slot. :class:`TrialSession` holds one live
ManiSkill scene and runs steps on it (``langcompo shell`` drives the same session interactively);
:func:`run_trial` plays a whole script and :func:`trial_command` is the ``langcompo trial`` command.

Trial script format::

    task: ball_in_box            # a task of tasks/ with a pick slot and a place slot
    model: runs/ball_in_box      # optional: a run folder (the command's --model overrides it)
    segmenter: oracle            # optional: embedded | grounded-sam | oracle (default: the run's)
    seed: 0                      # scene i uses seed + i unless it names its own
    split: unseen                # instances that ``count`` entries draw from (default unseen)
    scenes:
      - seed: 11                 # optional: this scene's seed (position draws, env reset, search)
        objects:                 # slot objects are the first of each slot's categories, in order
          - {instance: red_ball, x: -0.06, y: -0.12}   # an instance id (tasks/instances.yaml) ...
          - {instance: blue_ball}                      # ... its position drawn if x, y are absent
          - {category: box, count: 2}                  # or instances of a category drawn
        steps:                   # one prompt per task slot, in slot order
          - [red ball, blue box]
          - {prompts: [blue ball, green box], segmenter: embedded}   # a step may switch segmenter
          - put the white ball into the blue box   # or a plain-English instruction (one prompt per slot)

Drawn positions lie in the range of the task slot whose categories hold the object (objects of
other categories: the pick slot's range), widened by :attr:`SceneDrawConfig.margin` so that two
containers fit side by side, and never overlap (axis-aligned footprints plus a gap).

A step's success is judged on the *prompted* pair, not the task's slot actors: the prompts are
resolved to ground-truth objects (:func:`langcompo.pipeline.oracle_resolver`, whatever segmenter
made the masks) and the step succeeds when a named object that was not already placed on a named
target before the step rests placed on it afterwards (``placement_success``).

Modules: ``script`` (the format, its parser and writer), ``prompts`` (prompt sets), ``session``
(the live scene; each step is one episode of :func:`langcompo.pipeline.run_episode`), ``command``
(whole trials, the table, ``langcompo trial``). The scene geometry (listed objects placed without
overlap) is :func:`langcompo.sim.layout.scene_layout`.

May import: ``pipeline`` and the stage packages; never ``evaluate``, ``shell`` or the CLI.
"""

from langcompo.sim.layout import ObjectEntry, SceneDrawConfig, half_extent, layout_objects, scene_layout
from langcompo.trial.command import results_table, run_trial, step_summary, trial_command
from langcompo.trial.prompts import PROMPTS_DIR, PromptSet, load_prompt_set
from langcompo.trial.script import (
    SPLITS,
    SceneScript,
    StepScript,
    TrialScript,
    load_trial_script,
    parse_object,
    parse_trial_script,
    save_trial_script,
)
from langcompo.trial.session import SceneRecord, StepResult, TrialSession, VideoConfig, step_seed

__all__ = [
    "PROMPTS_DIR",
    "SPLITS",
    "ObjectEntry",
    "PromptSet",
    "SceneDrawConfig",
    "SceneRecord",
    "SceneScript",
    "StepResult",
    "StepScript",
    "TrialScript",
    "TrialSession",
    "VideoConfig",
    "half_extent",
    "layout_objects",
    "load_prompt_set",
    "load_trial_script",
    "parse_object",
    "parse_trial_script",
    "results_table",
    "run_trial",
    "save_trial_script",
    "scene_layout",
    "step_seed",
    "step_summary",
    "trial_command",
]
