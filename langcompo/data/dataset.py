"""Demonstration datasets: one HDF5 file per dataset, validated on load.

Layout (``FORMAT = "langcompo-demos"``, ``VERSION = 1``)::

    /                     attrs: format, version, task, spec_digest, instances_digest, split,
                                 seed, requested, dropped (JSON {reason: count}), camera (JSON),
                                 slot_names (JSON), prompts (JSON), complete (bool),
                                 instances (JSON, optional; below), imported_from (JSON, optional:
                                 {"kind": "maniskill" | "folder", ...} for langcompo.importers),
                                 views (JSON, multi-view datasets only: the further scene cameras,
                                 views 1 .. V-1, a list of dicts with camera's keys), uniform (bool),
                                 layouts ("grid" for a 3^n grid pool only), scan (JSON, 3-D tasks
                                 only: the scan's cameras, lo, hi, voxel_size, epsilon)
    /demos/demo_00000     attrs: seed, layout (JSON), instances (JSON list)
        image             uint8   [H, W, 3]   scene camera before the robot moves, robot hidden
        segmentation      int32   [H, W]      ManiSkill per-actor ids
        slot_ids          int32   [N]         each slot's id in ``segmentation``
        coarse_masks      bool    [N, H, W]   one or two rectangles per slot
        object_pos        float32 [N, 3]      slot objects' world positions (metres)
        tcp_pos           float32 [T, 3]      TCP position per step, world frame (metres)
        tcp_quat          float32 [T, 4]      TCP orientation (w, x, y, z), sign-continuous
        gripper           float32 [T]         +1 open, -1 closed
        phases            int32   [P]         first step of each phase (spec order)
        scan/             optional (tasks with a ``scan:`` spec, e.g. box_in_drawer); attrs:
                          voxel_size (m), epsilon (m; occupancy = distance < epsilon)
            points        float32 [P, 3]      fused multi-view depth points, world frame, robot hidden
            point_labels  int32   [P]         each point's segmentation id (``slot_ids`` name the slots)
            distance      float16 [X, Y, Z]   signed distance (m) at voxel centres: 0 on surface
                                              voxels, > 0 in seen free space, < 0 inside/unobserved
            grid_origin   float32 [3]         world position of voxel (0, 0, 0)'s centre; voxel
                                              (i, j, k) is at grid_origin + voxel_size * (i, j, k)
            slot_boxes    float32 [N, 2, 3]   per slot the (min, max) corners of its coarse 3-D box
        views/            optional (tasks with ``views:``): one group per further scene camera,
                          as many in every demo as the root ``views`` attribute lists
            view_1/       the root attribute's first camera, at the moment of ``image``
                image         uint8 [H', W', 3]   robot hidden (H' x W': this view's size)
                segmentation  int32 [H', W']      ManiSkill per-actor ids (``slot_ids`` name the slots)
                coarse_masks  bool  [N, H', W']   one or two rectangles per slot, in this view
            view_2/ ...

Datasets without ``scan/`` groups (all earlier ones) load unchanged; ``Dataset.scans`` is then a
list of None. Likewise single-view datasets (no ``views`` attribute, no ``views/`` groups): each
Demo's ``views`` is then empty and ``Dataset.num_views`` 1.

The root ``instances`` attribute holds the definitions of the whole instance set the dataset was
recorded with (:mod:`langcompo.sim.instance_record`), so commands that need an instance's
category or rebuild its scenes do not need the user's ``--instances`` file again::

    {"version": 1, "source": "<the instance file>", "digest": "<its instances_digest>",
     "definitions": [{"id", "category", "split", "color": [r, g, b], "color_name",
                      "params": {shape parameters; mesh instances add "mesh": <absolute path>,
                                 "scale", "mesh_offset"},
                      "mesh_sha256": <hex, mesh instances only>}, ...]}

Datasets without it (collected before it existed) load unchanged; :func:`dataset_instances` then
answers None and callers use the task's instance file as before.

A file being collected has ``complete = False`` and lives under ``<path>.partial`` until the last
demonstration is written, so an interrupted collection resumes and a finished file is never
half-written.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from langcompo.errors import DatasetError
from langcompo.sim.objects import InstanceSet
from langcompo.sim.scan import Scan
from langcompo.types import Demo, View

FORMAT = "langcompo-demos"
VERSION = 1
_ARRAYS = (
    "image", "segmentation", "slot_ids", "coarse_masks", "object_pos",
    "tcp_pos", "tcp_quat", "gripper", "phases",
)
_VIEW_ARRAYS = ("image", "segmentation", "coarse_masks")  # each gzip-compressed
_SCAN_ARRAYS = {
    "points": np.float32,
    "point_labels": np.int32,
    "distance": np.float16,
    "grid_origin": np.float32,
    "slot_boxes": np.float32,
}


@dataclass
class Dataset:
    """A task's demonstrations with the provenance needed to check they fit a model or command."""

    task: str
    spec_digest: str
    split: str
    demos: list[Demo]
    layouts: list[str] = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    scans: list[Scan | None] = field(default_factory=list)  # per demo; None where none was stored

    def __len__(self) -> int:
        return len(self.demos)

    @property
    def num_views(self) -> int:
        """Scene cameras the demonstrations were recorded with: 1 + the further views."""
        if self.demos:
            return self.demos[0].num_views
        return 1 + len(self.meta.get("views") or ())

    def stack(self, name: str) -> np.ndarray:
        """Stack one per-demo array over demonstrations, e.g. ``stack('tcp_pos')`` -> [K, T, 3]."""
        return np.stack([getattr(d, name) for d in self.demos])

    def select(self, keep: list[int], **meta: Any) -> Dataset:
        """The demonstrations ``keep`` (indices, in that order) with their layouts and scans; ``meta``
        entries are added to the provenance (e.g. ``source``)."""
        return replace(
            self, demos=[self.demos[k] for k in keep],
            layouts=[self.layouts[k] for k in keep] if self.layouts else [],
            scans=[self.scans[k] for k in keep] if self.scans else [],
            meta={**self.meta, **meta},
        )


def partial_path(path: Path) -> Path:
    return path.with_name(path.name + ".partial")


def open_for_writing(path: Path, header: dict, overwrite: bool) -> tuple[h5py.File, int]:
    """Open ``<path>.partial`` to append demos; returns the file and the number already in it.

    A partial file with the same header is resumed; a finished ``path`` is kept unless ``overwrite``.
    """
    if path.exists() and not overwrite:
        raise DatasetError(f"{path} exists; pass --overwrite to replace it")
    part = partial_path(path)
    if part.exists():
        try:
            f = h5py.File(part, "a")
        except OSError:
            part.unlink()
        else:
            same = all(_attr(f, k) == v for k, v in header.items())
            if same and "demos" in f:
                return f, len(f["demos"])
            f.close()
            part.unlink()
    path.parent.mkdir(parents=True, exist_ok=True)
    f = h5py.File(part, "w")
    f.attrs["format"] = FORMAT
    f.attrs["version"] = VERSION
    f.attrs["complete"] = False
    for k, v in header.items():
        f.attrs[k] = json.dumps(v) if isinstance(v, (dict, list)) else v
    f.create_group("demos")
    return f, 0


def _attr(f: h5py.File, key: str):
    value = f.attrs.get(key)
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, str) and value[:1] in "[{":
        return json.loads(value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def append_demo(f: h5py.File, index: int, demo: Demo, layout_json: str, scan: Scan | None = None) -> None:
    """Write demo ``index`` (and its further views and 3-D scan, if any) and flush, so a crash after
    it keeps it. A demo with another number of further views than the file's ``views`` attribute
    lists (none when absent) raises DatasetError before anything is written."""
    expected = len(_attr(f, "views") or ())
    if len(demo.views) != expected:
        raise DatasetError(
            f"{f.filename}: demonstration {index} has {len(demo.views)} further views, the dataset's "
            f"views attribute lists {expected}"
        )
    g = f["demos"].create_group(f"demo_{index:05d}")
    g.attrs["seed"] = demo.seed
    g.attrs["layout"] = layout_json
    g.attrs["instances"] = json.dumps(demo.instances)
    for name in _ARRAYS:
        g.create_dataset(
            name,
            data=getattr(demo, name),
            compression="gzip" if name in ("image", "segmentation", "coarse_masks") else None,
        )
    if demo.views:
        vg = g.create_group("views")
        for v, view in enumerate(demo.views, start=1):
            one = vg.create_group(f"view_{v}")
            for name in _VIEW_ARRAYS:
                one.create_dataset(name, data=getattr(view, name), compression="gzip")
    if scan is not None:
        sg = g.create_group("scan")
        sg.attrs["voxel_size"] = float(scan.voxel_size)
        sg.attrs["epsilon"] = float(scan.epsilon)
        for name, dtype in _SCAN_ARRAYS.items():
            data = np.asarray(getattr(scan, name), dtype)
            sg.create_dataset(
                name,
                data=data,
                compression="gzip" if data.ndim >= 1 and data.size > 64 else None,
                shuffle=data.size > 64,
            )
    f.flush()


def _read_views(g: h5py.Group) -> list[View]:
    """A demo group's further views, view 1 first ([] for a single-view demo)."""
    if "views" not in g:
        return []
    vg = g["views"]
    return [
        View(**{k: vg[f"view_{v}"][k][()] for k in _VIEW_ARRAYS}) for v in range(1, len(vg) + 1)
    ]


def _read_scan(g: h5py.Group) -> Scan | None:
    if "scan" not in g:
        return None
    sg = g["scan"]
    arrays = {k: sg[k][()] for k in _SCAN_ARRAYS}
    return Scan(voxel_size=float(sg.attrs["voxel_size"]), epsilon=float(sg.attrs["epsilon"]), **arrays)


def finish(f: h5py.File, path: Path, dropped: dict[str, int]) -> None:
    """Mark the partial file complete and move it onto ``path``."""
    f.attrs["dropped"] = json.dumps(dropped)
    f.attrs["complete"] = True
    f.close()
    partial_path(path).replace(path)


# What a dataset whose groups or attributes have the wrong type raises when read (a ``demos`` that
# is a dataset, an attribute that is not JSON): each is a corrupted file, one line naming it.
MALFORMED = (AttributeError, IndexError, KeyError, TypeError, ValueError, RecursionError)


def load_dataset(path: str | Path, task: str | None = None, spec_digest: str | None = None) -> Dataset:
    """Load and validate a dataset; with ``task`` (and ``spec_digest``), check it belongs to it.
    Anything wrong with the file is one :class:`DatasetError` line naming it."""
    try:
        return _load_dataset(Path(path), task, spec_digest)
    except MALFORMED as exc:
        raise DatasetError(f"{path} is corrupted: {type(exc).__name__}: {' '.join(str(exc).split())}"
                           ) from None


def checked_instances(path: str | Path, fallback: InstanceSet, override: InstanceSet | None = None
                      ) -> InstanceSet:
    """The instance set the dataset at ``path`` is used with: ``override`` (a user's ``--instances``),
    else the definitions the dataset carries, else ``fallback`` (its task's file); every instance id
    its demonstrations name must be in it (one line naming the first missing one)."""
    try:
        instances = override or dataset_instances(path) or fallback
        used = used_instance_ids(path)
    except MALFORMED as exc:
        raise DatasetError(f"{path} is corrupted: {type(exc).__name__}: {' '.join(str(exc).split())}"
                           ) from None
    missing = [i for i in used if i not in instances.instances]
    if missing:
        hint = "" if override else "; pass the instance file it was collected with as --instances FILE"
        raise DatasetError(f"{path} names instance {missing[0]!r}, which {instances.source} does not "
                           f"define{hint}")
    return instances


def _load_dataset(path: Path, task: str | None, spec_digest: str | None) -> Dataset:
    if not path.is_file():
        hint = " (collection unfinished: rerun collect to resume)" if partial_path(path).exists() else ""
        raise DatasetError(f"no dataset at {path}{hint}")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise DatasetError(f"{path} is not a readable HDF5 dataset: {exc}") from exc
    with f:
        if _attr(f, "format") != FORMAT:
            raise DatasetError(f"{path} is not a langcompo demonstration dataset")
        if _attr(f, "version") != VERSION:
            raise DatasetError(
                f"{path} is dataset version {_attr(f, 'version')}, this langcompo reads {VERSION}"
            )
        if not _attr(f, "complete"):
            raise DatasetError(f"{path} is incomplete")
        file_task = _attr(f, "task")
        if task is not None and file_task != task:
            raise DatasetError(f"{path} holds {file_task} demonstrations, not {task}")
        if spec_digest is not None and _attr(f, "spec_digest") != spec_digest:
            raise DatasetError(f"{path} was collected with another version of the {file_task} task spec")
        demos, layouts, scans = [], [], []
        try:
            for name in sorted(f["demos"]):
                g = f["demos"][name]
                arrays = {k: g[k][()] for k in _ARRAYS}
                demos.append(
                    Demo(
                        seed=int(g.attrs["seed"]), instances=json.loads(g.attrs["instances"]),
                        views=_read_views(g), **arrays,
                    )
                )
                layouts.append(str(g.attrs["layout"]))
                scans.append(_read_scan(g))
        except (KeyError, OSError, ValueError) as exc:
            raise DatasetError(f"{path} is corrupted: {exc}") from exc
        meta = {k: _attr(f, k) for k in f.attrs}
    _validate(path, demos, meta.get("views"))
    _validate_scans(path, demos, scans)
    return Dataset(
        file_task, str(meta.get("spec_digest")), str(meta.get("split")), demos, layouts, meta, scans
    )


def _validate(path: Path, demos: list[Demo], views: object = None) -> None:
    """Every demo's arrays are consistent with each other and the first demo's; ``views`` is the root
    ``views`` attribute (None when absent), the further cameras every demo has a View of."""
    if not demos:
        raise DatasetError(f"{path} holds no demonstrations")
    ref = demos[0]
    for k, d in enumerate(demos):
        n, (h, w) = len(d.slot_ids), d.image.shape[:2]
        ok = (
            d.image.shape == ref.image.shape
            and d.image.dtype == np.uint8
            and d.segmentation.shape == (h, w)
            and d.coarse_masks.shape == (n, h, w)
            and d.tcp_pos.shape == ref.tcp_pos.shape
            and d.tcp_quat.shape == (d.T, 4)
            and d.gripper.shape == (d.T,)
            and np.all(np.isfinite(d.tcp_pos))
            and np.allclose(np.linalg.norm(d.tcp_quat, axis=1), 1.0, atol=1e-3)
        )
        if not ok:
            raise DatasetError(f"{path}: demonstration {k} has inconsistent shapes or values")
    _validate_views(path, demos, views)


def _validate_views(path: Path, demos: list[Demo], cameras: object) -> None:
    """Every demo has as many further views as the root ``views`` attribute lists (none when it is
    absent), each view's arrays agree with its image, and each view's size is its camera's (the same
    in every demo)."""
    if cameras is None:
        cameras = []
    if not isinstance(cameras, list) or not all(isinstance(c, dict) for c in cameras):
        raise DatasetError(f"{path}: the views attribute is not a list of cameras")
    ref = demos[0]
    for k, d in enumerate(demos):
        if len(d.views) != len(cameras):
            raise DatasetError(
                f"{path}: demonstration {k} has {len(d.views)} further views, the dataset's views "
                f"attribute lists {len(cameras)}"
            )
        n = len(d.slot_ids)
        for v, view in enumerate(d.views, start=1):
            image, seg, masks = view.image, view.segmentation, view.coarse_masks
            ok = (
                image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8
                and image.shape == ref.views[v - 1].image.shape
                and image.shape[:2] == (cameras[v - 1].get("height", image.shape[0]),
                                        cameras[v - 1].get("width", image.shape[1]))
                and seg.shape == image.shape[:2] and np.issubdtype(seg.dtype, np.integer)
                and masks.shape == (n, *image.shape[:2]) and masks.dtype == bool
            )
            if not ok:
                raise DatasetError(f"{path}: demonstration {k} view {v} has inconsistent shapes")


def _validate_scans(path: Path, demos: list[Demo], scans: list[Scan | None]) -> None:
    present = [s is not None for s in scans]
    if any(present) and not all(present):
        raise DatasetError(f"{path}: some demonstrations have a 3-D scan and some do not")
    if not any(present):
        return
    ref = scans[0]
    for k, (d, s) in enumerate(zip(demos, scans)):
        ok = (
            s.points.ndim == 2 and s.points.shape[1] == 3 and s.point_labels.shape == (len(s.points),)
            and s.distance.shape == ref.distance.shape and s.distance.ndim == 3
            and s.grid_origin.shape == (3,) and s.slot_boxes.shape == (len(d.slot_ids), 2, 3)
            and s.voxel_size > 0 and np.all(np.isfinite(s.points))
        )
        if not ok:
            raise DatasetError(f"{path}: demonstration {k} has an inconsistent 3-D scan")


def dataset_instances(dataset: Dataset | str | Path) -> InstanceSet | None:
    """The instance set a dataset was recorded with (None for datasets that predate the record).

    A mesh that moved or changed since collection raises a one-line :class:`~langcompo.errors.TaskError`.
    """
    from langcompo.sim.instance_record import instances_from_record

    if not isinstance(dataset, Dataset):
        path = Path(dataset)
        try:
            with h5py.File(path, "r") as f:
                record = _attr(f, "instances")
        except OSError as exc:
            raise DatasetError(f"{path} is not a readable HDF5 dataset: {exc}") from exc
        where = str(path)
    else:
        record = dataset.meta.get("instances")
        where = str(dataset.meta.get("source", f"the {dataset.task} dataset"))
    return None if record is None else instances_from_record(record, where)


def used_instance_ids(path: str | Path) -> list[str]:
    """The instance ids the demonstrations at ``path`` name, in first-use order (arrays are not read)."""
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            ids = [i for name in sorted(f["demos"]) for i in json.loads(f["demos"][name].attrs["instances"])]
    except (OSError, KeyError, ValueError) as exc:
        raise DatasetError(f"{path} is not a readable langcompo dataset: {exc}") from exc
    return list(dict.fromkeys(ids))
