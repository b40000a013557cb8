"""Importing a user's own recordings (an image and a TCP path per demonstration) into a dataset.

Folder layout (one sub-folder per demonstration, taken in sorted order)::

    DIR/
      <demo>/                    any name; sorted order is dataset order
        image.png                RGB scene image before the motion (resized to the spec's camera)
        trajectory.csv           header ``t,x,y,z,qw,qx,qy,qz,gripper``: one row per step, time in
                                 seconds (strictly increasing), TCP position (m) and orientation
                                 (w, x, y, z) in the robot's world frame, gripper > 0 open, <= 0 closed
          or trajectory.npz      arrays ``t [S]``, ``pos [S, 3]``, ``quat [S, 4]`` (w, x, y, z),
                                 ``gripper [S]``
        masks/<slot>.png         optional: one binary mask per spec slot (non-zero = the object); all
                                 slots or none. Without them the segmenter makes them from the prompts.
        phases.json              optional: ``{"starts": [first step of each phase, spec order]}``
        meta.json                optional: ``{"instances": [instance id per slot], "seed": int}``

Phases: the given starts, or, without ``phases.json``, a rule from the gripper's edges: every edge
starts the spec's next gripper phase (:func:`gripper_phases`), and the steps between two edges are
shared among that stretch's phases in proportion to their spec lengths. Each phase is then resampled
in time to its spec length (ends kept; a phase that already has its spec length is kept as it is),
so index t means the same phase in every demonstration.

The segmentation stored is a label image (slot k's mask is id k + 1, later slots on top, 0 the rest);
object positions are unknown without a simulator and are stored as NaN.
"""

from __future__ import annotations

import csv
import itertools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from langcompo.data.dataset import append_demo, finish, open_for_writing
from langcompo.errors import DatasetError
from langcompo.progress import progress_bar
from langcompo.sim.collect import dataset_header
from langcompo.sim.demos import sign_continuous
from langcompo.sim.layout import Layout, Placement
from langcompo.sim.masks import coarse_masks
from langcompo.sim.objects import InstanceSet, load_instances
from langcompo.sim.spec import TaskSpec, load_task
from langcompo.types import Demo, gripper_edges

GRIP_NAMES = ("close", "open")  # ManiSkill-style specs name their gripper actions so
GRIP_PREFIXES = ("grasp", "release")  # scripted specs: grasp, release, grasp_handle, release_handle


def gripper_phases(spec: TaskSpec) -> list[int]:
    """Indices of the spec's gripper phases: ``close``/``open`` if it has them, else ``grasp*``/``release*``.

    (In a spec with a ``close`` phase, ``grasp`` is the move to the grasp pose.)
    """
    names = list(spec.phases)
    named = [k for k, n in enumerate(names) if n in GRIP_NAMES]
    return named or [k for k, n in enumerate(names) if n.startswith(GRIP_PREFIXES)]


CSV_COLUMNS = ("t", "x", "y", "z", "qw", "qx", "qy", "qz", "gripper")


@dataclass
class Recording:
    """One demonstration as read from its folder, before time alignment."""

    image: np.ndarray  # uint8 [H, W, 3] at the spec's camera size
    masks: np.ndarray | None  # bool [N, H, W] or None
    t: np.ndarray  # float64 [S]
    pos: np.ndarray  # float64 [S, 3]
    quat: np.ndarray  # float64 [S, 4] (w, x, y, z)
    gripper: np.ndarray  # float64 [S]
    starts: list[int] | None  # first step of each phase, or None for the gripper-edge rule
    instances: list[str] | None
    seed: int | None


def _read_trajectory(folder: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    csv_path, npz_path = folder / "trajectory.csv", folder / "trajectory.npz"
    if csv_path.is_file():
        with csv_path.open(newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in CSV_COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise DatasetError(f"{csv_path}: missing column(s) {', '.join(missing)}")
            try:
                rows = np.array([[float(r[c]) for c in CSV_COLUMNS] for r in reader], np.float64)
            except ValueError as exc:
                raise DatasetError(f"{csv_path}: {exc}") from exc
        if rows.ndim != 2 or len(rows) < 2:
            raise DatasetError(f"{csv_path}: fewer than 2 steps")
        return rows[:, 0], rows[:, 1:4], rows[:, 4:8], rows[:, 8]
    if npz_path.is_file():
        try:
            data = np.load(npz_path)
            t, pos, quat, grip = (np.asarray(data[k], np.float64) for k in ("t", "pos", "quat", "gripper"))
        except (KeyError, OSError, ValueError) as exc:
            raise DatasetError(f"{npz_path}: {exc}") from exc
        s = len(t)
        if s < 2 or pos.shape != (s, 3) or quat.shape != (s, 4) or grip.shape != (s,):
            raise DatasetError(
                f"{npz_path}: t [S], pos [S, 3], quat [S, 4] and gripper [S] must agree (S >= 2)"
            )
        return t, pos, quat, grip
    raise DatasetError(f"{folder}: no trajectory.csv or trajectory.npz")


def _read_rgb(path: Path, size: tuple[int, int], nearest: bool = False) -> np.ndarray:
    import cv2

    flag = cv2.IMREAD_GRAYSCALE if nearest else cv2.IMREAD_COLOR
    data = cv2.imread(str(path), flag) if path.is_file() else None
    if data is None:
        raise DatasetError(f"cannot read an image from {path}")
    if data.shape[:2] != (size[1], size[0]):
        data = cv2.resize(data, size, interpolation=cv2.INTER_NEAREST if nearest else cv2.INTER_AREA)
    return data if nearest else np.ascontiguousarray(data[..., ::-1])


def read_recording(folder: Path, spec: TaskSpec) -> Recording:
    """Read and check one demonstration folder; a one-line error names its first bad file."""
    size = (spec.camera.width, spec.camera.height)
    image = _read_rgb(folder / "image.png", size)
    masks = None
    mask_dir = folder / "masks"
    if mask_dir.is_dir():
        masks = np.stack([_read_rgb(mask_dir / f"{s.name}.png", size, nearest=True) > 0 for s in spec.slots])
    t, pos, quat, grip = _read_trajectory(folder)
    name = "trajectory.csv" if (folder / "trajectory.csv").is_file() else "trajectory.npz"
    if not np.all(np.isfinite(np.c_[t, pos, quat, grip])):
        raise DatasetError(f"{folder / name}: non-finite values")
    if np.any(np.diff(t) <= 0):
        raise DatasetError(f"{folder / name}: time is not strictly increasing")
    norms = np.linalg.norm(quat, axis=1)
    if np.any(norms < 1e-6):
        raise DatasetError(f"{folder / name}: a zero quaternion")
    starts = None
    if (folder / "phases.json").is_file():
        try:
            starts = [int(v) for v in json.loads((folder / "phases.json").read_text())["starts"]]
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise DatasetError(f"{folder / 'phases.json'}: {exc}") from exc
        if (
            len(starts) != len(spec.phases)
            or starts[0] != 0
            or any(b <= a for a, b in itertools.pairwise(starts))
            or starts[-1] >= len(t)
        ):
            raise DatasetError(
                f"{folder / 'phases.json'}: need {len(spec.phases)} increasing starts from 0"
                f" within {len(t)} steps"
            )
    meta = {}
    if (folder / "meta.json").is_file():
        try:
            meta = json.loads((folder / "meta.json").read_text())
        except json.JSONDecodeError as exc:
            raise DatasetError(f"{folder / 'meta.json'}: {exc}") from exc
    if np.any(np.abs(norms - 1.0) > 1e-4):  # unit quaternions are kept bit for bit
        quat = quat / norms[:, None]
    return Recording(image, masks, t, pos, quat, grip, starts, meta.get("instances"), meta.get("seed"))


def edge_phase_starts(gripper: np.ndarray, spec: TaskSpec, folder: Path) -> list[int]:
    """Phase starts from the gripper's edges (the module docstring's rule)."""
    names = list(spec.phases)
    grips = gripper_phases(spec)
    edges = gripper_edges(gripper).tolist()  # a step of gripper <= 0 is closed
    if len(edges) != len(grips):
        raise DatasetError(
            f"{folder}: {len(edges)} gripper edge(s), the {spec.name} spec has {len(grips)} gripper phase(s)"
        )
    bounds = [0, *edges, len(gripper)]  # stretch i runs over phases firsts[i] .. firsts[i + 1] - 1
    firsts = [0, *grips, len(names)]
    starts: list[int] = []
    for i in range(len(bounds) - 1):
        lengths = np.array([spec.phases[n] for n in names[firsts[i] : firsts[i + 1]]], np.float64)
        if len(lengths) == 0:
            continue
        a, b = bounds[i], bounds[i + 1]
        if b - a < len(lengths):
            raise DatasetError(f"{folder}: {b - a} step(s) between gripper edges for {len(lengths)} phase(s)")
        cuts = a + np.round(np.cumsum(lengths)[:-1] / lengths.sum() * (b - a)).astype(int)
        starts.extend([a, *np.maximum.accumulate(np.maximum(cuts, a + 1)).tolist()])
    return [int(s) for s in starts]


def _align(
    rec: Recording, starts: list[int], spec: TaskSpec
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Resample each phase to its spec length: pos [T, 3], quat [T, 4], gripper [T], phases [P]."""
    from scipy.spatial.transform import Rotation, Slerp

    ends = [*starts[1:], len(rec.t)]
    pos, quat, grip, phases = [], [], [], []
    for a, b, n in zip(starts, ends, spec.phases.values()):
        phases.append(len(pos))
        if b - a == n:
            idx = np.arange(a, b)
            pos.extend(rec.pos[idx])
            quat.extend(rec.quat[idx])
            grip.extend(np.where(rec.gripper[idx] > 0, 1.0, -1.0))
            continue
        t = rec.t[a:b]
        dst = np.linspace(t[0], t[-1], n)
        pos.extend(np.stack([np.interp(dst, t, rec.pos[a:b, d]) for d in range(3)], axis=1))
        if b - a == 1:
            quat.extend(np.repeat(rec.quat[a : a + 1], n, 0))
        else:
            rot = Rotation.from_quat(rec.quat[a:b][:, [1, 2, 3, 0]])
            quat.extend(Slerp(t, rot)(dst).as_quat()[:, [3, 0, 1, 2]])
        nearest = np.clip(np.searchsorted(t, dst), 0, b - a - 1)
        grip.extend(np.where(rec.gripper[a:b][nearest] > 0, 1.0, -1.0))
    return np.asarray(pos), np.asarray(quat), np.asarray(grip), np.asarray(phases)


def to_demo(
    rec: Recording, spec: TaskSpec, instances: InstanceSet, index: int, folder: Path, segmenter=None
) -> tuple[Demo, Layout]:
    """A time-aligned :class:`Demo` (and a placeholder layout) from one recording."""
    masks = rec.masks
    if masks is None:
        if segmenter is None:
            raise DatasetError(f"{folder}: no masks/ and no segmenter to make them")
        masks = segmenter.segment(rec.image, spec.prompts).require_found(spec.prompts).masks
    seg = np.zeros(masks.shape[1:], np.int32)
    for k, m in enumerate(masks):
        seg[m] = k + 1
    ids = np.arange(1, len(spec.slots) + 1, dtype=np.int32)
    starts = rec.starts if rec.starts is not None else edge_phase_starts(rec.gripper, spec, folder)
    pos, quat, grip, phases = _align(rec, starts, spec)
    inst = rec.instances or [instances.select(s.categories, "train")[0].id for s in spec.slots]
    if len(inst) != len(spec.slots) or any(i not in instances.instances for i in inst):
        raise DatasetError(f"{folder / 'meta.json'}: instances must name one known instance per slot")
    demo = Demo(
        image=rec.image,
        segmentation=seg,
        coarse_masks=coarse_masks(seg, ids),
        tcp_pos=pos.astype(np.float32),
        tcp_quat=sign_continuous(quat.astype(np.float32)),
        gripper=grip.astype(np.float32),
        phases=phases.astype(np.int32),
        seed=int(rec.seed if rec.seed is not None else index),
        instances=list(inst),
        slot_ids=ids,
        object_pos=np.full((len(spec.slots), 3), np.nan, np.float32),
    )
    layout = Layout(tuple(Placement(i, float("nan"), float("nan")) for i in inst))
    return demo, layout


def import_folder(
    root: Path, task: str, out: Path, overwrite: bool = False, segmenter_name: str = "embedded"
) -> int:
    """Import every demonstration folder under ``root`` into the dataset ``out``; the number written."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"no recordings folder at {root}")
    folders = sorted(p for p in root.iterdir() if p.is_dir())
    if not folders:
        raise DatasetError(f"{root} holds no demonstration folders")
    spec = load_task(task)
    instances = load_instances(spec.instances_path())
    recordings = [read_recording(f, spec) for f in folders]  # every file checked before anything is written
    segmenter = None
    if any(r.masks is None for r in recordings):
        from langcompo.segment import build_segmenter

        segmenter = build_segmenter(segmenter_name)
    header = {
        **dataset_header(spec, instances, "train", 0, len(folders), False),
        "imported_from": {"kind": "folder", "folder": root.name},
    }
    demos = [
        to_demo(r, spec, instances, k, f, segmenter) for k, (r, f) in enumerate(zip(recordings, folders))
    ]
    f, _ = open_for_writing(Path(out), header, overwrite)
    try:
        with progress_bar(f"import {spec.name}", len(demos)) as advance:
            for k, (demo, layout) in enumerate(demos):
                if f"demo_{k:05d}" not in f["demos"]:
                    append_demo(f, k, demo, layout.to_json())
                advance(1)
        finish(f, Path(out), {})
    finally:
        if f.id.valid:
            f.close()
    return len(demos)
