"""The one episode runner: observe -> plan (segment, search, generate) -> execute -> judge.

Every rollout goes through :func:`run_episode`: ``langcompo execute`` (:func:`execute_many`), the
demo, 3-D runs, trials and the shell (:class:`~langcompo.trial.session.TrialSession`), and the
evaluation's success (:func:`langcompo.evaluate.metrics.success_episodes`). A method enters only
through a :class:`Planner` (an observation in, a generation out). Each episode gives the same
:class:`Episode` and :meth:`Episode.row` whether it succeeded, failed, or a prompt matched nothing
(``not_found``: nothing was executed), with the seconds it took; :func:`summarize` is the summary.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from langcompo.io import write_json
from langcompo.pipeline.config import torch_threads
from langcompo.pipeline.perception import Observation, Resolver, oracle_resolver, slot_prompts, slot_resolver
from langcompo.pipeline.representation import representation_for
from langcompo.pipeline.results import Generation
from langcompo.pipeline.run import Run
from langcompo.segment.base import PromptNotFoundError, Segmenter
from langcompo.sim.layout import Layout
from langcompo.sim.objects import InstanceSet, load_instances
from langcompo.sim.runtime import make_task_env
from langcompo.sim.spec import TaskSpec
from langcompo.types import Trajectory

RESOLVERS = ("scene", "slots")


class Planner(Protocol):
    """A method as the runner sees it: one generation per observed scene."""

    def plan(self, obs: Observation, seed: int = 0) -> Generation: ...


@dataclass
class Planned:
    """A bare trajectory as a :class:`Generation` (methods that only predict a trajectory)."""

    trajectory: Trajectory
    timings: dict[str, float] = field(default_factory=dict)

    def poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        from langcompo.motion import trajectory_poses

        return trajectory_poses(self.trajectory)


class RunPlanner:
    """A trained :class:`Run` whose test images are segmented by ``segmenter`` (a backend name).

    ``oracle`` is built per observation from its ground truth and resolver; any other backend once
    (or passed in as ``shared``). Runs of the rgb perception use no segmenter; a 3-D run's scans take
    their slot boxes from the simulator (``oracle``, or its ``none``) or from a backend's masks of the
    scan cameras' images. ``shared_views``: the
    further views' segmenters where ``shared`` answers for view 0 alone (a result already computed
    for its image); otherwise every view is segmented as view 0 is.
    """

    def __init__(self, run: Run, segmenter: str | None = None, shared: Segmenter | None = None,
                 shared_views: list[Segmenter] | None = None) -> None:
        from langcompo.segment import build_segmenter

        self.run, self._shared_views = run, shared_views
        self.segmenter = segmenter or run.config.segmenter
        segments = run.config.perception == "segmenter" or (run.volume and self.segmenter != "none")
        if shared is None and segments and self.segmenter != "oracle":
            shared = build_segmenter(self.segmenter)
        self._shared = shared

    def segmenter_for(self, obs: Observation) -> Segmenter | None:
        """The segmenter of this observation (None for rgb runs)."""
        from langcompo.segment import build_segmenter

        if self.run.config.perception == "segmenter" and self.segmenter == "oracle" and self._shared is None:
            return build_segmenter("oracle", segmentation=obs.segmentation, resolve=obs.resolve)
        return self._shared

    def plan(self, obs: Observation, seed: int = 0) -> Generation:
        views = self._shared_views or [self.segmenter_for(obs.view(v)) for v in range(1, obs.num_views)]
        return self.run.plan(obs, self.segmenter_for(obs), seed, views)


class ExecutionInterrupted(KeyboardInterrupt):
    """Ctrl-C while the robot was executing: the scene is wherever the robot left it."""


@dataclass
class Episode:
    """One observed, planned and (unless a prompt matched nothing) executed episode."""

    seed: int
    prompts: list[str]
    success: bool
    seconds: float
    info: dict = field(default_factory=dict)  # the env's evaluate() after execution
    not_found: str | None = None  # why nothing was executed: the prompts that matched nothing
    result: Generation | None = None
    image: np.ndarray | None = None  # uint8 [H, W, 3], the image planned from
    frames: list[np.ndarray] = field(default_factory=list)
    tcp_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [S, 3] positions gone through
    plan_seconds: float = 0.0  # of ``seconds``: observation to generation (segment, search, generate)
    render_seconds: float = 0.0  # of ``seconds``: rendering video frames during the execution

    def row(self) -> dict[str, Any]:
        """The episode's row of a report: seed, success, seconds, the env's info, and not_found if set."""
        row = {"seed": self.seed, "success": bool(self.success), "seconds": self.seconds,
               **{k: v for k, v in self.info.items() if k != "success"}}
        if self.not_found is not None:
            row["not_found"] = self.not_found
        return row


def summarize(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The summary of episode rows: {"episodes", "successes", "success_rate"} (NaN with no rows)."""
    successes = int(sum(bool(r["success"]) for r in rows))
    return {"episodes": list(rows), "successes": successes,
            "success_rate": successes / len(rows) if rows else float("nan")}


def scene_resolver(env: Any, prompts: list[str], ids: np.ndarray, resolve: str = "scene") -> Resolver:
    """The ground-truth resolver of an observation's prompts.

    ``scene``: every visible object the prompt names (:func:`oracle_resolver`), on the task envs
    that list their objects; ManiSkill's stock tasks (PickCube, StackCube) list none, and there,
    as with ``slots``, prompt i names slot i's actor.
    """
    listed = getattr(env.unwrapped, "objects", None)
    if resolve == "scene" and listed is not None:
        return oracle_resolver(env)
    return slot_resolver(prompts, ids)


def observe_scene(
    env: Any, spec: TaskSpec, layout: Layout, instances: InstanceSet | None = None,
    prompts: list[str] | None = None,
    resolve: str = "scene",
) -> Observation:
    """The env's current scene (reset to ``layout``) as an :class:`Observation`; ``prompts`` default
    to the layout's slot prompts (``instances``: the instance set it was drawn from, default the spec's)."""
    from langcompo.sim.demos import observe

    instances = instances or load_instances(spec.instances_path())
    observed = observe(env, spec)
    image, seg, coarse, ids = observed
    prompts = list(prompts or slot_prompts(spec, [instances[p.instance].category for p in layout.slots]))
    capture = representation_for(spec).scan_capture(env, spec, ids)
    return Observation(image, seg, prompts, scene_resolver(env, prompts, ids, resolve), coarse, capture,
                       observed.views)


def run_episode(
    env: Any,
    spec: TaskSpec,
    planner: Planner,
    obs: Observation,
    seed: int = 0,
    judge: Callable[[Any, Any], bool] | None = None,
    record_video: bool = False,
    frame_stride: int = 1,
    on_plan: Callable[[Generation], None] | None = None,
    capture: Callable[[Any], Any] | None = None,
) -> Episode:
    """Plan from ``obs`` (the env's current scene), execute on ``env`` and judge the episode.

    A prompt that matches nothing ends the episode unexecuted, a failure with ``not_found`` set.
    ``judge(env, executed)`` decides success (default: the task's own ``evaluate()``). Ctrl-C
    during execution raises :class:`ExecutionInterrupted`. ``on_plan(generation)`` is called
    between planning and execution (the shell prints the generation's summary there);
    ``frame_stride``: with ``record_video``, one frame every so many control steps; ``capture(env)``
    takes the place of each frame (see :func:`~langcompo.sim.executor.execute`).
    """
    from langcompo.sim.executor import execute, executor_config

    t0 = time.perf_counter()
    try:
        with torch_threads():
            result = planner.plan(obs, seed=seed)
    except PromptNotFoundError as exc:
        return Episode(seed, list(obs.prompts), False, time.perf_counter() - t0, not_found=str(exc),
                       image=obs.image)
    planned = time.perf_counter() - t0
    if on_plan is not None:
        on_plan(result)
    pos, quat, grip = result.poses()
    try:
        done = execute(env, pos, quat, grip, executor_config(spec), record_video=record_video,
                       frame_stride=frame_stride, capture=capture)
    except KeyboardInterrupt as exc:
        raise ExecutionInterrupted() from exc
    success = bool(done.success) if judge is None else bool(judge(env, done))
    return Episode(seed, list(obs.prompts), success, time.perf_counter() - t0, info=done.info, result=result,
                   image=obs.image, frames=done.frames, tcp_pos=done.tcp_pos, plan_seconds=planned,
                   render_seconds=done.render_seconds)


def reset_episode(
    env: Any, spec: TaskSpec, seed: int, split: str, instances_file: str | Path | None = None,
    uniform: bool | None = None,
) -> Layout:
    """Reset ``env`` to the layout the seed draws from ``split``; returns the layout.

    ``uniform``: positions uniform in the slots' ranges even for the train split (novel
    configurations of the training objects; a single train-split layout is otherwise a range corner).
    """
    from langcompo.sim.layout import sample_layouts

    instances = load_instances(instances_file or spec.instances_path())
    layout = sample_layouts(spec, instances, 1, split, seed, uniform=uniform)[0]
    env.reset(seed=seed, options={"layout": layout, "reconfigure": True})
    return layout


def run_episodes(
    planner: Planner,
    spec: TaskSpec,
    seeds: Sequence[int],
    split: str,
    label: str,
    prompts: list[str] | None = None,
    instances_file: str | Path | None = None,
    uniform: bool | None = None,
    resolve: str = "scene",
    record_video: bool = False,
) -> tuple[dict[str, Any], Episode | None]:
    """Run ``planner`` on the scenes that ``seeds`` draw from ``split``, one env for all of them.

    Returns the :func:`summarize` of the episode rows and the last episode (its generation, image
    and frames, for writing files).
    """
    from langcompo.progress import progress_bar

    env = make_task_env(spec, split, instances_file)
    instances = load_instances(instances_file or spec.instances_path())
    rows: list[dict[str, Any]] = []
    last = None
    try:
        with progress_bar(label, len(seeds)) as advance:
            for seed in seeds:
                layout = reset_episode(env, spec, seed, split, instances_file, uniform)
                obs = observe_scene(env, spec, layout, instances, prompts, resolve)
                last = run_episode(env, spec, planner, obs, seed, record_video=record_video)
                rows.append(last.row())
                advance(1, success=float(np.mean([r["success"] for r in rows])))
    finally:
        env.close()
    return summarize(rows), last


def execute_many(
    run: Run,
    seeds: Sequence[int],
    split: str,
    prompts: list[str] | None = None,
    segmenter_name: str | None = None,
    instances_file: Path | None = None,
    video: Path | None = None,
    out_dir: Path | None = None,
    uniform: bool | None = None,
) -> dict[str, Any]:
    """``langcompo execute``: the run on the scenes of ``seeds``; one env and one segmenter for all.

    A single episode whose prompt matches nothing is a one-line error; over several it is a failed
    row. ``uniform``: uniform positions for the train split too (see :func:`reset_episode`). With
    ``out_dir`` one episode writes its generation there, several their ``results.json``.
    """
    from langcompo.pipeline.outputs import write_video

    seeds = list(seeds)
    planner = RunPlanner(run, segmenter_name)
    summary, last = run_episodes(planner, run.spec, seeds, split, f"execute {run.task}", prompts,
                                 instances_file,
                                 uniform, record_video=video is not None)
    if len(seeds) == 1 and last is not None and last.not_found is not None:
        raise PromptNotFoundError(last.not_found)
    report = {"task": run.task, "model": str(run.folder), "split": split,
              **({"uniform": True} if uniform else {}),
              "segmenter": planner.segmenter, "episodes": summary["episodes"],
              "successes": summary["successes"],
              "success_rate": summary["success_rate"]}
    if video is not None and last is not None:
        write_video(video, last.frames)
    if out_dir is not None:
        if len(seeds) == 1 and last is not None:
            run.representation.write_generation(out_dir, last.result, run.spec, last.image, last.prompts)
        else:
            write_json(Path(out_dir) / "results.json", report)
    return report
