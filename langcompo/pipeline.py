"""The only place the stages meet: ``train(task, dataset) -> Run`` and ``Run.generate(image, prompts)``.

Training (one run folder, resumable stage by stage)::

    Dataset --perceive--> SceneInputs --train_scene_model--> SceneModel
            --find_corner_sets/relabel--> Latents [K, L, N, d_z] --train_motion_model--> MotionModel

Generation::

    image + prompts --segment--> masks --colorize--> search(corners) --> z [N, d_z]
                    --MotionModel.generate--> Trajectory --> executor

Perception is either ``segmenter`` (the language-conditioned setting of the paper's tasks 2-3:
prompts -> masks -> colorized image, which makes unseen instances of a category look like the
demonstrated ones) or ``rgb`` (raw images with the dataset's coarse rectangle masks, the paper's
simulation setting).

Run folder layout::

    run.json               {"kind": "langcompo-run", "version", "task", "spec_digest", "config", ...}
    scene/                 the scene model checkpoint (config.json, weights.safetensors, metrics.json)
    relabel.safetensors    corner_<i> [C_i, d_z] per slot, z [K, L, N, d_z], errors [K, L]
    motion/                the motion model checkpoint
    metrics.json           what training measured; figures/ PNGs
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from safetensors.numpy import load_file, save_file

from langcompo.config import Config, check
from langcompo.errors import CheckpointError, LangcompoError
from langcompo.io import atomic_path, read_json, write_json
from langcompo.motion import (
    MotionModel,
    MotionTrainConfig,
    convex_mixes,
    proximity_scores,
    train_motion_model,
    trajectory_poses,
    write_gating_figure,
)
from langcompo.scene import (
    SceneModel,
    SceneModelConfig,
    SceneTrainConfig,
    SearchConfig,
    StageConfig,
    find_corner_sets,
    relabel,
    search,
    train_scene_model,
    write_scene_figure,
)
from langcompo.segment.colorize import colorize, slot_colors
from langcompo.segment.instances import one_per_prompt
from langcompo.sim.dataset import Dataset, load_dataset
from langcompo.sim.masks import coarse_mask
from langcompo.sim.objects import load_instances
from langcompo.sim.runtime import make_task_env
from langcompo.sim.spec import TaskSpec, load_task
from langcompo.types import Latents, SceneInputs, Trajectory

if TYPE_CHECKING:
    from langcompo.scene.volume import VolumeInputs

RUN_KIND = "langcompo-run"
# Torch threads for inference. Latent search is many small operations: on this 2-core machine one
# thread searched at 0.59 s per object under load where two threads took 3.2 s (bench/generate.py).
THREADS_ENV = "LANGCOMPO_THREADS"
RUN_VERSION = 1
PERCEPTIONS = ("segmenter", "rgb")


@contextmanager
def torch_threads() -> Iterator[None]:
    """Run the block on ``$LANGCOMPO_THREADS`` torch threads (default 1), restoring the setting."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(int(os.environ.get(THREADS_ENV, "1")))
    try:
        yield
    finally:
        torch.set_num_threads(before)


# Working resolution and search strides for the tasks' 128x128 camera images, by measurement on
# ball_in_box (20 training demonstrations, 50 unseen-instance scenes, oracle masks): 64x64 with
# stride 2 (the scene package's defaults, chosen on 64x64 synthetic scenes) succeeded 40/50, the
# ball being 4-5 px across; 96x96 with stride 2 succeeded 49/50 at 1.04 s per object; 96x96 with
# stride 3 succeeded 50/50 at 0.47 s per object.
TASK_IMAGE_SIZE = (96, 96)
TASK_STRIDE = 3
# Latent relabeling keeps L = 8 candidates per demonstration within 2x the best error (inference
# keeps 2 and uses the best). On pick_to_bowl (20 demonstrations, oracle masks, 50 scenes of seeds
# 1000-1049, not the reported ones) L = 2 succeeded 39/50 and 40/50 (two motion seeds), its grasps
# spread 0.75-0.91 cm in x, and a ball grasped ~1 cm short slips; L = 8 succeeded 48/50 and 47/50
# with a spread of 0.48-0.49 cm (`bench/relabel_candidates.py`, BENCHMARKS.md). ball_in_box went
# from 47/50 to 50/50 there, cup_on_paper stayed 50/50. Relabeling takes about a minute.
RELABEL_CANDIDATES = 8
RELABEL_THRESHOLD = 2.0


@dataclass
class PipelineConfig(Config):
    """Everything a training run is made of; stored in ``run.json``."""

    VERSION = 1

    perception: str = "segmenter"
    segmenter: str = "embedded"  # backend that segments the demonstration images
    scene_model: SceneModelConfig = field(default_factory=lambda: SceneModelConfig(image_size=TASK_IMAGE_SIZE))
    scene_train: SceneTrainConfig = field(default_factory=SceneTrainConfig)
    search: SearchConfig = field(default_factory=lambda: SearchConfig(
        score_stride=TASK_STRIDE, refine_stride=TASK_STRIDE,
        relabel_candidates=RELABEL_CANDIDATES, relabel_threshold=RELABEL_THRESHOLD,
    ))
    motion: MotionTrainConfig = field(default_factory=MotionTrainConfig)
    seed: int = 0

    def validate(self) -> None:
        check(self.perception in PERCEPTIONS, f"perception must be one of {PERCEPTIONS}")


@dataclass
class Perceived:
    """What the scene model sees of one image: colorized (or RGB) float image and slot masks."""

    image: np.ndarray  # float32 [H, W, 3] in [0, 1]
    masks: np.ndarray  # bool [N, H, W], the masks the segmenter found (or coarse ones)
    colorized: np.ndarray  # uint8 [H, W, 3]


def perceive(image: np.ndarray, prompts: list[str], perception: str, segmenter=None, coarse: np.ndarray | None = None) -> Perceived:
    """Turn an RGB image into the scene model's input.

    ``segmenter``: one mask per prompt, one object each (:func:`one_per_prompt`), colorized with
    the slot colours (a prompt that matches nothing is a one-line error naming it). ``rgb``: the image itself with the ``coarse`` masks.
    """
    if perception == "rgb":
        if coarse is None:
            raise LangcompoError("the rgb perception needs coarse masks (from a dataset)")
        return Perceived(image.astype(np.float32) / 255.0, coarse, image)
    result = one_per_prompt(segmenter).segment(image, prompts).require_found(prompts)
    col = colorize(image, result.masks, slot_colors(len(prompts)))
    return Perceived(col.astype(np.float32) / 255.0, result.masks, col)


def slot_prompts(spec: TaskSpec, categories: list[str]) -> list[str]:
    """The default prompt of each slot for a scene whose slot objects have ``categories``.

    A slot of one category uses the spec's prompt ("ball"); a slot that admits several (the
    pick_to_bowl target: cube, ball or cylinder) is named by its object's category, as the paper's
    multi-object task names the target in the prompt.
    """
    return [slot.prompt if len(slot.categories) == 1 else cat for slot, cat in zip(spec.slots, categories)]


def demo_prompts(spec: TaskSpec, dataset: Dataset) -> list[list[str]]:
    """Each demonstration's slot prompts (a multi-category slot is named by its object)."""
    instances = load_instances(spec.instances_path())
    return [slot_prompts(spec, [instances[i].category for i in d.instances]) for d in dataset.demos]


def demo_oracle(demo, prompts: list[str]):
    """An oracle segmenter over a demonstration's ground truth: prompt i names slot i's actor."""
    from langcompo.segment import build_segmenter

    ids = dict(zip(prompts, demo.slot_ids.tolist()))
    return build_segmenter("oracle", segmentation=demo.segmentation, resolve=lambda p: [ids[p]])


def observable_demos(dataset: Dataset) -> tuple[Dataset, list[int]]:
    """The demonstrations whose image shows every slot object, and the seeds of those that do not.

    An object outside the camera's view (PickCube's goal drawn high and far) leaves nothing for any
    perception to find: such a demonstration cannot teach the image-to-motion mapping.
    """
    from dataclasses import replace

    keep = [k for k, d in enumerate(dataset.demos) if d.true_masks().any(axis=(1, 2)).all()]
    if len(keep) < 2:
        raise LangcompoError(f"only {len(keep)} of {len(dataset)} demonstrations show every slot object; at least 2 are needed")
    hidden = [int(d.seed) for k, d in enumerate(dataset.demos) if k not in keep]
    if not hidden:
        return dataset, []
    layouts = [dataset.layouts[k] for k in keep] if dataset.layouts else []
    return replace(dataset, demos=[dataset.demos[k] for k in keep], layouts=layouts), hidden


def scene_inputs(dataset: Dataset, spec: TaskSpec, config: PipelineConfig, prompts: list[list[str]] | None = None) -> tuple[SceneInputs, list[Perceived]]:
    """The scene model's training inputs from a dataset's demonstration images."""
    from langcompo.segment import build_segmenter

    per_demo = prompts or demo_prompts(spec, dataset)
    seg = build_segmenter(config.segmenter) if config.perception == "segmenter" and config.segmenter != "oracle" else None
    perceived = []
    for demo, ps in zip(dataset.demos, per_demo):
        s = demo_oracle(demo, ps) if config.segmenter == "oracle" and config.perception == "segmenter" else seg
        perceived.append(perceive(demo.image, ps, config.perception, s, demo.coarse_masks))
    masks = np.stack([np.stack([coarse_mask(m) for m in p.masks]) for p in perceived])
    return SceneInputs(np.stack([p.image for p in perceived]), masks), perceived


@dataclass
class Result:
    """One generation: the trajectory and everything that led to it."""

    trajectory: Trajectory
    perceived: Perceived
    reconstruction: np.ndarray  # float [H, W, 3]
    model_masks: np.ndarray  # float [N, H, W], the scene model's M_i
    latents: np.ndarray  # [L, N, d_z], best first
    search_errors: np.ndarray  # [L]
    timings: dict[str, float]

    def poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return trajectory_poses(self.trajectory)


class Run:
    """A trained run folder: the scene model, corner sets, relabeled latents and motion model."""

    def __init__(self, folder: Path, header: dict, scene: SceneModel, corners: list[np.ndarray], latents: Latents, motion: MotionModel):
        self.folder = folder
        self.header = header
        self.volume = header.get("representation") == "volume"  # a 3-D (occupancy) run, see the section below
        self.config = (VolumePipelineConfig if self.volume else PipelineConfig).from_dict(header["config"])
        self.spec = load_task(header["task"])
        self.scene = scene
        self.corners = corners
        self.latents = latents
        self.motion = motion

    @property
    def task(self) -> str:
        return self.header["task"]

    @classmethod
    def load(cls, folder: str | Path, task: str | None = None) -> Run:
        folder = Path(folder)
        if not (folder / "run.json").is_file():
            raise CheckpointError(f"no trained model at {folder} (run.json missing): train one with `langcompo train`")
        header = read_json(folder / "run.json")
        if header.get("kind") != RUN_KIND or header.get("version") != RUN_VERSION:
            raise CheckpointError(f"{folder} is not a langcompo run of version {RUN_VERSION}")
        if task is not None and header["task"] != task:
            raise CheckpointError(f"{folder} is a model of task {header['task']}, not {task}")
        spec = load_task(header["task"])
        if header.get("spec_digest") != spec.digest:
            raise CheckpointError(f"{folder} was trained on another version of the {spec.name} task spec")
        if not header.get("complete"):
            raise CheckpointError(f"{folder} is unfinished: rerun `langcompo train` with the same arguments to resume")
        corners, latents = _load_relabel(folder / "relabel.safetensors", len(spec.slots))
        return cls(folder, header, SceneModel.load(folder / "scene"), corners, latents, MotionModel.load(folder / "motion"))

    def generate_scan(self, scan, seed: int = 0) -> VolumeResult:
        """Trajectory for a scanned scene (3-D runs); see :func:`generate_from_scan`."""
        return generate_from_scan(self, scan, seed)

    def generate(self, image: np.ndarray, prompts: list[str] | None = None, segmenter=None, coarse: np.ndarray | None = None, seed: int = 0) -> Result:
        """Trajectory for a new image (uint8 [H, W, 3] at the task camera's size) and prompts."""
        if self.volume:
            raise LangcompoError(f"{self.folder} is a 3-D model of {self.task}: generate from a scan (generate_from_scan, `generate --scan`)")
        prompts = prompts or self.spec.prompts
        if len(prompts) != len(self.spec.slots):
            raise LangcompoError(f"task {self.task} has {len(self.spec.slots)} slots ({', '.join(self.spec.slot_names)}); got {len(prompts)} prompts")
        if self.config.perception == "segmenter" and segmenter is None:
            from langcompo.segment import build_segmenter

            segmenter = build_segmenter(self.config.segmenter)
        with torch_threads():
            t0 = time.perf_counter()
            perceived = perceive(image, prompts, self.config.perception, segmenter, coarse)
            t1 = time.perf_counter()
            found = search(self.scene, perceived.image, self.corners, self.config.search, masks_hint=perceived.masks, seed=seed)
            t2 = time.perf_counter()
            trajectory = self.motion.generate(found.latents[0])
            t3 = time.perf_counter()
        return Result(
            trajectory, perceived, found.reconstruction, found.masks, found.latents, found.errors,
            {"segment_s": t1 - t0, "search_s": t2 - t1, "generate_s": t3 - t2, "per_object_s": (t2 - t1) / len(prompts)},
        )


def _save_relabel(path: Path, corners: list[np.ndarray], latents: Latents) -> None:
    tensors = {f"corner_{i}": np.ascontiguousarray(c, np.float32) for i, c in enumerate(corners)}
    tensors["z"] = np.ascontiguousarray(latents.z, np.float32)
    tensors["errors"] = np.ascontiguousarray(latents.errors, np.float32)
    with atomic_path(path) as tmp:
        save_file(tensors, str(tmp))


def _load_relabel(path: Path, n: int) -> tuple[list[np.ndarray], Latents]:
    if not path.is_file():
        raise CheckpointError(f"missing {path}")
    t = load_file(str(path))
    if any(f"corner_{i}" not in t for i in range(n)):
        raise CheckpointError(f"{path} does not hold corner sets for {n} slots")
    return [t[f"corner_{i}"] for i in range(n)], Latents(t["z"], t["errors"])


def _relabel_and_motion(
    scene, inputs, dataset: Dataset, spec: TaskSpec, config, out: Path, metrics: dict,
    initial_scores: np.ndarray | None = None, mixes: int = 0,
) -> tuple[Latents, MotionModel]:
    """The stages after the scene model, each resumed from its file: corner sets and relabeled
    latents (``relabel.safetensors``), then the motion model (``motion/``, its relevance scores
    started at ``initial_scores`` [T, N] if given, trained with ``mixes`` convex mixes of the
    demonstrations added, see :func:`convex_mixes`); 2-D and 3-D alike."""
    relabel_path = out / "relabel.safetensors"
    if relabel_path.is_file():
        corners, latents = _load_relabel(relabel_path, len(spec.slots))
    else:
        t = time.perf_counter()
        corners = find_corner_sets(scene, inputs, config.search, seed=config.seed)
        latents = relabel(scene, inputs, corners, config.search, seed=config.seed)
        _save_relabel(relabel_path, corners, latents)
        metrics["relabel_s"] = time.perf_counter() - t
        metrics["corners"] = [len(c) for c in corners]
    if (out / "motion" / "config.json").is_file():
        return latents, MotionModel.load(out / "motion")
    t = time.perf_counter()
    demos = (latents, dataset.stack("tcp_pos"), dataset.stack("tcp_quat"), dataset.stack("gripper"))
    if mixes:
        demos = convex_mixes(*demos, count=mixes, seed=config.seed)
    motion = train_motion_model(*demos, config.motion, out / "motion", seed=config.seed, initial_scores=initial_scores)
    metrics["motion_s"] = time.perf_counter() - t
    return latents, motion


def train(task: str, dataset: str | Path | Dataset, out: str | Path, config: PipelineConfig | None = None, resume: bool = True) -> Run:
    """Train the whole pipeline on a dataset into the run folder ``out``; resumable stage by stage.

    ``dataset`` is an HDF5 path or an in-memory :class:`Dataset` (a subset or a perturbed copy, as
    the evaluation builds them); its ``meta['source']`` then names it in ``run.json``.
    """
    with torch_threads():
        return _train(task, dataset, out, config, resume)


def _resolve_dataset(dataset: str | Path | Dataset, spec: TaskSpec) -> tuple[Dataset, str]:
    if not isinstance(dataset, Dataset):
        return load_dataset(dataset, task=spec.name, spec_digest=spec.digest), str(dataset)
    if dataset.task != spec.name or dataset.spec_digest != spec.digest:
        raise LangcompoError(f"the dataset holds demonstrations of {dataset.task} (another spec version?), not {spec.name}")
    return dataset, str(dataset.meta.get("source", "in-memory"))


# The run.json fields a resumed run must share with the one in its folder.
RUN_SETTINGS = ("task", "spec_digest", "config", "dataset", "demos", "representation")


def _run_header(spec: TaskSpec, config: Config, dataset: Dataset, source: str, **extra) -> dict:
    """run.json of a run being trained (``extra``: the 3-D path's representation and grid)."""
    return {"kind": RUN_KIND, "version": RUN_VERSION, "task": spec.name, "spec_digest": spec.digest, "config": config.to_dict(),
            "dataset": source, "demos": len(dataset), "slot_names": spec.slot_names, "prompts": spec.prompts,
            "image_size": list(dataset.demos[0].image.shape[:2]), "phases": dataset.demos[0].phases.tolist(), **extra, "complete": False}


def _open_run(out: Path, header: dict, resume: bool) -> Run | None:
    """Start or resume the run folder ``out``: the finished :class:`Run` if it holds one with the
    same settings, else None after writing ``header`` (training goes on, resuming stage by stage)."""
    if (out / "run.json").is_file():
        old = read_json(out / "run.json")
        same = all(old.get(k) == json.loads(json.dumps(header.get(k))) for k in RUN_SETTINGS)  # JSON turns tuples to lists
        if not same or not resume:
            raise LangcompoError(f"{out} already holds a run with other settings; choose another --out or delete it")
        if old.get("complete"):
            return Run.load(out)  # finished with the same settings: nothing to do
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "run.json", header)
    return None


def _train(task: str, dataset: str | Path | Dataset, out: str | Path, config: PipelineConfig | None, resume: bool) -> Run:
    spec = load_task(task)
    if spec.scan is not None:  # a 3-D task: the occupancy path (section below)
        return _train_volume(spec, dataset, Path(out), config, resume)
    config = config or PipelineConfig()
    dataset, source = _resolve_dataset(dataset, spec)
    out = Path(out)
    header = _run_header(spec, config, dataset, source)
    finished = _open_run(out, header, resume)
    if finished is not None:
        return finished
    metrics: dict = read_json(out / "metrics.json") if (out / "metrics.json").is_file() else {}
    dataset, hidden = observable_demos(dataset)
    if hidden:
        metrics["skipped_demos"] = hidden
    inputs, perceived = scene_inputs(dataset, spec, config)
    t = time.perf_counter()
    scene = train_scene_model(inputs, config.scene_model, config.scene_train, out / "scene", seed=config.seed, resume=resume)
    metrics.setdefault("scene_s", time.perf_counter() - t)
    latents, motion = _relabel_and_motion(scene, inputs, dataset, spec, config, out, metrics)
    # Figures: the first demonstration's reconstruction and gating over time.
    figures = out / "figures"
    figures.mkdir(exist_ok=True)
    demo0 = dataset.demos[0]
    traj0 = motion.generate(latents.z[0, 0])
    write_gating_figure(figures / "gating.png", traj0, spec.slot_names, demo0.phases)
    from langcompo.scene import render

    recon, masks = render(scene, latents.z[0, 0], demo0.image.shape[:2])
    write_scene_figure(figures / "scene.png", perceived[0].image, recon, masks)
    write_json(out / "metrics.json", metrics)
    header["complete"] = True
    write_json(out / "run.json", header)
    return Run.load(out)


# ------------------------------------------------------------------------------------------------
# Execution in ManiSkill
# ------------------------------------------------------------------------------------------------


def oracle_resolver(env) -> object:
    """prompt -> actor ids of the env's visible objects that the prompt names.

    An instance's own name ("tennis ball" for ``tennis_ball``) names just it; otherwise the prompt
    is parsed with the segmentation vocabulary into a category and an optional colour.
    """
    from langcompo.segment.vocabulary import load_vocabulary

    vocab = load_vocabulary()
    objects = env.unwrapped.objects()

    def resolve(prompt: str) -> list[int]:
        text = " ".join(prompt.lower().split())
        exact = [int(a.per_scene_id[0]) for inst, a in objects if inst.id.replace("_", " ") == text]
        if exact:
            return exact
        parsed = vocab.parse(prompt)
        if parsed is None:
            return []
        return [int(a.per_scene_id[0]) for inst, a in objects if parsed.matches(inst.category, inst.color_name)]

    return resolve


@dataclass
class Episode:
    """One generated-and-executed episode."""

    success: bool
    info: dict
    result: Result
    image: np.ndarray
    frames: list[np.ndarray]
    seconds: float
    tcp_pos: np.ndarray  # [S, 3] the TCP positions the robot actually went through
    prompts: list[str] = field(default_factory=list)


def reset_episode(env, spec: TaskSpec, seed: int, split: str, instances_file: str | Path | None = None, uniform: bool | None = None):
    """Reset ``env`` to the layout the seed draws from ``split``; returns the layout.

    ``uniform``: positions uniform in the slots' ranges even for the train split (novel
    configurations of the training objects; a single train-split layout is otherwise a range corner).
    """
    from langcompo.sim.layout import sample_layouts

    layout = sample_layouts(spec, load_instances(instances_file or spec.instances_path()), 1, split, seed, uniform=uniform)[0]
    env.reset(seed=seed, options={"layout": layout, "reconfigure": True})
    return layout


def run_episode(run: Run, env, prompts: list[str] | None, segmenter_name: str, segmenter=None, record_video: bool = False, seed: int = 0) -> Episode:
    """Observe the env's current scene, generate a trajectory and execute it."""
    from langcompo.segment import build_segmenter
    from langcompo.sim.demos import observe
    from langcompo.sim.executor import execute, executor_config

    t0 = time.perf_counter()
    if run.volume:
        return _run_volume_episode(run, env, record_video, seed, t0)
    image, seg, coarse, _ = observe(env, run.spec)
    if run.config.perception == "segmenter":
        if segmenter_name == "oracle":
            segmenter = build_segmenter("oracle", segmentation=seg, resolve=oracle_resolver(env))
        elif segmenter is None:
            segmenter = build_segmenter(segmenter_name)
    prompts = prompts or slot_prompts(run.spec, [i.category for i in env.unwrapped.slot_instances])
    result = run.generate(image, prompts, segmenter, coarse=coarse, seed=seed)
    pos, quat, grip = result.poses()
    done = execute(env, pos, quat, grip, executor_config(run.spec), record_video=record_video)
    return Episode(done.success, done.info, result, image, done.frames, time.perf_counter() - t0, done.tcp_pos, prompts)


def write_generation(out_dir: str | Path, result: Result, spec: TaskSpec, image: np.ndarray, prompts: list[str]) -> dict[str, Path]:
    """Write a generation's files into ``out_dir`` atomically (all or nothing).

    trajectory.json / trajectory.npz: t, position [T, 3], orientation quaternion [T, 4] (w, x, y, z)
    and tangent axis-angle [T, 3], gripper [T], sigma [T, 7], gating [T, N] and the sub-trajectories
    cut at gripper edges; colorized.png, mask_<i>.png, reconstruction.png, latents.npz and panel.png.
    """
    import cv2

    from langcompo.io import atomic_dir
    from langcompo.sim.camera import project
    from langcompo.viz import write_panel

    traj = result.trajectory
    pos, _, _ = result.poses()
    payload = _trajectory_payload(result, spec, prompts)
    out_dir = Path(out_dir)
    with atomic_dir(out_dir) as tmp:
        _write_trajectory(tmp, result, payload)
        cv2.imwrite(str(tmp / "colorized.png"), cv2.cvtColor(result.perceived.colorized, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(tmp / "reconstruction.png"), cv2.cvtColor((np.clip(result.reconstruction, 0, 1) * 255).astype(np.uint8), cv2.COLOR_RGB2BGR))
        for i, m in enumerate(result.perceived.masks):
            cv2.imwrite(str(tmp / f"mask_{i}_{spec.slot_names[i]}.png"), m.astype(np.uint8) * 255)
        uv = project(pos, spec.camera) * (image.shape[1] / spec.camera.width)
        write_panel(tmp / "panel.png", image, result.perceived.colorized, np.clip(result.reconstruction, 0, 1), result.model_masks,
                    traj, uv, spec.slot_names, title=f"{spec.name}: " + ", ".join(prompts))
    return {name: out_dir / name for name in ("trajectory.json", "trajectory.npz", "panel.png", "colorized.png", "reconstruction.png", "latents.npz")}


def _trajectory_payload(result, spec: TaskSpec, prompts: list[str]) -> dict:
    """The trajectory.json content of a generation (2-D or 3-D)."""
    from langcompo.motion import segments

    traj = result.trajectory
    pos, quat, grip = result.poses()
    pieces = segments(traj)
    return {
        "task": spec.name,
        "prompts": prompts,
        "slots": spec.slot_names,
        "t": traj.t.tolist(),
        "position": pos.tolist(),
        "orientation_quat_wxyz": quat.tolist(),
        "orientation_tangent": traj.mu[:, 3:6].tolist(),
        "reference_quat_wxyz": traj.quat0.tolist(),
        "gripper": grip.tolist(),
        "sigma": traj.sigma.tolist(),
        "gating": traj.gating.tolist(),
        "segments": [{"start": s.start, "stop": s.stop, "gripper": s.gripper, "gripper_after": s.gripper_after} for s in pieces],
        "timings": result.timings,
    }


def _write_trajectory(folder: Path, result, payload: dict) -> None:
    """trajectory.json, trajectory.npz and latents.npz of a generation into ``folder``."""
    from langcompo.motion import segments

    traj = result.trajectory
    pos, quat, grip = result.poses()
    pieces = segments(traj)
    (folder / "trajectory.json").write_text(json.dumps(payload, indent=1) + "\n")
    np.savez(folder / "trajectory.npz", t=traj.t, position=pos, orientation=quat, tangent=traj.mu[:, 3:6], gripper=grip,
             mu=traj.mu, sigma=traj.sigma, gating=traj.gating, segment_bounds=np.array([[s.start, s.stop] for s in pieces]))
    np.savez(folder / "latents.npz", latents=result.latents, errors=result.search_errors)


def load_image(path: str | Path, size: tuple[int, int]) -> tuple[np.ndarray, str | None]:
    """uint8 RGB [H, W, 3] from an image file, resized to ``size`` (H, W) if needed.

    Returns the image and a warning when it was resized. An unreadable file or an image that is not
    RGB (grayscale, two channels) is a one-line :class:`LangcompoError`; an alpha channel is dropped.
    """
    import cv2

    path = Path(path)
    if not path.is_file():
        raise LangcompoError(f"no image at {path}")
    data = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if data is None:
        raise LangcompoError(f"cannot read an image from {path}")
    if data.ndim != 3 or data.shape[2] not in (3, 4):
        channels = 1 if data.ndim == 2 else data.shape[2]
        raise LangcompoError(f"{path} is not an RGB image ({channels} channel{'s' if channels != 1 else ''})")
    if data.dtype != np.uint8:
        data = (data.astype(np.float64) / np.iinfo(data.dtype).max * 255).round().astype(np.uint8)
    rgb = np.ascontiguousarray(data[..., 2::-1])
    warning = None
    if rgb.shape[:2] != tuple(size):
        warning = f"{path} is {rgb.shape[1]}x{rgb.shape[0]}, the model's camera is {size[1]}x{size[0]}: resized"
        rgb = cv2.resize(rgb, (size[1], size[0]), interpolation=cv2.INTER_AREA)
    return rgb, warning


# ------------------------------------------------------------------------------------------------
# The embedded segmenter, trained on ManiSkill renders
# ------------------------------------------------------------------------------------------------

SEGMENTER_EVAL_TASKS = ("ball_in_box", "cup_on_paper", "pick_to_bowl")


# The segmenter's fine-tuning stage: a quarter of the base rate, short warm-up, and 60% of the
# absent-object prompts naming a look-alike of a present category (prompts/vocabulary.yaml).
SEGMENTER_FINETUNE = {"lr": 5e-4, "warmup_steps": 50, "hard_negative_prob": 0.6}


def segmenter_eval_scenes(per_task: int, seed: int = 1, cache: Path | None = None) -> list:
    """Renders of the tasks' own layouts with *unseen* instances (never trained on)."""
    from itertools import islice

    from langcompo.sim.segscenes import cache_scenes, task_scenes

    def scenes(start: int):
        def chain():
            for task in SEGMENTER_EVAL_TASKS:
                yield from task_scenes(task, per_task, "unseen", seed)
        return islice(chain(), start, None)

    n = per_task * len(SEGMENTER_EVAL_TASKS)
    if cache is None:
        return list(scenes(0))
    return cache_scenes(cache, scenes, n)


def train_segmenter(
    out_dir: Path,
    work_dir: Path = Path("runs/segmenter"),
    scenes: int = 2000,
    steps: int = 2500,
    seed: int = 0,
    eval_per_task: int = 30,
    finetune_steps: int = 1000,
    threads: int = 1,
) -> dict:
    """Render training scenes (cached, resumable), train the embedded segmenter, fit its colour
    model on the same renders, evaluate both on unseen instances; returns the evaluation numbers
    (also in ``out_dir/evaluation.json``).

    Two stages, each reused when finished with the same config: ``steps`` from scratch (into
    ``work_dir/embedded_<steps>_s<seed>_r<RENDERS_VERSION>``), then ``finetune_steps`` from those weights at a lower
    rate with hard negatives, look-alike categories of the present ones (:data:`SEGMENTER_FINETUNE`),
    into ``out_dir``.
    """
    from langcompo.segment.embedded import COLOURS_FILE
    from langcompo.segment.instances import colour_accuracy, fit_colour_model
    from langcompo.segment.train import TrainConfig, evaluate_segmenter, train_embedded
    from langcompo.segment.vocabulary import load_vocabulary
    from langcompo.sim.segscenes import RENDERS_VERSION, cache_scenes, training_scenes

    vocab = load_vocabulary()
    v = f"r{RENDERS_VERSION}"  # renders of another geometry are other data
    samples = cache_scenes(work_dir / f"train_{scenes}_s{seed}_{v}.h5", lambda s: training_scenes(scenes, seed, vocab.colours, start=s), scenes)
    evaluation = segmenter_eval_scenes(eval_per_task, seed=seed + 1, cache=work_dir / f"eval_unseen_{eval_per_task}_s{seed + 1}_{v}.h5")
    first = work_dir / f"embedded_{steps}_s{seed}_{v}"
    segmenter = train_embedded(samples, TrainConfig(steps=steps, threads=threads), first, seed=seed, resume=True, vocabulary=vocab)
    if finetune_steps:
        cfg = TrainConfig(steps=finetune_steps, threads=threads, **SEGMENTER_FINETUNE)
        segmenter = train_embedded(samples, cfg, out_dir, seed=seed, resume=True, vocabulary=vocab, init_from=first)
    else:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        for name in ("config.json", "weights.safetensors", "metrics.json"):
            with atomic_path(Path(out_dir) / name) as tmp:
                shutil.copy2(first / name, tmp)
    segmenter.colours = fit_colour_model(samples, vocab)
    write_json(out_dir / COLOURS_FILE, segmenter.colours.to_json())
    metrics = evaluate_segmenter(segmenter, evaluation, vocab, num_scenes=len(evaluation), seed=seed)
    metrics["colour_name_accuracy"] = colour_accuracy(segmenter.colours, evaluation)
    metrics.update(train_scenes=scenes, steps=steps, finetune_steps=finetune_steps, seed=seed,
                   eval_tasks=list(SEGMENTER_EVAL_TASKS), eval_split="unseen")
    write_json(out_dir / "evaluation.json", metrics)
    return metrics


def write_video(path: Path, frames: list[np.ndarray], fps: int = 30) -> None:
    """Write rollout frames as an H.264 mp4, atomically."""
    import imageio.v2 as imageio

    with atomic_path(Path(path)) as tmp:
        imageio.mimwrite(tmp, frames, fps=fps, format="FFMPEG", codec="libx264", macro_block_size=1)


def execute_many(
    run: Run,
    seeds,
    split: str,
    prompts: list[str] | None = None,
    segmenter_name: str | None = None,
    instances_file: Path | None = None,
    video: Path | None = None,
    out_dir: Path | None = None,
    uniform: bool | None = None,
) -> dict:
    """Execute the run on the scenes of ``seeds``; one env and one segmenter for all episodes.

    ``uniform``: uniform positions for the train split too (see :func:`reset_episode`).
    """
    from langcompo.progress import progress_bar
    from langcompo.segment import build_segmenter
    from langcompo.segment.base import PromptNotFoundError

    seeds = list(seeds)
    name = segmenter_name or run.config.segmenter
    segmenter = build_segmenter(name) if run.config.perception == "segmenter" and name != "oracle" else None
    env = make_task_env(run.spec, split, instances_file)
    rows, last = [], None
    try:
        with progress_bar(f"execute {run.task}", len(seeds)) as advance:
            for seed in seeds:
                reset_episode(env, run.spec, seed, split, instances_file, uniform)
                try:
                    last = run_episode(run, env, prompts, name, segmenter, record_video=video is not None, seed=seed)
                except PromptNotFoundError as exc:
                    if len(seeds) == 1:
                        raise
                    rows.append({"seed": seed, "success": False, "seconds": 0.0, "not_found": str(exc)})  # counts as a failure
                    advance(1, success=float(np.mean([r["success"] for r in rows])))
                    continue
                rows.append({"seed": seed, "success": last.success, "seconds": last.seconds, **{k: v for k, v in last.info.items() if k != "success"}})
                advance(1, success=float(np.mean([r["success"] for r in rows])))
    finally:
        env.close()
    report = {"task": run.task, "model": str(run.folder), "split": split, **({"uniform": True} if uniform else {}), "segmenter": name, "episodes": rows,
              "successes": int(sum(r["success"] for r in rows)), "success_rate": float(np.mean([r["success"] for r in rows]))}
    if video is not None and last is not None:
        write_video(video, last.frames)
    if out_dir is not None:
        if len(seeds) == 1 and last is not None and run.volume:
            write_volume_generation(out_dir, last.result, run.spec)
        elif len(seeds) == 1 and last is not None:
            write_generation(out_dir, last.result, run.spec, last.image, last.prompts)
        else:
            write_json(Path(out_dir) / "results.json", report)
    return report


SHIPPED = Path(__file__).resolve().parents[1] / "tasks" / "models" / "ball_in_box"
EXAMPLE = Path(__file__).resolve().parents[1] / "tasks" / "examples" / "ball_in_box"


def run_demo(out_dir: Path, model: Path = SHIPPED, example: Path = EXAMPLE, video: bool = False) -> dict:
    """The shipped model on the shipped example: segment, generate, write the panel, execute.

    ``example`` holds ``scene.png`` (the scene camera image) and ``scene.json`` (task, split, seed
    and layout, so the same scene is rebuilt in ManiSkill for execution). The embedded segmenter is
    used when its shipped weights exist; otherwise the oracle (ManiSkill's ground truth), and the
    report says which.
    """
    from langcompo.segment import build_segmenter
    from langcompo.segment.builder import DEFAULT_EMBEDDED_WEIGHTS
    from langcompo.sim.executor import execute, executor_config
    from langcompo.sim.layout import Layout

    run = Run.load(model)
    meta = read_json(example / "scene.json")
    image, warning = load_image(example / "scene.png", tuple(run.header["image_size"]))
    env = make_task_env(run.spec, meta["split"])
    try:
        env.reset(seed=meta["seed"], options={"layout": Layout.from_json(meta["layout"]), "reconfigure": True})
        if (DEFAULT_EMBEDDED_WEIGHTS / "config.json").is_file():
            name, segmenter = "embedded", build_segmenter("embedded")
        else:
            from langcompo.sim.demos import observe

            _, seg, _, _ = observe(env, run.spec)
            name, segmenter = "oracle (no shipped embedded weights)", build_segmenter("oracle", segmentation=seg, resolve=oracle_resolver(env))
        t0 = time.perf_counter()
        result = run.generate(image, meta["prompts"], segmenter, seed=meta["seed"])
        write_generation(out_dir, result, run.spec, image, meta["prompts"])
        pos, quat, grip = result.poses()
        done = execute(env, pos, quat, grip, executor_config(run.spec), record_video=video)
        seconds = time.perf_counter() - t0
    finally:
        env.close()
    if video:
        write_video(Path(out_dir) / "rollout.mp4", done.frames)
    return {"success": done.success, "segmenter": name, "per_object_s": result.timings["per_object_s"], "seconds": seconds, "warning": warning}


def write_example(example: Path, task: str = "ball_in_box", split: str = "unseen", seed: int = 3) -> None:
    """Write a scene camera image and its scene description (for ``run_demo``)."""
    import cv2

    from langcompo.sim.demos import observe

    spec = load_task(task)
    env = make_task_env(spec, split)
    try:
        layout = reset_episode(env, spec, seed, split)
        image, _, _, _ = observe(env, spec)
    finally:
        env.close()
    example.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(example / "scene.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    write_json(example / "scene.json", {"task": task, "split": split, "seed": seed, "prompts": spec.prompts, "layout": layout.to_json()})


# ------------------------------------------------------------------------------------------------
# The 3-D path: tasks with a ``scan:`` spec (box_in_drawer), occupancy fields over xyz
# ------------------------------------------------------------------------------------------------
#
# Training:   Dataset.scans --occupancy (distance < epsilon), slot boxes--> VolumeInputs
#             --train_scene_model (occupancy MoE)--> corners / relabel --> MotionModel
# Generation: fused points (or a Scan) --scan_from_points--> occupancy --search_volume--> z --> Trajectory
#
# The run folder has the 2-D layout; run.json adds "representation": "volume" and the scan grid,
# its "config" is a VolumePipelineConfig, and figures/scene.png shows the scans' meshes beside the
# reconstructions'.

# Sizes measured on box_in_drawer (4 training scans, 63x55x25 voxels, 1 thread of a loaded 2-core
# CPU): see bench/scene3d.py and the 3-D section of BENCHMARKS.md.
VOLUME_SCENE_TRAIN = SceneTrainConfig(
    background=StageConfig(steps=400, lr=2e-3, batch_size=2048),
    objects=StageConfig(steps=600, lr=2e-3, batch_size=2048),
    joint=StageConfig(steps=300, lr=1e-3, batch_size=2048),
    surface_fraction=0.5,
)


def _volume_scene_model() -> SceneModelConfig:
    return SceneModelConfig(coord_dim=3, out_channels=1, output="occupancy")


@dataclass
class VolumePipelineConfig(Config):
    """A 3-D run's settings (stored in ``run.json``): the occupancy scene model, its training and
    search, the motion model. ``perception`` is always ``scan`` (the env is scanned, not photographed)."""

    VERSION = 1

    perception: str = "scan"
    segmenter: str = "none"
    scene_model: SceneModelConfig = field(default_factory=_volume_scene_model)
    scene_train: SceneTrainConfig = field(default_factory=lambda: SceneTrainConfig.from_dict(VOLUME_SCENE_TRAIN.to_dict()))
    # Four corners: the boundary-first demos put the box at the four corners of its range, and the
    # three that pass the corner tolerance span only half of it (on the 8 held-out scans of
    # bench/scene3d.py the search's convex weights placed the box up to 2.7 cm off in the other half;
    # with four, 0.9 cm).
    # The search refines the convex weights of the corner latents, not the latents: the motion model
    # is trained on the corners and their convex mixes, and a latent refined off that hull moved the
    # predicted key poses. On the 8 held-out scans of bench/scene3d.py (seed-0 run), box key pose:
    # latents refined 20 steps (Algorithm 1) 0.68 cm, 60 steps 1.96; no refinement 0.57 (P=64),
    # 0.41 (P=256), 0.39 (P=1024, 31 s per object); weights refined 20 steps at lr 0.05 0.43 (P=64,
    # 2.4 s per object), 0.41 (P=256). BENCHMARKS.md has the three seeds.
    search: SearchConfig = field(default_factory=lambda: SearchConfig(min_corners=4, refine_space="weights", refine_lr=0.05))
    # Four demonstrations leave none to hold out: the motion model trains on all of them for max_steps
    # (holding one corner out for early stopping put 1.3 cm on its key poses).
    motion: MotionTrainConfig = field(default_factory=lambda: MotionTrainConfig(val_fraction=0.0))
    # Where the relevance scores s_i(t) start: "proximity" (the object the demonstrated TCP is
    # nearest to at t, within ``proximity_scale`` metres, scores highest; see proximity_scores) or
    # "uniform" (zero, as the 2-D runs). With 4 demonstrations each object's latent identifies the
    # demonstration, so either object can explain any phase: from uniform the gating at the handle
    # grasp ended at 0.55 / 0.45 (drawer / box; handle key pose 1.04 cm), and with a stronger
    # entropy weight (1.0) on the box in one training seed of three (2.27 cm). From proximity it
    # was 0.99 / 0.01 in every seed tried, and the handle key pose 0.41-0.44 cm (BENCHMARKS.md).
    gating_init: str = "proximity"
    proximity_scale: float = 0.05
    # Convex mixes of the demonstrations added to the motion model's training (convex_mixes): with
    # 4 demonstrations the network's interpolation between them put 0.70 cm on the box key pose
    # even given the ideal latents of a held-out scene; with 64 mixes 0.07-0.08 cm (BENCHMARKS.md).
    mix_demos: int = 64
    seed: int = 0

    def validate(self) -> None:
        check(self.perception == "scan", "a 3-D run's perception is scan")
        check(self.gating_init in ("uniform", "proximity"), f"gating_init must be uniform or proximity, got {self.gating_init!r}")
        check(self.proximity_scale > 0, f"proximity_scale must be > 0, got {self.proximity_scale}")
        check(self.mix_demos >= 0, f"mix_demos must be >= 0, got {self.mix_demos}")
        check(self.scene_model.coord_dim == 3 and self.scene_model.output == "occupancy", "a 3-D run needs an occupancy scene model (coord_dim 3)")


def pipeline_config(task: str, data: dict) -> PipelineConfig | VolumePipelineConfig:
    """The config the task trains with: its defaults with a partial JSON dict applied (the CLI's
    ``--config`` file and options; fields it does not name, nested ones too, keep the task's
    defaults, e.g. the search strides). For a 3-D task the 2-D options (perception, segmenter) do
    not apply and are dropped.
    """
    spec = load_task(task)
    if spec.scan is None:
        return PipelineConfig().with_overrides(data)
    data = {k: v for k, v in data.items() if k not in ("perception", "segmenter")}
    return VolumePipelineConfig().with_overrides(data)


def volume_inputs(dataset: Dataset) -> VolumeInputs:
    """The 3-D scene model's inputs: each demo's occupancy (distance < epsilon) and slot box masks."""
    from langcompo.scene.volume import VolumeInputs

    if not dataset.scans or any(s is None for s in dataset.scans):
        raise LangcompoError("the dataset has no 3-D scans (collect it with a task that has a scan spec)")
    if any(np.isnan(s.slot_boxes).any() for s in dataset.scans):
        raise LangcompoError("a demonstration's scan misses a slot object: every slot must be seen in every scan")
    return VolumeInputs(np.stack([s.occupancy() for s in dataset.scans]), np.stack([s.box_masks() for s in dataset.scans]))


def _volume_config(config) -> VolumePipelineConfig:
    if config is None:
        return VolumePipelineConfig()
    if isinstance(config, VolumePipelineConfig):
        return config
    return VolumePipelineConfig(seed=config.seed)  # a 2-D config (the CLI's default): only its seed applies


def _train_volume(spec: TaskSpec, dataset, out: Path, config, resume: bool) -> Run:
    config = _volume_config(config)
    dataset, source = _resolve_dataset(dataset, spec)
    from langcompo.sim.scan import grid_of

    origin, shape = grid_of(spec.scan)
    grid = {"origin": origin.tolist(), "voxel_size": spec.scan.voxel_size, "shape": list(shape)}
    header = _run_header(spec, config, dataset, source, representation="volume", grid=grid)
    finished = _open_run(out, header, resume)
    if finished is not None:
        return finished
    metrics: dict = read_json(out / "metrics.json") if (out / "metrics.json").is_file() else {}
    inputs = volume_inputs(dataset)
    if inputs.shape != tuple(shape):
        raise LangcompoError(f"the dataset's scans are {inputs.shape} voxels, the task's grid {tuple(shape)}: recollect it")
    t = time.perf_counter()
    scene = train_scene_model(inputs, config.scene_model, config.scene_train, out / "scene", seed=config.seed, resume=resume)
    metrics.setdefault("scene_s", time.perf_counter() - t)
    scores = None
    if config.gating_init == "proximity":
        scores = proximity_scores(dataset.stack("tcp_pos"), dataset.stack("object_pos"), config.proximity_scale)  # [T, N]
    latents, motion = _relabel_and_motion(scene, inputs, dataset, spec, config, out, metrics, scores, config.mix_demos)
    figures = out / "figures"
    figures.mkdir(exist_ok=True)
    traj0 = motion.generate(latents.z[0, 0])
    write_gating_figure(figures / "gating.png", traj0, spec.slot_names, dataset.demos[0].phases)
    from langcompo.scene.volume import render_volume

    rows = []
    for k in range(min(3, len(dataset))):
        recon, _ = render_volume(scene, latents.z[k, 0], inputs.shape)
        rows.append((f"demo {k}", dataset.scans[k], recon))
    write_scan_figure(figures / "scene.png", rows, spec)
    write_json(out / "metrics.json", metrics)
    header["complete"] = True
    write_json(out / "run.json", header)
    return Run.load(out)


def write_scan_figure(path: Path, rows: list, spec: TaskSpec) -> Path:
    """Meshes (marching cubes) of each row's scan occupancy beside its reconstruction [X, Y, Z]."""
    from langcompo.scene.volume import occupancy_mesh, write_mesh_figure

    meshes = []
    for title, scan, recon in rows:
        meshes.append((title, occupancy_mesh(scan.occupancy().astype(np.float32), scan.grid_origin, scan.voxel_size, step_size=2),
                       occupancy_mesh(recon, scan.grid_origin, scan.voxel_size, step_size=2)))
    bounds = (np.asarray(spec.scan.lo, np.float32), np.asarray(spec.scan.hi, np.float32))
    return write_mesh_figure(path, meshes, bounds)


@dataclass
class VolumeResult:
    """One 3-D generation: the trajectory and the scan and reconstruction it came from."""

    trajectory: Trajectory
    scan: object  # the langcompo.sim.scan.Scan searched
    reconstruction: np.ndarray  # float [X, Y, Z] occupancy probability of the best candidate
    model_masks: np.ndarray  # float [N, X, Y, Z]
    latents: np.ndarray  # [L, N, d_z], best first
    search_errors: np.ndarray  # [L]
    timings: dict[str, float]

    def poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return trajectory_poses(self.trajectory)


def generate_from_scan(run: Run, scan, seed: int = 0) -> VolumeResult:
    """Trajectory for a scanned scene (a :class:`~langcompo.sim.scan.Scan` on the task's grid).

    The scan's slot boxes, where it has them (a simulator scan), only order the search.
    """
    from langcompo.scene.volume import search_volume

    if not run.volume:
        raise LangcompoError(f"{run.folder} is a 2-D (image) model: generate from an image, not a scan")
    shape = tuple(run.header["grid"]["shape"])
    if tuple(scan.distance.shape) != shape:
        raise LangcompoError(f"the scan's grid is {tuple(scan.distance.shape)}, the model's {shape}")
    boxes = np.asarray(scan.slot_boxes)
    hint = scan.box_masks() if len(boxes) == len(run.spec.slots) and not np.isnan(boxes).any() else None
    with torch_threads():
        t0 = time.perf_counter()
        found = search_volume(run.scene, scan.occupancy(), run.corners, run.config.search, masks_hint=hint, seed=seed)
        t1 = time.perf_counter()
        trajectory = run.motion.generate(found.latents[0])
        t2 = time.perf_counter()
    n = len(run.spec.slots)
    return VolumeResult(trajectory, scan, found.reconstruction, found.masks, found.latents, found.errors,
                        {"search_s": t1 - t0, "generate_s": t2 - t1, "per_object_s": (t1 - t0) / n})


def load_scan_file(path: str | Path, spec: TaskSpec):
    """A :class:`~langcompo.sim.scan.Scan` on the task's grid from a fused point cloud file.

    ``.npz`` with ``points`` [P, 3] (world frame, metres), or ``.ply`` (its vertices). The signed
    distance is rebuilt from the points with the task's scan cameras (:func:`scan_from_points`).
    """
    from langcompo.sim.scan import scan_from_points

    path = Path(path)
    if not path.is_file():
        raise LangcompoError(f"no scan at {path}")
    if spec.scan is None:
        raise LangcompoError(f"task {spec.name} has no scan spec: it is generated from images")
    if path.suffix.lower() == ".npz":
        with np.load(path) as data:
            if "points" not in data:
                raise LangcompoError(f"{path} holds no 'points' array (expected a fused point cloud [P, 3])")
            points = np.asarray(data["points"], np.float32)
    elif path.suffix.lower() == ".ply":
        import trimesh

        try:
            points = np.asarray(trimesh.load(path, process=False).vertices, np.float32)
        except Exception as exc:  # trimesh raises many kinds on a broken file
            raise LangcompoError(f"cannot read a point cloud from {path}: {exc}") from exc
    else:
        raise LangcompoError(f"{path}: a scan is a .npz (with 'points') or a .ply point cloud")
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise LangcompoError(f"{path}: points must be [P, 3], got {list(points.shape)}")
    try:
        return scan_from_points(points, spec.scan)
    except ValueError as exc:
        raise LangcompoError(f"{path}: {exc}") from exc


def write_volume_generation(out_dir: str | Path, result: VolumeResult, spec: TaskSpec) -> dict[str, Path]:
    """Write a 3-D generation into ``out_dir`` atomically: trajectory.json / .npz and latents.npz as
    for images, reconstruction.npz (occupancy probability and masks, the grid) and scene.png (the
    scan's mesh beside the reconstruction's)."""
    from langcompo.io import atomic_dir

    out_dir = Path(out_dir)
    scan = result.scan
    with atomic_dir(out_dir) as tmp:
        _write_trajectory(tmp, result, _trajectory_payload(result, spec, spec.prompts))
        np.savez_compressed(tmp / "reconstruction.npz", occupancy=result.reconstruction.astype(np.float16),
                            masks=result.model_masks.astype(np.float16), grid_origin=scan.grid_origin, voxel_size=scan.voxel_size)
        write_scan_figure(tmp / "scene.png", [("scene", scan, result.reconstruction)], spec)
    return {name: out_dir / name for name in ("trajectory.json", "trajectory.npz", "latents.npz", "reconstruction.npz", "scene.png")}


def _run_volume_episode(run: Run, env, record_video: bool, seed: int, t0: float) -> Episode:
    """Scan the env's scene (robot hidden), generate from the scan and execute."""
    from langcompo.sim.demos import observe
    from langcompo.sim.envs import slot_segmentation_ids
    from langcompo.sim.executor import execute, executor_config
    from langcompo.sim.scan import capture_scan

    image, _, _, _ = observe(env, run.spec)
    scan = capture_scan(env, run.spec.scan, slot_segmentation_ids(env))
    result = generate_from_scan(run, scan, seed=seed)
    pos, quat, grip = result.poses()
    done = execute(env, pos, quat, grip, executor_config(run.spec), record_video=record_video)
    return Episode(done.success, done.info, result, image, done.frames, time.perf_counter() - t0, done.tcp_pos, list(run.spec.prompts))
