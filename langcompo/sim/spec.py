"""Task specs: one YAML file per task under ``tasks/`` describes everything a task varies.

A spec names the ManiSkill environment, the object slots (category, default prompt, role and
position range), the scene camera (and optional further scene cameras, ``views:``, so that what one
camera cannot show, a goal in the air, another can), the phase lengths that make demonstrations
time-aligned (their sum is the trajectory length T), the number of distractors, and the instance
file whose ``train`` and ``unseen`` splits the task draws from. A 3-D task adds an optional
``scan:`` block (:class:`ScanSpec`): the depth cameras it is scanned with, the workspace bounds and
voxel size of its distance field, and the occupancy threshold epsilon.

``views:`` lists cameras as ``{eye: [x, y, z], target: [x, y, z]}``; the ``width``, ``height`` and
``fov`` a view leaves out are the ``camera:`` entry's.

Besides the shipped ``tasks/``, specs are found in the folders of ``LANGCOMPO_TASKS_PATH``
(``os.pathsep``-separated) and by path: ``load_task("my_tasks/cup_in_box.yaml")`` reads that file and
remembers it under its ``name`` for the rest of the process. A user's pick-and-place task of the
toolkit's categories needs no code: ``env_id: LangcompoTabletop-v1`` builds its slots from the
spec, and its success is the target's category's rule (in a box, in a bowl, upright on paper). A
user spec's ``instances:`` file is looked up beside the spec first, then in ``tasks/``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml

from langcompo.errors import TaskError
from langcompo.resources import tasks_dir
from langcompo.typecheck import check_fields

TASKS_DIR = tasks_dir()
TASKS_PATH_ENV = "LANGCOMPO_TASKS_PATH"  # extra folders of user task specs
# the train split's layouts after their range corners (TaskSpec.layout_design)
LAYOUT_DESIGNS = ("grid", "halton")
TABLETOP_ENV = "LangcompoTabletop-v1"  # the env of a task given by its spec alone
_LOADED_BY_PATH: dict[str, Path] = {}  # user specs read from a path in this process, by name


@dataclass(frozen=True)
class SlotSpec:
    """An object slot. ``x``/``y`` are the world-frame ranges (metres) its centre is drawn from.

    ``z`` (metres, the centre's height) and ``yaw`` (radians about the world z axis) are optional
    ranges for slots whose env lets a layout set them (ManiSkill's stock tasks: PickCube's goal in
    the air, the cubes' turn); without them the object rests on the table as the env builds it.
    """

    name: str  # the slot's name
    categories: tuple[str, ...]  # object categories its instances are drawn from
    prompt: str  # its default text prompt
    role: str  # "pick" (grasped and moved) or "place" (the target)
    x: tuple[float, float]  # range of the centre's world x, m
    y: tuple[float, float]  # range of the centre's world y, m
    # Colour names the slot's instances are drawn from (empty: any), for slots that share a
    # category and are told apart by colour (cube_stacking's three cubes).
    colors: tuple[str, ...] = ()
    z: tuple[float, float] | None = None  # optional range of the centre's height, m
    yaw: tuple[float, float] | None = None  # optional range of the yaw about world z, rad

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def extra_ranges(self) -> list[tuple[str, tuple[float, float]]]:
        """The optional ranges this slot sets beyond x/y, in a fixed order (z, then yaw)."""
        return [(name, r) for name, r in (("z", self.z), ("yaw", self.yaw)) if r is not None]


@dataclass(frozen=True)
class CameraSpec:
    """The fixed scene camera; ``fov`` in degrees. Default: a 128x128 front view."""

    width: int = 128  # image width, px
    height: int = 128  # image height, px
    eye: tuple[float, float, float] = (0.28, 0.0, 0.50)  # camera position, world frame, m
    target: tuple[float, float, float] = (-0.03, 0.0, 0.0)  # point the camera looks at, world frame, m
    fov: float = 48.0  # vertical field of view, degrees

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class ScanSpec:
    """A 3-D scan: depth cameras (each a :class:`CameraSpec`), and the voxel grid of the distance field.

    ``lo``/``hi``: world-frame workspace bounds (metres) the grid covers; ``voxel_size`` its cell
    edge; ``epsilon``: occupancy is distance < epsilon (the paper's 0.02 m); ``box_pad``: margin
    added around each slot's points for its coarse 3-D box.
    """

    cameras: tuple[CameraSpec, ...]  # the depth cameras the scene is scanned with
    lo: tuple[float, float, float]  # world-frame min corner of the voxel grid, m
    hi: tuple[float, float, float]  # world-frame max corner of the voxel grid, m
    voxel_size: float = 0.0075  # voxel edge, m
    epsilon: float = 0.02  # occupancy is distance < epsilon, m
    box_pad: float = 0.01  # margin around a slot's points for its coarse 3-D box, m

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def grid_shape(self) -> tuple[int, int, int]:
        """Cells per axis (X, Y, Z): enough to cover ``lo``..``hi``."""
        return tuple(math.ceil((h - l) / self.voxel_size - 1e-6) for l, h in zip(self.lo, self.hi))  # type: ignore[return-value]


@dataclass(frozen=True)
class TaskSpec:
    """A task, as its YAML file gives it: the env, the object slots, the cameras and phases."""

    name: str  # the task's name, as commands and runs name it
    env_id: str  # the ManiSkill env id
    description: str  # what the task is, one line
    demonstrator: str  # "scripted" (top-down grasp and place) or "mplib" (ManiSkill's solutions)
    slots: tuple[SlotSpec, ...]  # the object slots, in slot order
    phases: dict[str, int]  # phase name -> steps; their sum is the trajectory length T
    camera: CameraSpec = field(default_factory=CameraSpec)  # the scene camera, view 0
    # Further scene cameras, views 1 .. V-1 (``camera`` is view 0); each is rendered with the robot
    # hidden at the same moment as view 0 and stored as a Demo's ``views``.
    views: tuple[CameraSpec, ...] = ()
    distractors: int = 0  # distractor objects added to each scene
    distractor_categories: tuple[str, ...] = ()  # categories the distractors are drawn from
    settle_steps: int = 20  # executor steps the objects settle before success is read
    instances: str = "instances.yaml"  # instance file the objects come from: beside the spec, else tasks/
    scan: ScanSpec | None = None  # a 3-D task's scan (null: a 2-D task)
    # How the train split's layouts go on after their range corners (langcompo.sim.layout): "grid", a
    # jittered grid sized for the dataset; "halton", a scrambled Halton sequence, every prefix of which
    # is spread (the first 20 of a 50-demonstration pool as well as 20 collected alone).
    layout_design: str = "grid"
    # Executor steps on a piece's last pose before the gripper acts (ExecutorConfig.hold_steps):
    # how a trajectory is executed, not what the data is, so it is left out of the digest.
    hold_steps: int = 4
    # The named recipe ours trains with by default (langcompo.pipeline.recipes; null: its default, the
    # paper's design). How a model is trained, not what the data is, so it is left out of the digest too.
    recipe: str | None = None

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def T(self) -> int:  # noqa: N802 - the paper's symbol
        """Trajectory length: the sum of the phase lengths."""
        return int(sum(self.phases.values()))

    @property
    def cameras(self) -> tuple[CameraSpec, ...]:
        """Every scene camera, view 0 (``camera``) first, then ``views``."""
        return (self.camera, *self.views)

    @property
    def slot_names(self) -> list[str]:
        return [s.name for s in self.slots]

    @property
    def prompts(self) -> list[str]:
        return [s.prompt for s in self.slots]

    @property
    def digest(self) -> str:
        """A short hash of the spec, stored in datasets and models to detect a changed task."""
        data = asdict(self)
        data.pop("hold_steps")  # execution only: datasets and models stay valid when it changes
        data.pop("recipe")  # likewise how a model is trained
        for slot in data["slots"]:  # slots without z/yaw ranges hash as they did before those existed
            for key in ("z", "yaw"):
                if slot[key] is None:
                    slot.pop(key)
        if data.get("scan") is None:  # specs without a scan hash as they did before it existed
            data.pop("scan", None)
        if not data["views"]:  # likewise single-view specs, before further cameras existed
            data.pop("views")
        if data["layout_design"] == "grid":  # and specs of the first layout design
            data.pop("layout_design")
        for slot in data["slots"]:  # likewise slots without a colour filter
            if not slot["colors"]:
                slot.pop("colors")
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]

    def instances_path(self) -> Path:
        """The spec's instance file: beside a user's spec if it is there, else under ``tasks/``."""
        path = spec_file(self.name)
        if path is not None and (path.parent / self.instances).is_file():
            return (path.parent / self.instances).resolve()
        return (TASKS_DIR / self.instances).resolve()


def task_dirs() -> list[Path]:
    """The folders searched for ``<name>.yaml``: ``tasks/``, then those of ``LANGCOMPO_TASKS_PATH``."""
    extra = [Path(d) for d in os.environ.get(TASKS_PATH_ENV, "").split(os.pathsep) if d]
    return [TASKS_DIR, *extra]


def spec_files(folder: Path) -> list[Path]:
    """The task specs in ``folder``: its YAML files but the instance files."""
    return sorted(p for p in folder.glob("*.yaml") if not p.stem.startswith("instances"))


def available_tasks(extra: Path | None = None) -> list[str]:
    """Task names in ``tasks/``, ``LANGCOMPO_TASKS_PATH``'s folders and ``extra``, each once."""
    folders = [*task_dirs(), *([extra] if extra is not None else [])]
    return sorted({p.stem for d in folders for p in spec_files(d)} | set(_LOADED_BY_PATH))


def spec_file(name: str) -> Path | None:
    """The YAML file a task name refers to, or None."""
    if name in _LOADED_BY_PATH:
        return _LOADED_BY_PATH[name]
    if name.startswith("instances"):
        return None
    return next((d / f"{name}.yaml" for d in task_dirs() if (d / f"{name}.yaml").is_file()), None)


def load_task(name: str) -> TaskSpec:
    """Load a task by name (``tasks/<name>.yaml`` or a ``LANGCOMPO_TASKS_PATH`` folder) or by the path
    of its YAML file; an unknown task or an invalid file raises :class:`TaskError`."""
    by_path = name.endswith((".yaml", ".yml")) or os.sep in name
    path = Path(name) if by_path else spec_file(name)
    if path is None or not path.is_file():
        if by_path:
            raise TaskError(f"no task spec at {name}")
        raise TaskError(f"unknown task {name!r} (available: {', '.join(available_tasks())})")
    try:
        data = yaml.safe_load(path.read_text())
        if not isinstance(data, dict) or not isinstance(data.get("slots", []), list):
            raise TypeError("a task spec is a YAML mapping whose slots: is a list of mappings")
        slots = tuple(_slot_spec(_mapping(s, f"slots[{k}]")) for k, s in enumerate(data.pop("slots")))
        camera = CameraSpec(
            **{k: _seq(v) for k, v in _mapping(data.pop("camera", {}), "camera").items()}
        )
        views = data.pop("views", None)  # an empty ``views:`` is no views
        views = _view_specs([] if views is None else views, camera, f"task {name}")
        if "scan" in data:
            data["scan"] = _scan_spec(data.pop("scan"))
        if "distractor_categories" in data:
            data["distractor_categories"] = _seq(data["distractor_categories"])
        if "training" in data:
            raise ValueError("training: is not a task field: a task names a recipe (recipe: NAME, "
                             "langcompo.pipeline.recipes); a run's own settings go in "
                             "langcompo train --config FILE")
        spec = TaskSpec(slots=slots, camera=camera, views=views, **data)
    except KeyError as exc:
        raise TaskError(f"invalid task spec {path}: missing key {exc}") from exc
    except (TypeError, ValueError, AttributeError, yaml.YAMLError) as exc:
        raise TaskError(f"invalid task spec {path}: {exc}") from exc
    for slot in spec.slots:
        if slot.role not in ("pick", "place"):
            raise TaskError(f"task {name}: slot {slot.name!r} has role {slot.role!r}, expected pick or place")
        if slot.x[0] > slot.x[1] or slot.y[0] > slot.y[1] or any(r[0] > r[1] for _, r in slot.extra_ranges):
            raise TaskError(f"task {name}: slot {slot.name!r} has an empty position range")
        if slot.extra_ranges and spec.demonstrator != "mplib":
            raise TaskError(
                f"task {name}: slot {slot.name!r}: z/yaw ranges are set only by ManiSkill's stock task envs"
            )
    if spec.hold_steps < 0:
        raise TaskError(f"task {name}: hold_steps must be >= 0")
    if spec.demonstrator not in ("scripted", "mplib"):
        raise TaskError(f"task {name}: demonstrator must be scripted or mplib")
    if spec.layout_design not in LAYOUT_DESIGNS:
        raise TaskError(f"task {name}: layout_design must be one of {', '.join(LAYOUT_DESIGNS)}")
    if by_path:
        known = spec_file(spec.name)
        if known is not None and known.resolve() != path.resolve():
            raise TaskError(f"{path}: task name {spec.name!r} is already the spec {known}")
        _LOADED_BY_PATH[spec.name] = path.resolve()
    return spec


_VIEW_KEYS = ("eye", "target", "width", "height", "fov")


def _seq(value: object) -> object:
    """A YAML list as a tuple; anything else as it is, for the fields' type check to name."""
    return tuple(value) if isinstance(value, list) else value


def _slot_spec(s: dict) -> SlotSpec:
    """A ``slots:`` entry as a :class:`SlotSpec` (z and yaw only where the entry gives them)."""
    return SlotSpec(
        name=s["name"], categories=_seq(s["categories"]), prompt=s["prompt"], role=s["role"],  # type: ignore[arg-type]
        x=_seq(s["x"]), y=_seq(s["y"]), colors=_seq(s.get("colors", ())),  # type: ignore[arg-type]
        z=_seq(s["z"]) if "z" in s else None, yaw=_seq(s["yaw"]) if "yaw" in s else None,  # type: ignore[arg-type]
    )


def _mapping(value: object, where: str) -> dict:
    """``value`` if it is a mapping, else a TypeError naming ``where``."""
    if not isinstance(value, dict):
        raise TypeError(f"{where} must be a mapping, got {type(value).__name__}")
    return value


def _point(value: object) -> tuple[float, float, float] | None:
    """A YAML ``[x, y, z]`` as floats, or None when it is not three numbers."""
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        return None
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
        return None
    return tuple(float(v) for v in value)  # type: ignore[return-value]


def _view_specs(raw: object, camera: CameraSpec, where: str) -> tuple[CameraSpec, ...]:
    """A ``views:`` list: each entry ``{eye, target}`` and optionally ``width``/``height``/``fov``, the
    ones it leaves out taken from ``camera`` (view 0). Anything malformed raises a one-line TaskError."""
    if not isinstance(raw, list):
        raise TaskError(f"{where}: views must be a list of {{eye: [x, y, z], target: [x, y, z]}} cameras")
    views: list[CameraSpec] = []
    for k, entry in enumerate(raw):
        at = f"{where}: views[{k}]"
        if not isinstance(entry, dict):
            raise TaskError(f"{at} must be a mapping with eye and target")
        unknown = sorted(set(entry) - set(_VIEW_KEYS))
        if unknown:
            raise TaskError(f"{at} has unknown keys {unknown} (expected {', '.join(_VIEW_KEYS)})")
        missing = [key for key in ("eye", "target") if key not in entry]
        if missing:
            raise TaskError(f"{at} needs {' and '.join(missing)}")
        eye, target = _point(entry["eye"]), _point(entry["target"])
        if eye is None or target is None:
            raise TaskError(f"{at}: eye and target must each be three numbers [x, y, z]")
        if math.dist(eye, target) < 1e-6:
            raise TaskError(f"{at}: eye and target are the same point, so the camera has no direction")
        width, height = entry.get("width", camera.width), entry.get("height", camera.height)
        if not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in (width, height)):
            raise TaskError(f"{at}: width and height must be positive whole numbers of pixels")
        fov = entry.get("fov", camera.fov)
        if not isinstance(fov, (int, float)) or isinstance(fov, bool) or not 0 < fov < 180:
            raise TaskError(f"{at}: fov must be an angle in degrees between 0 and 180")
        view = CameraSpec(width=width, height=height, eye=eye, target=target, fov=fov)
        if view in (camera, *views):  # the same picture twice adds nothing but storage
            raise TaskError(f"{at} is the same camera as view {(camera, *views).index(view)}")
        views.append(view)
    return tuple(views)


def _scan_spec(data: dict) -> ScanSpec:
    """A ``scan:`` block: ``cameras`` (eye/target each), shared ``width``/``height``/``fov``,
    ``lo``/``hi``."""
    shared = {k: data.pop(k) for k in ("width", "height", "fov") if k in data}
    cameras = tuple(
        CameraSpec(**shared, **{k: tuple(v) if isinstance(v, list) else v for k, v in c.items()})
        for c in data.pop("cameras")
    )
    if not cameras:
        raise KeyError("scan.cameras")
    scan = ScanSpec(cameras=cameras, lo=tuple(data.pop("lo")), hi=tuple(data.pop("hi")), **data)  # type: ignore[arg-type]
    if any(h <= l for l, h in zip(scan.lo, scan.hi)) or scan.voxel_size <= 0 or scan.epsilon <= 0:
        raise TypeError("scan: empty bounds or a non-positive voxel size / epsilon")
    return scan
