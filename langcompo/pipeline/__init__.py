"""The glue, the only place the stages meet: ``train(task, dataset) -> Run``, ``Run.plan`` and the
one episode runner.

Generation::

    image + prompts --segment--> masks --colorize--> search(corners) --> z [N, d_z]
                    --MotionModel.generate--> Trajectory --> executor

Modules: ``config`` (the run configs), ``perception`` (images and scans into scene inputs,
observations, input files), ``run`` (the run folder and its generations), ``results`` (what a
generation returns), ``representation`` (the 2-D / 3-D difference), ``train`` (one training skeleton),
``inputs`` (what the motion model reads, by name), ``recipes`` (the named training recipes),
``outputs`` (files of generations),
``rollout`` (the episode runner, ``langcompo execute``), ``demo`` (``langcompo demo``).

May import: every stage package (``sim``, ``segment``, ``scene``, ``motion``) and the shared modules
(``config``, ``errors``, ``io``, ``types``, ``progress``, ``viz``); never ``evaluate``, ``trial``,
``shell`` or the CLI, which import it.
"""

from langcompo.pipeline.config import (
    PERCEPTIONS,
    RELABEL_CANDIDATES,
    RELABEL_THRESHOLD,
    TASK_IMAGE_SIZE,
    TASK_STRIDE,
    THREADS_ENV,
    VOLUME_SCENE_TRAIN,
    PipelineConfig,
    VolumePipelineConfig,
    torch_threads,
    with_recipe,
)
from langcompo.pipeline.demo import EXAMPLE, SHIPPED, run_demo
from langcompo.pipeline.outputs import (
    write_generation,
    write_scan_figure,
    write_video,
    write_volume_generation,
)
from langcompo.pipeline.perception import (
    Observation,
    Perceived,
    demo_oracle,
    demo_prompts,
    load_image,
    load_scan_file,
    observable_demos,
    oracle_resolver,
    perceive,
    scene_inputs,
    slot_prompts,
    slot_resolver,
    volume_inputs,
)
from langcompo.pipeline.recipes import DEFAULT_RECIPE, RECIPES, Recipe, recipe
from langcompo.pipeline.representation import (
    IMAGE,
    VOLUME,
    Representation,
    generate_from_scan,
    pipeline_config,
    representation_for,
    task_config,
)
from langcompo.pipeline.results import Generation, Result, VolumeResult
from langcompo.pipeline.rollout import (
    Episode,
    ExecutionInterrupted,
    Planned,
    Planner,
    RunPlanner,
    execute_many,
    observe_scene,
    reset_episode,
    run_episode,
    run_episodes,
    summarize,
)
from langcompo.pipeline.run import RUN_KIND, RUN_VERSION, Run
from langcompo.pipeline.train import train
from langcompo.segment.recipe import (
    SEGMENTER_EVAL_TASKS,
    SEGMENTER_FINETUNE,
    segmenter_eval_scenes,
    train_segmenter,
)
from langcompo.sim.runtime import make_task_env

__all__ = [
    "DEFAULT_RECIPE",
    "RECIPES",
    "Recipe",
    "recipe",
    "EXAMPLE",
    "IMAGE",
    "PERCEPTIONS",
    "RELABEL_CANDIDATES",
    "RELABEL_THRESHOLD",
    "RUN_KIND",
    "RUN_VERSION",
    "SEGMENTER_EVAL_TASKS",
    "SEGMENTER_FINETUNE",
    "SHIPPED",
    "TASK_IMAGE_SIZE",
    "TASK_STRIDE",
    "THREADS_ENV",
    "VOLUME",
    "VOLUME_SCENE_TRAIN",
    "Episode",
    "ExecutionInterrupted",
    "Generation",
    "Observation",
    "Perceived",
    "PipelineConfig",
    "Planned",
    "Planner",
    "Representation",
    "Result",
    "Run",
    "RunPlanner",
    "VolumePipelineConfig",
    "VolumeResult",
    "demo_oracle",
    "demo_prompts",
    "execute_many",
    "generate_from_scan",
    "load_image",
    "load_scan_file",
    "make_task_env",
    "observable_demos",
    "observe_scene",
    "oracle_resolver",
    "perceive",
    "pipeline_config",
    "representation_for",
    "task_config",
    "reset_episode",
    "run_demo",
    "run_episode",
    "run_episodes",
    "scene_inputs",
    "segmenter_eval_scenes",
    "slot_prompts",
    "slot_resolver",
    "summarize",
    "torch_threads",
    "train",
    "train_segmenter",
    "volume_inputs",
    "with_recipe",
    "write_generation",
    "write_scan_figure",
    "write_video",
    "write_volume_generation",
]
