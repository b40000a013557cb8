"""Object categories and their procedural instances.

An *instance* is data: a category, a colour and the shape parameters of that category (sizes in
metres). Instances live in YAML (``tasks/instances.yaml`` by default, ``--instances FILE`` to swap
in a user's set) so new ones need no code. Each instance is either in the ``train`` split (the
objects demonstrations are recorded with, as in the paper) or the ``unseen`` split (held out for
category-level evaluation).

Every category is built from primitives (boxes, spheres, cylinders) with matching collision and
visual shapes; hollow objects (box, cup, bowl) are rings of convex box segments, which is exactly a
convex-part collision. Any instance may instead bring its own OBJ/GLB/STL file (``mesh: FILE``
with ``scale``); its collision is a coacd convex decomposition, cached, and the shape parameters
its category needs are derived from the mesh's bounding box unless given.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from langcompo.errors import TaskError
from langcompo.resources import default_instances

CATEGORIES = ("ball", "box", "cup", "paper", "bowl", "cube", "cylinder")
# Categories of one task's own instance file (``tasks/instances_drawer.yaml``): a closed carton
# (a dynamic cuboid) and a cabinet with a drawer (an articulation built by langcompo.sim.drawer).
TASK_CATEGORIES = ("carton", "cabinet")
# Fixtures of the paper's simulation tasks (``tasks/instances_paper.yaml``, built by
# langcompo.sim.paper_envs): a wall with one opening, a flat goal marker, a platform.
PAPER_CATEGORIES = ("wall", "goal", "platform")
SPLITS = ("train", "unseen")

# Required shape parameters per category (metres); mesh instances derive them from their bounds.
SHAPE_PARAMS: dict[str, tuple[str, ...]] = {
    "ball": ("radius",),
    "box": ("half_x", "half_y", "height", "wall"),
    "cup": ("radius", "height", "wall", "handle"),
    "paper": ("half_x", "half_y"),
    "bowl": ("radius", "height", "wall"),
    "cube": ("half_size",),
    "cylinder": ("radius", "half_height"),
    "carton": ("half_x", "half_y", "half_z"),
    "cabinet": ("bay_width", "depth", "height", "max_opening"),
    "wall": ("half_length", "thickness", "height", "opening"),
    "goal": ("radius",),
    "platform": ("half_x", "half_y", "height"),
}

# Which categories are picked up (dynamic) and which are fixed targets (kinematic).
DYNAMIC = {"ball", "cup", "cube", "cylinder", "carton"}


@dataclass(frozen=True)
class ObjectInstance:
    """One object: ``id`` unique within its file, ``color`` RGB in [0, 1] with a ``color_name``."""

    id: str
    category: str
    split: str
    color: tuple[float, float, float]
    color_name: str
    params: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)

    def __post_init__(self) -> None:
        if self.category not in CATEGORIES + TASK_CATEGORIES + PAPER_CATEGORIES:
            known = ", ".join(CATEGORIES + TASK_CATEGORIES + PAPER_CATEGORIES)
            raise TaskError(f"instance {self.id!r}: unknown category {self.category!r} (known: {known})")
        if self.split not in SPLITS:
            raise TaskError(f"instance {self.id!r}: split must be one of {SPLITS}, got {self.split!r}")
        missing = [p for p in SHAPE_PARAMS[self.category] if p not in self.params]
        if missing:
            raise TaskError(f"instance {self.id!r} ({self.category}): missing shape parameters {missing}")
        if len(self.color) != 3 or not all(0.0 <= c <= 1.0 for c in self.color):
            raise TaskError(f"instance {self.id!r}: color must be three numbers in [0, 1]")

    @property
    def footprint(self) -> float:
        """Horizontal radius of the object's bounding circle, used for non-overlapping placement."""
        p = self.params
        if self.category in ("ball", "cup", "bowl", "cylinder"):
            return float(p["radius"]) + (0.03 if self.category == "cup" and p["handle"] else 0.0)
        if self.category in ("box", "paper"):
            return float(math.hypot(p["half_x"], p["half_y"]))
        if self.category == "cube":
            return float(p["half_size"]) * math.sqrt(2)
        if self.category == "carton":
            return float(math.hypot(p["half_x"], p["half_y"]))
        if self.category in ("cabinet", "wall"):  # fixtures: their task's slot ranges keep the others clear
            return 0.0
        if self.category == "goal":
            return float(p["radius"])
        if self.category == "platform":
            return float(math.hypot(p["half_x"], p["half_y"]))
        raise AssertionError(self.category)

    @property
    def is_mesh(self) -> bool:
        return "mesh" in self.params

    @property
    def grasp_height(self) -> float:
        """Height above the table of a top-down grasp's TCP for this object."""
        p = self.params
        if self.category == "ball":
            return float(p["radius"])
        if self.category == "cube":
            return float(p["half_size"])
        if self.category == "carton":
            return float(p["half_z"])
        if self.category == "cylinder":
            return float(max(p["half_height"] - 0.015, p["half_height"] * 0.6))
        if self.category == "cup":
            return float(max(p["height"] - 0.03, p["height"] * 0.5))
        return 0.02

    @property
    def top_height(self) -> float:
        """Height of the object's top above the table."""
        p = self.params
        return float(
            {
                "ball": 2 * p.get("radius", 0),
                "cube": 2 * p.get("half_size", 0),
                "cylinder": 2 * p.get("half_height", 0),
                "cup": p.get("height", 0),
                "box": p.get("height", 0),
                "bowl": p.get("height", 0),
                "paper": 0.002,
                "carton": 2 * p.get("half_z", 0),
                "cabinet": p.get("height", 0),
                "wall": p.get("height", 0),
                "goal": 0.002,
                "platform": p.get("height", 0),
            }[self.category]
        )


@dataclass
class InstanceSet:
    """All instances of a file, indexed by id, with the file's hash for dataset provenance."""

    instances: dict[str, ObjectInstance]
    source: str
    digest: str

    def select(self, categories: list[str] | tuple[str, ...], split: str) -> list[ObjectInstance]:
        """Instances of any of ``categories`` in ``split``, in file order."""
        return [i for i in self.instances.values() if i.category in categories and i.split == split]

    def __getitem__(self, instance_id: str) -> ObjectInstance:
        try:
            return self.instances[instance_id]
        except KeyError:
            raise TaskError(f"unknown object instance {instance_id!r} in {self.source}") from None


DEFAULT_INSTANCES = default_instances()


def load_instances(path: str | Path | None = None) -> InstanceSet:
    """Read an instance YAML file (see ``tasks/instances.yaml`` for the layout)."""
    path = Path(path) if path is not None else DEFAULT_INSTANCES
    try:
        text = path.read_text()
        data = yaml.safe_load(text)
    except OSError as exc:
        raise TaskError(f"cannot read instance file {path}: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        raise TaskError(f"instance file {path} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict) or not isinstance(data.get("instances"), list):
        raise TaskError(f"instance file {path} must hold a top-level 'instances:' list")
    instances: dict[str, ObjectInstance] = {}
    for entry in data["instances"]:
        if not isinstance(entry, dict) or "id" not in entry:
            raise TaskError(f"instance file {path}: every entry needs an 'id'")
        entry = dict(entry)
        iid = str(entry.pop("id"))
        if iid in instances:
            raise TaskError(f"instance file {path}: duplicate id {iid!r}")
        if "mesh" in entry:
            try:
                entry = _mesh_params(iid, path.parent, entry)
            except TaskError as exc:
                raise TaskError(f"{path}: {exc}") from None
        try:
            color = tuple(float(c) for c in entry.pop("color"))
            inst = ObjectInstance(
                id=iid,
                category=str(entry.pop("category")),
                split=str(entry.pop("split")),
                color=color,  # type: ignore[arg-type]
                color_name=str(entry.pop("color_name")),
                params=entry,
            )
        except KeyError as exc:
            raise TaskError(f"instance {iid!r} in {path}: missing field {exc.args[0]!r}") from None
        except (TypeError, ValueError):
            raise TaskError(f"instance {iid!r} in {path}: color must be three numbers in [0, 1]") from None
        except TaskError as exc:
            raise TaskError(f"{path}: {exc}") from None
        instances[iid] = inst
    return InstanceSet(instances, str(path), hashlib.sha256(text.encode()).hexdigest()[:16])


def _mesh_params(iid: str, base: Path, entry: dict[str, Any]) -> dict[str, Any]:
    """Resolve a mesh instance's file and fill its category's shape parameters from its bounds."""
    from langcompo.sim.meshes import load_mesh

    mesh_file = (base / str(entry["mesh"])).resolve()
    if not mesh_file.is_file():
        raise TaskError(f"instance {iid!r}: mesh file {mesh_file} not found")
    scale = float(entry.get("scale", 1.0))
    lo, hi = load_mesh(mesh_file).bounds * scale
    ex, ey, ez = (hi - lo).tolist()
    derived = {
        "ball": {"radius": max(ex, ey, ez) / 2},
        "box": {"half_x": ex / 2, "half_y": ey / 2, "height": ez, "wall": 0.006},
        "cup": {"radius": min(ex, ey) / 2, "height": ez, "wall": 0.004, "handle": abs(ex - ey) > 0.01},
        "paper": {"half_x": ex / 2, "half_y": ey / 2},
        "bowl": {"radius": max(ex, ey) / 2, "height": ez, "wall": 0.005},
        "cube": {"half_size": max(ex, ey, ez) / 2},
        "cylinder": {"radius": max(ex, ey) / 2, "half_height": ez / 2},
    }.get(str(entry.get("category")), {})
    offset = [-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]]  # bottom centre to the origin
    return {**derived, **entry, "mesh": str(mesh_file), "scale": scale, "mesh_offset": offset}


# --------------------------------------------------------------------------------------------
# Building instances as SAPIEN actors
# --------------------------------------------------------------------------------------------


def _ring_segments(
    radius: float, height: float, wall: float, n: int, tilt: float = 0.0
) -> list[tuple[np.ndarray, np.ndarray, list[float]]]:
    """Box segments (pose p, quaternion wxyz, half sizes) forming a vertical (or tilted) ring wall."""
    segments = []
    spread = math.tan(tilt) * height  # how much wider the ring is at the top than at the bottom
    seg_half = (radius + spread) * math.tan(math.pi / n) + wall / 2  # closed at the top, overlapping below
    for k in range(n):
        a = 2 * math.pi * k / n
        r = radius + wall / 2 + spread / 2  # the segment's centre, half-way up
        p = np.array([r * math.cos(a), r * math.sin(a), height / 2])
        # yaw a, then tilt outwards about the segment's tangent axis: the segment's top leans to
        # larger radii, so a bowl widens upwards (a positive angle about y turns z towards +x)
        qz = np.array([math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)])
        qt = np.array([math.cos(tilt / 2), 0.0, math.sin(tilt / 2), 0.0])
        segments.append((p, _qmul(qz, qt), [wall / 2, seg_half, height / 2 / max(math.cos(tilt), 1e-3)]))
    return segments


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def build_instance(
    scene: Any, inst: ObjectInstance, name: str, initial_xyz: tuple[float, float, float]
) -> Any:
    """Build ``inst`` in a ManiSkill scene as an actor called ``name``; returns the ManiSkill Actor.

    Pickable categories are dynamic; containers and targets (box, bowl, paper) are kinematic, as
    fixtures on the table. Raises :class:`TaskError` when a shape fails to build (SAPIEN drops
    such shapes silently, so the shape count is checked).
    """
    import sapien

    builder = scene.create_actor_builder()
    material = sapien.render.RenderMaterial(base_color=[*inst.color, 1.0], roughness=0.6)
    physical = sapien.pysapien.physx.PhysxMaterial(static_friction=1.0, dynamic_friction=1.0, restitution=0.0)
    p = inst.params
    n_shapes = 0

    def box(pose: Any, half: list[float]) -> None:
        nonlocal n_shapes
        builder.add_box_collision(pose=pose, half_size=half, material=physical)
        builder.add_box_visual(pose=pose, half_size=half, material=material)
        n_shapes += 1

    if inst.is_mesh:
        from langcompo.sim.meshes import convex_parts

        scale = [float(p["scale"])] * 3
        at = sapien.Pose(p=list(p["mesh_offset"]))
        builder.add_visual_from_file(p["mesh"], pose=at, scale=scale, material=material)
        builder.add_multiple_convex_collisions_from_file(
            str(convex_parts(p["mesh"])), pose=at, scale=scale, material=physical
        )
        n_shapes = 1
    elif inst.category == "ball":
        builder.add_sphere_collision(radius=p["radius"], material=physical, density=300)
        builder.add_sphere_visual(radius=p["radius"], material=material)
        n_shapes = 1
    elif inst.category == "cube":
        box(sapien.Pose(), [p["half_size"]] * 3)
    elif inst.category == "carton":
        box(sapien.Pose(), [p["half_x"], p["half_y"], p["half_z"]])
    elif inst.category == "cabinet":
        raise TaskError(
            f"instance {inst.id!r}: cabinets are articulations, built by langcompo.sim.drawer.build_cabinet"
        )
    elif inst.category == "cylinder":
        # PhysX cylinders lie along x
        vertical = sapien.Pose(q=[math.cos(math.pi / 4), 0, math.sin(math.pi / 4), 0])
        builder.add_cylinder_collision(
            pose=vertical, radius=p["radius"], half_length=p["half_height"], material=physical
        )
        builder.add_cylinder_visual(
            pose=vertical, radius=p["radius"], half_length=p["half_height"], material=material
        )
        n_shapes = 1
    elif inst.category == "paper":
        box(sapien.Pose(p=[0, 0, 0.001]), [p["half_x"], p["half_y"], 0.001])
    elif inst.category == "box":
        hx, hy, h, w = p["half_x"], p["half_y"], p["height"], p["wall"]
        box(sapien.Pose(p=[0, 0, w / 2]), [hx, hy, w / 2])
        box(sapien.Pose(p=[hx - w / 2, 0, h / 2]), [w / 2, hy, h / 2])
        box(sapien.Pose(p=[-hx + w / 2, 0, h / 2]), [w / 2, hy, h / 2])
        box(sapien.Pose(p=[0, hy - w / 2, h / 2]), [hx - w, w / 2, h / 2])
        box(sapien.Pose(p=[0, -hy + w / 2, h / 2]), [hx - w, w / 2, h / 2])
    elif inst.category in ("cup", "bowl"):
        r, h, w = p["radius"], p["height"], p["wall"]
        tilt = 0.0 if inst.category == "cup" else math.radians(25)
        base_r = r if inst.category == "cup" else r * 0.6
        builder.add_cylinder_collision(
            pose=sapien.Pose(p=[0, 0, w / 2], q=[math.cos(math.pi / 4), 0, math.sin(math.pi / 4), 0]),
            radius=base_r + w, half_length=w / 2, material=physical,
        )
        builder.add_cylinder_visual(
            pose=sapien.Pose(p=[0, 0, w / 2], q=[math.cos(math.pi / 4), 0, math.sin(math.pi / 4), 0]),
            radius=base_r + w, half_length=w / 2, material=material,
        )
        n_shapes += 1
        for pos, q, half in _ring_segments(base_r, h, w, 16, tilt):
            box(sapien.Pose(p=pos.tolist(), q=q.tolist()), half)
        if inst.category == "cup" and p["handle"]:
            hw = w / 2
            box(sapien.Pose(p=[r + w + 0.012, 0, h * 0.5]), [hw, 0.006, h * 0.3])
            box(sapien.Pose(p=[r + w + 0.006, 0, h * 0.8]), [0.006, 0.006, hw])
            box(sapien.Pose(p=[r + w + 0.006, 0, h * 0.2]), [0.006, 0.006, hw])
    builder.initial_pose = sapien.Pose(p=list(initial_xyz))
    actor = builder.build(name=name) if inst.category in DYNAMIC else builder.build_kinematic(name=name)
    built = len(actor._bodies[0].collision_shapes)
    if built < n_shapes:
        raise TaskError(f"instance {inst.id!r}: {n_shapes - built} of its {n_shapes} shapes failed to build")
    return actor
