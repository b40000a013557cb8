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
        objects:                 # optional (absent: the task's own layout of the seed); slot
                                 # objects are the first of each slot's categories, in order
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

Tasks whose env builds only its own objects (ManiSkill's stock tasks, the paper's four tasks,
box_in_drawer: :func:`~langcompo.trial.objects.holds_extra_objects`) have no multi-object scenes:
their scenes list no objects, or just the slot objects, and every step starts from the scene's
layout afresh (the shell draws a fresh layout for each typed prompt).

A step's success is judged on the *named* instances, not their categories
(:mod:`langcompo.trial.judge`): each prompt is resolved to the ground-truth objects it names
("glass" is the glass cup, not any cup: :func:`~langcompo.trial.objects.named_objects`), each mask
must be one of them, and then on a multi-object scene the pick mask's object, not placed on the
place mask's object before the step, rests placed on it afterwards (``placement_success``); on a
task's own scene the masks must be the slot objects and the task's own success test must pass.

A task without a written prompt set or trial script gets one derived from its spec
(:func:`derive_prompt_set`, :func:`derive_trial_script`; ``langcompo trial TASK``).

Modules: ``script`` (the format, its parser and writer), ``prompts`` (prompt sets and derived
scripts), ``objects`` (what a prompt names in a scene), ``judge`` (the step judges), ``session``
(the live scene; each step is one episode of :func:`langcompo.pipeline.run_episode`), ``command``
(whole trials, the table, ``langcompo trial``). The scene geometry (listed objects placed without
overlap) is :func:`langcompo.sim.layout.scene_layout`.

May import: ``pipeline`` and the stage packages; never ``evaluate``, ``shell`` or the CLI.
"""

from langcompo.sim.layout import ObjectEntry, SceneDrawConfig, half_extent, layout_objects, scene_layout
from langcompo.trial.command import results_table, run_trial, step_summary, trial_command
from langcompo.trial.judge import Verdict, judge_own_scene, judge_placement
from langcompo.trial.objects import SceneObject, holds_extra_objects, named_objects, scene_objects
from langcompo.trial.prompts import (
    PROMPTS_DIR,
    PromptSet,
    derive_prompt_set,
    derive_trial_script,
    find_trial_script,
    load_prompt_set,
)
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
    "SceneObject",
    "SceneRecord",
    "SceneScript",
    "StepResult",
    "StepScript",
    "TrialScript",
    "TrialSession",
    "Verdict",
    "VideoConfig",
    "derive_prompt_set",
    "derive_trial_script",
    "find_trial_script",
    "half_extent",
    "holds_extra_objects",
    "judge_own_scene",
    "judge_placement",
    "layout_objects",
    "load_prompt_set",
    "load_trial_script",
    "named_objects",
    "parse_object",
    "parse_trial_script",
    "results_table",
    "run_trial",
    "save_trial_script",
    "scene_layout",
    "scene_objects",
    "step_seed",
    "step_summary",
    "trial_command",
]
