"""The Python API, re-exported by the package (``from langcompo import load_run, generate, execute``).

::

    run = load_run("tasks/models/ball_in_box")
    result = generate(run, "tasks/examples/ball_in_box/scene.png", instruction="put the ball in the box")
    outcome = execute(run, result, "tasks/examples/ball_in_box/scene.json")   # ManiSkill, outcome.success

Thin functions over the pipeline: :func:`load_run` is :meth:`Run.load`, :func:`generate` is what
``langcompo generate`` does (an image file or array, prompts or a sentence, the segmenter chosen as
the command chooses it) and returns :meth:`Run.generate`'s :class:`Result`; :func:`execute` runs a
generation in the ManiSkill scene its image was taken of, through the one executor. Closed-loop
episodes on simulated scenes (observe, segment, generate, execute) are
:func:`~langcompo.pipeline.rollout.execute_many`, ``langcompo execute``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from langcompo.errors import LangcompoError

if TYPE_CHECKING:
    from langcompo.pipeline.results import Generation, Result
    from langcompo.pipeline.run import Run
    from langcompo.segment.base import Segmenter
    from langcompo.sim.executor import ExecutionResult

ImageLike = str | Path | np.ndarray


def load_run(folder: str | Path, task: str | None = None) -> Run:
    """A trained run folder (``langcompo train``'s, or the shipped ``tasks/models/ball_in_box``).

    ``task``: the task it must be a model of. A missing, unfinished or stale run is a one-line
    :class:`~langcompo.errors.LangcompoError`.
    """
    from langcompo.pipeline.run import Run

    return Run.load(folder, task)


def _image(image: ImageLike, size: tuple[int, int]) -> np.ndarray:
    """uint8 [H, W, 3] at ``size`` from a file (resized if needed) or an array (which must be at it)."""
    from langcompo.pipeline.perception import load_image

    if isinstance(image, (str, Path)):
        return load_image(image, size)[0]
    array = np.asarray(image)
    if array.dtype != np.uint8 or array.shape != (*size, 3):
        raise LangcompoError(f"an image array must be uint8 [{size[0]}, {size[1]}, 3] (the model's camera), "
                             f"got {array.dtype} {list(array.shape)}")
    return array


def generate(
    run: Run,
    image: ImageLike,
    prompts: Sequence[str] | None = None,
    *,
    instruction: str | None = None,
    segmenter: str | Segmenter | None = None,
    views: Sequence[ImageLike] = (),
    seed: int = 0,
) -> Result:
    """A trajectory for a scene image and one prompt per slot, or a sentence (``instruction``).

    ``image``: a PNG/JPEG path (resized to the model's camera) or a uint8 [H, W, 3] array at its size.
    Neither prompts nor instruction: the task's default prompts. ``segmenter``: a backend name
    (``embedded``, ``grounded-sam``), an embedded weights folder or a built
    :class:`~langcompo.segment.base.Segmenter`; by default the run's own, or the shipped embedded one
    where the run's demonstrations were segmented by the simulator's ground truth (``oracle``).
    ``views``: the images of the task's further scene cameras, in its spec's order.
    The :class:`~langcompo.pipeline.results.Result` holds ``trajectory`` (mu, sigma [T, 7], gating
    [T, N]), ``poses()`` (positions, quaternions, gripper), the masks and the search's latents.
    """
    from langcompo.pipeline.perception import ViewImage

    if instruction is not None and prompts:
        raise LangcompoError("give prompts or an instruction, not both")
    if instruction is not None:
        from langcompo.segment.instruction import instruction_prompts

        prompts = instruction_prompts(run.spec, instruction)
    if run.volume:
        raise LangcompoError(f"{run.folder} is a 3-D model of {run.task}: generate from a scan "
                             "(langcompo.pipeline.generate_from_scan, `langcompo generate --scan`)")
    run.check_views(1 + len(views))
    rgb = _image(image, tuple(run.header["image_size"]))
    extra = [ViewImage(_image(v, (c.height, c.width))) for v, c in zip(views, run.spec.views)]
    if run.config.perception == "segmenter" and (segmenter is None or isinstance(segmenter, (str, Path))):
        from langcompo.segment import build_segmenter

        name = str(segmenter or ("embedded" if run.config.segmenter == "oracle" else run.config.segmenter))
        if name == "oracle":
            raise LangcompoError("the oracle segmenter needs the simulator's ground truth: use execute_many "
                                 "(`langcompo execute --segmenter oracle`)")
        segmenter = build_segmenter(name)
    return run.generate(rgb, list(prompts) if prompts else None, segmenter, seed=seed, views=extra)


def execute(run: Run, generation: Generation, scene: str | Path | Mapping[str, Any], *,
            video: bool = False) -> ExecutionResult:
    """Run ``generation``'s trajectory in ManiSkill, in the scene its image was taken of.

    ``scene``: a scene file as ``tasks/examples/ball_in_box/scene.json``, or its mapping: ``split``
    (the instances: train or unseen), ``seed`` and ``layout`` (a :class:`~langcompo.sim.layout.Layout`
    or its JSON). Returns the executor's result: ``success`` (the task's own ``evaluate()``),
    ``info``, and with ``video`` the rendered ``frames``.
    """
    from langcompo.io import read_json
    from langcompo.sim.executor import execute as execute_trajectory
    from langcompo.sim.executor import executor_config
    from langcompo.sim.layout import Layout
    from langcompo.sim.runtime import make_task_env

    meta = dict(scene) if isinstance(scene, Mapping) else read_json(Path(scene))
    if meta.get("task", run.task) != run.task:
        raise LangcompoError(f"the scene is of task {meta['task']}, the model of {run.task}")
    missing = [k for k in ("split", "seed", "layout") if k not in meta]
    if missing:
        raise LangcompoError(f"the scene lacks {', '.join(missing)}")
    layout = meta["layout"]
    if not isinstance(layout, Layout):
        layout = Layout.from_json(layout if isinstance(layout, str) else json.dumps(layout))
    env = make_task_env(run.spec, meta["split"])
    try:
        env.reset(seed=int(meta["seed"]), options={"layout": layout, "reconfigure": True})
        pos, quat, grip = generation.poses()
        return execute_trajectory(env, pos, quat, grip, executor_config(run.spec), record_video=video)
    finally:
        env.close()
