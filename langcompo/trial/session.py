"""A live scene of a trained run, prompted step by step (``langcompo trial`` and ``langcompo shell``);
every step is one episode of the pipeline's episode runner, judged on the instances its prompts name.

A task whose env holds extra objects keeps one multi-object scene that carries on from step to
step; any other task's scene is its own layout, which every step after the first starts from
afresh (:func:`~langcompo.trial.objects.holds_extra_objects`)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from langcompo.config import Config, check
from langcompo.errors import LangcompoError
from langcompo.io import BackgroundWriter
from langcompo.pipeline import (
    ExecutionInterrupted,
    Generation,
    Observation,
    Run,
    RunPlanner,
    run_episode,
    write_generation,
    write_video,
)
from langcompo.segment.base import SegmentationResult, Segmenter
from langcompo.segment.instances import one_per_prompt
from langcompo.sim.layout import Layout, ObjectEntry, layout_objects, sample_layouts, scene_layout
from langcompo.sim.objects import InstanceSet, load_instances
from langcompo.sim.runtime import make_task_env
from langcompo.sim.spec import TaskSpec
from langcompo.trial.judge import Verdict, judge_own_scene, judge_placement, placed_pairs
from langcompo.trial.objects import (
    SceneObject,
    holds_extra_objects,
    mask_object,
    named_objects,
    named_resolver,
    scene_objects,
)
from langcompo.trial.script import SceneScript, StepScript, TrialScript
from langcompo.trial.video import ReplayRenderer, sim_state


def trial_layout(spec: TaskSpec, instances: InstanceSet, objects: tuple[ObjectEntry, ...] | list[ObjectEntry],
                 seed: int, split: str = "unseen") -> Layout:
    """The layout of a scene: of its listed ``objects`` (:func:`scene_layout`), or with none the
    task's own layout that ``seed`` draws from ``split``. A task whose env builds only its own
    objects takes no extra ones: listing them is a one-line LangcompoError."""
    if not objects:
        return sample_layouts(spec, instances, 1, split, seed)[0]
    layout = scene_layout(spec, instances, objects, seed, split)
    if layout.distractors and not holds_extra_objects(spec):
        extra = ", ".join(p.instance for p in layout.distractors)
        raise LangcompoError(f"task {spec.name} builds only its own objects ({', '.join(spec.slot_names)}); "
                             f"its scene cannot hold {extra}")
    return layout


def step_seed(scene_seed: int, index: int) -> int:
    """The latent-search seed of step ``index`` of a scene: one seed per scene, passed down."""
    return int(np.random.SeedSequence([scene_seed, index]).generate_state(1)[0])


@dataclass
class VideoConfig(Config):
    """What a step's rollout.mp4 costs: the session's video camera and frames.

    With lavapipe a 384 px frame of the Panda costs about ten control steps (its visual meshes
    hold 135k triangles). One frame every ``frame_stride`` steps at ``size`` px, with the robot's
    render meshes clustered on a ``robot_cell`` grid (metres; 0 keeps the full meshes, see
    :mod:`langcompo.sim.lowpoly`), keeps the step interactive; the mp4 is written at
    ``30 / frame_stride`` fps so it plays at the same speed. ``frame_stride=1, size=384,
    robot_cell=0`` is what ``langcompo execute --video`` records. None of it touches the physics or
    the scene camera.
    """

    frame_stride: int = 3  # one video frame every so many control steps
    size: int = 256  # video frame side, pixels
    robot_cell: float = 0.01  # grid (metres) the robot's render meshes are clustered on; 0: full meshes

    def validate(self) -> None:
        check(self.frame_stride >= 1, "video frame_stride must be >= 1")
        check(16 <= self.size <= 2048, "video size must be in [16, 2048] px")
        check(0.0 <= self.robot_cell <= 0.05, "video robot_cell must be in [0, 0.05] m")

    @property
    def fps(self) -> float:
        return 30.0 / self.frame_stride


@dataclass
class StepResult:
    """One executed (or refused) step of a scene."""

    scene: int  # 1-based
    step: int  # 1-based within the scene
    prompts: list[str]
    segmenter: str
    seed: int
    found: list[bool]
    success: bool
    seconds: float
    error: str | None = None
    poses_before: dict[str, list[float]] = field(default_factory=dict)  # instance id -> [x, y, z]
    poses_after: dict[str, list[float]] = field(default_factory=dict)
    files: dict[str, str] = field(default_factory=dict)
    why: str | None = None  # the judge's reason for a failure of an executed step
    # of ``seconds``: plan_s, execute_s and, within it, frames_s (video frames rendered or their states kept)
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def all_found(self) -> bool:
        return all(self.found)

    def to_json(self) -> dict[str, Any]:
        return {
            "scene": self.scene, "step": self.step, "prompts": self.prompts, "segmenter": self.segmenter,
            "seed": self.seed,
            "found": self.found, "success": self.success, "seconds": round(self.seconds, 3),
            "error": self.error,
            "poses_before": self.poses_before, "poses_after": self.poses_after, "files": self.files,
            "why": self.why,
        }


@dataclass
class SceneRecord:
    """A scene as it was reset, and the steps run on it."""

    seed: int
    layout: Layout
    steps: list[StepResult] = field(default_factory=list)
    listed: bool = True  # the layout came from listed objects (else: the task's own layout of the seed)
    interrupted: bool = False  # an execution was cut short: the scene's state is not replayable


class _Fixed:
    """A segmenter that answers with a result already computed for the same image and prompts."""

    def __init__(self, result: SegmentationResult) -> None:
        self.result = result

    def segment(self, image: np.ndarray, prompts: list[str]) -> SegmentationResult:
        return self.result


class TrialSession:
    """One live ManiSkill scene of a trained run, reset to layouts and prompted step by step.

    The env is made once; :meth:`reset` rebuilds its scene; :meth:`step` observes the *current*
    scene (the objects where the previous step left them; on a task's own scene, ``own_scene``,
    the scene's layout afresh from the second step on), segments it with the step's prompts,
    generates (Algorithm 1 search, then the temporal MoE), executes and judges the named instances
    (:mod:`langcompo.trial.judge`). With ``background`` the
    step's files (panel, video) are written on a worker thread after the step returns, the video
    rendered there from the states recorded during the execution, on a second env of the scene
    (:mod:`langcompo.trial.video`); :meth:`flush` waits for them, :meth:`close` too.
    """

    def __init__(
        self, run: Run, segmenter: str | None = None, instances_file: str | Path | None = None,
        split: str = "unseen", video: VideoConfig | None = None, background: bool = False,
    ) -> None:
        if run.config.perception != "segmenter":
            raise LangcompoError(f"{run.folder} was trained on rgb images with dataset masks; prompted "
                                 f"trials need a segmenter-trained run")
        self.own_scene = not holds_extra_objects(run.spec)
        roles = [s.role for s in run.spec.slots]
        if not self.own_scene and ("pick" not in roles or "place" not in roles):
            raise LangcompoError(f"task {run.task} has no pick and place slots to prompt")
        self.run = run
        self.spec: TaskSpec = run.spec
        self.instances_file = instances_file
        self.instances = load_instances(instances_file or self.spec.instances_path())
        self.split = split
        self.pick = roles.index("pick") if "pick" in roles else 0  # the slots a multi-object step judges
        self.place = roles.index("place") if "place" in roles else 0
        self._segmenters: dict[str, Any] = {}
        self.segmenter_name = self.set_segmenter(segmenter or run.config.segmenter)
        self._env: Any = None
        self._warming: threading.Thread | None = None
        self.video = video or VideoConfig()
        self.writer = BackgroundWriter() if background else None
        # with a background writer, videos are rendered after the result on a second env
        self.renderer = ReplayRenderer(self.spec, split, instances_file, self.video.size,
                                       self.video.robot_cell) if background else None
        self.scenes: list[SceneRecord] = []
        self.last_masks: tuple[list[str], np.ndarray] | None = None  # prompts and bool [N, H, W]

    # -- segmenters ------------------------------------------------------------------------------
    def set_segmenter(self, name: str) -> str:
        """Switch backend (built once and kept); an unknown one or missing weights is a LangcompoError."""
        from langcompo.segment.builder import build_segmenter, check_backend

        check_backend(name)
        if name != "oracle" and name not in self._segmenters:
            self._segmenters[name] = build_segmenter(name)
        self.segmenter_name = name
        return name

    def _segmenter(self, name: str, segmentation: np.ndarray) -> Segmenter:
        from langcompo.segment import build_segmenter

        if name == "oracle":  # ground truth of the instances a prompt names ("glass": the glass cup)
            return build_segmenter("oracle", segmentation=segmentation,
                                   resolve=named_resolver(self.env, self.spec))
        if name not in self._segmenters:
            self.set_segmenter(name)
        return self._segmenters[name]

    # -- scene -----------------------------------------------------------------------------------
    @property
    def env(self) -> Any:
        """The live env (made by the first :meth:`reset`); waits for a running :meth:`warm_up`."""
        if self._warming is not None:
            self._warming.join()
            self._warming = None
        return self._env

    def warm_up(self, video: bool = True) -> None:
        """Pay the process's one-off costs on a thread while the user types the first line.

        SAPIEN computes its BRDF lookup table at a process's first picture (20 s on lavapipe with
        2 loaded cores, whatever the camera), and torch imports its compiler stack at the first
        optimizer the search builds (5 s). The thread takes one scene picture, builds a throwaway
        optimizer and, with ``video``, makes the video env; every use of :attr:`env` waits for it,
        so nothing else touches the renderer meanwhile. The scene, the models and every seed are
        left as they were.
        """
        from langcompo.sim.envs import capture_scene

        env = self.env  # made by reset(); joins an earlier warm-up

        scene = self.scene

        def work() -> None:
            try:
                capture_scene(env)
                torch.optim.Adam([torch.zeros(1, requires_grad=True)])
                if video and self.renderer is not None:  # the video env, made and shown once
                    self.renderer.show(scene.layout, scene.seed).render()
            except Exception:  # noqa: BLE001 - the step that needs them raises the same error itself
                pass

        self._warming = threading.Thread(target=work, name="langcompo-warm-up", daemon=True)
        self._warming.start()

    @property
    def scene(self) -> SceneRecord:
        if not self.scenes:
            raise LangcompoError("no scene yet: reset one first")
        return self.scenes[-1]

    def reset(self, objects: tuple[ObjectEntry, ...] | list[ObjectEntry], seed: int) -> Layout:
        """Build a new scene from ``objects`` (drawn positions from ``seed``; none: the task's own
        layout of ``seed``) and start recording it."""
        layout = trial_layout(self.spec, self.instances, objects, seed, self.split)
        if self.env is None:
            self._env = make_task_env(self.spec, self.split, self.instances_file, render_size=self.video.size)
        self._reset_env(layout, seed)
        self.scenes.append(SceneRecord(seed, layout, listed=bool(objects)))
        return layout

    def _reset_env(self, layout: Layout, seed: int) -> None:
        self.env.reset(seed=seed, options={"layout": layout, "reconfigure": True})
        if self.video.robot_cell > 0 and self.renderer is None:  # cheaper frames rendered on this env
            from langcompo.sim.lowpoly import simplify_robot_visuals

            simplify_robot_visuals(self.env, self.video.robot_cell)
        self.last_masks = None

    def objects(self) -> list[SceneObject]:
        """The scene's objects as prompts name them (:func:`~langcompo.trial.objects.scene_objects`)."""
        return scene_objects(self.env)

    def object_poses(self) -> dict[str, list[float]]:
        """object id (an instance's; a stock task's slot name) -> world position [x, y, z]."""
        base = self.env.unwrapped
        listed = getattr(base, "objects", None)
        pairs = ([(inst.id, a) for inst, a in listed()] if listed is not None
                 else [(s.name, a) for s, a in zip(self.spec.slots, base.slot_actors)])
        return {name: [round(float(v), 5) for v in actor.pose.p[0].tolist()] for name, actor in pairs}

    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        """The scene camera now (robot hidden): rgb uint8 [H, W, 3], segmentation int32 [H, W]."""
        from langcompo.sim.envs import capture_scene

        return capture_scene(self.env)

    def segment(self, prompts: list[str], segmenter: str | None = None) -> tuple[np.ndarray,
                                                                                 SegmentationResult]:
        """Segment the current scene image with ``prompts``; remembers the masks for :meth:`scene`."""
        image, seg = self.observe()
        return image, self._segment(image, seg, list(prompts), segmenter or self.segmenter_name)

    def _segment(self, image: np.ndarray, seg: np.ndarray, prompts: list[str],
                 name: str) -> SegmentationResult:
        result = one_per_prompt(self._segmenter(name, seg)).segment(image, prompts)
        self.last_masks = (prompts, result.masks)
        return result

    def _judge(self, prompts: list[str], objects: list[SceneObject], segmentation: np.ndarray,
               masks: np.ndarray) -> Callable[[Any, Any], Verdict]:
        """The step's judge, ``judge(env, executed) -> Verdict``, from what was observed before it:
        the objects each prompt names, the object each mask is, and the pairs already placed."""
        named = [named_objects(p, objects, self.spec) for p in prompts]
        segmented = [mask_object(m, segmentation, objects) for m in masks]
        if self.own_scene:
            slots = sorted((o for o in objects if o.slot is not None), key=lambda o: o.slot)
            return lambda env, done: judge_own_scene(prompts, named, segmented, slots, bool(done.success))
        before = placed_pairs(self.env, objects)
        return lambda env, done: judge_placement(prompts, named, segmented, self.pick, self.place, before,
                                                 placed_pairs(env, objects))

    def step(self, prompts: list[str], segmenter: str | None = None, out_dir: Path | None = None,
             video: bool = False,
             on_plan: Callable[[StepResult, Generation], None] | None = None) -> StepResult:
        """Segment the current scene, generate and execute; the scene carries on from here.

        A prompt that matches nothing is answered (``found`` False, ``error`` set) without moving
        the robot. With ``out_dir`` the generation's files (panel.png, trajectory, masks) and, with
        ``video``, ``rollout.mp4`` are written there. ``on_plan(row, generation)`` is called once
        the trajectory is generated and before the robot moves (``row.files`` already names the
        panel). Ctrl-C (KeyboardInterrupt) during execution marks the scene interrupted and
        propagates.
        """
        from langcompo.sim import demos

        if len(prompts) != len(self.spec.slots):
            raise LangcompoError(
                f"task {self.spec.name} takes {len(self.spec.slots)} prompts, one per slot "
                f"({', '.join(self.spec.slot_names)}); got {len(prompts)}"
            )
        prompts = list(prompts)
        scene = self.scene
        name = segmenter or self.segmenter_name
        index = len(scene.steps) + 1
        seed = step_seed(scene.seed, index)
        t0 = time.perf_counter()
        if self.own_scene and scene.steps:  # the task's own scene: every step from its layout
            self._reset_env(scene.layout, scene.seed)
        before = self.object_poses()
        observed = demos.observe(self.env, self.spec)  # every scene camera, robot hidden
        image, seg = observed[0], observed[1]
        seg_result = self._segment(image, seg, prompts, name)
        # the further views, each segmented with the same prompts (the masks remembered are view 0's)
        view_results = [one_per_prompt(self._segmenter(name, v.segmentation)).segment(v.image, prompts)
                        for v in observed.views]
        row = StepResult(len(self.scenes), index, prompts, name, seed,
                         [bool(f) for f in seg_result.found], False, 0.0,
                         poses_before=before)
        objects = self.objects()
        judge = self._judge(prompts, objects, seg, seg_result.masks)
        verdicts: list[Verdict] = []

        def judged(env: Any, done: Any) -> bool:
            verdicts.append(judge(env, done))
            return verdicts[-1].success

        obs = Observation(image, seg, prompts, named_resolver(self.env, self.spec), views=observed.views)

        def planned(result: Generation) -> None:
            if out_dir is not None:
                row.files = {"panel": str(Path(out_dir) / "panel.png"),
                             "trajectory": str(Path(out_dir) / "trajectory.json")}
            if on_plan is not None:
                on_plan(row, result)

        record = video and out_dir is not None
        replay = record and self.renderer is not None  # keep the states, render them after the result
        try:
            episode = run_episode(self.env, self.spec,
                                  RunPlanner(self.run, name, _Fixed(seg_result),
                                             [_Fixed(r) for r in view_results]), obs, seed,
                                  judge=judged,
                                  record_video=record and not replay, frame_stride=self.video.frame_stride,
                                  on_plan=planned, capture=sim_state if replay else None)
        except ExecutionInterrupted:
            scene.interrupted = True
            raise
        if episode.not_found is not None:
            missing = ", ".join(repr(p) for p in seg_result.missing(prompts))
            row.error = f"no object found for prompt {missing} in the scene"
        else:
            row.success = episode.success
            row.why = verdicts[-1].reason if verdicts else None
            # written once the robot has stopped: drawn during the execution, the panel's 1.5 s of
            # matplotlib hold the interpreter that steps the simulation (measured by bench.shell)
            if out_dir is not None:
                self._write(write_generation, out_dir, episode.result, self.spec, image, prompts)
            if record:
                path = Path(out_dir) / "rollout.mp4"
                if replay:
                    self._write(self.renderer.write, path, scene.layout, scene.seed, episode.frames,
                                self.video.fps)
                else:
                    self._write(write_video, path, episode.frames, fps=self.video.fps)
                row.files["video"] = str(path)
        row.poses_after = self.object_poses()
        row.seconds = time.perf_counter() - t0
        row.timings = {"plan_s": episode.plan_seconds, "execute_s": episode.seconds - episode.plan_seconds,
                       "frames_s": episode.render_seconds}
        scene.steps.append(row)
        return row

    def _write(self, write: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
        """Run a file writer now, or on the background thread."""
        if self.writer is None:
            write(*args, **kwargs)
        else:
            self.writer.submit(write, *args, **kwargs)

    def flush(self, wait: bool = True) -> None:
        """Wait until every file of the steps so far is written and raise a writer's error; with
        ``wait`` False only raise the error of one already finished."""
        if self.writer is not None:
            self.writer.flush() if wait else self.writer.check()

    def script(self, model: str | None = None) -> TrialScript:
        """The session so far as a trial script: each scene with its explicit layout and its steps."""
        scenes = tuple(
            SceneScript(layout_objects(s.layout) if s.listed else (),
                        tuple(StepScript(tuple(r.prompts), r.segmenter) for r in s.steps), s.seed)
            for s in self.scenes if s.steps
        )
        if not scenes:
            raise LangcompoError("nothing to save yet: no step has been run")
        segmenters = {st.segmenter for s in scenes for st in s.steps}
        default = segmenters.pop() if len(segmenters) == 1 else None
        if default is not None:
            scenes = tuple(SceneScript(s.objects, tuple(StepScript(st.prompts) for st in s.steps),
                                       s.seed) for s in scenes)
        return TrialScript(self.spec.name, scenes, model, default, scenes[0].seed, self.split)

    def close(self) -> None:
        """Write what is still pending and close the env."""
        try:
            if self.writer is not None:
                self.writer.close()
        finally:
            if self.renderer is not None:
                self.renderer.close()
            if self.env is not None:
                self.env.close()
                self._env = None
