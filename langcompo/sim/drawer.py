"""The ``box_in_drawer`` task: a cabinet with a drawer (an articulation) and a carton box.

Geometry (world frame; the robot stands at x = -0.615 facing +x). The cabinet's front face is at
``x_front`` = the top of the drawer slot's x range and the drawer opens towards the robot (-x)
along one prismatic joint, limits ``[0, max_opening]``. The drawer slot's placement x is the
drawer's position: the initial opening is ``x_front - x``. Beside the drawer bay (on the -y side)
the cabinet has an open, low-walled compartment standing on the table, where the carton box
starts (the box slot's x, y range lies inside it). A vertical bar handle stands off the drawer's
front panel; it is grasped from the front (the gripper's approach axis along +x, fingers closing
along y).

Cabinet frame: origin at the front face of the drawer bay, centred on the bay, at table height;
u = depth into the cabinet (+x world), y across, z up. The drawer link's origin is the inner face
of its front panel, at table height: it coincides with the cabinet frame when closed.

Success (from the simulator's state): the box's centre lies inside the drawer's interior (in the
drawer link's frame), the box is at rest and not grasped.

The scripted demonstrator (:func:`drawer_plan`) withdraws from above the cabinet, turns the gripper
from top-down to the front grasp, grasps the handle, pulls the drawer to ``open_to``, lets go, backs
off, turns back to top-down, picks the box and lowers it into the drawer's exposed part. Each phase
has the spec's fixed length (time alignment by construction); orientation is slerped within a phase
and kept sign-continuous.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import sapien
import torch
from mani_skill.utils.registration import register_env
from mani_skill.utils.scene_builder.table import TableSceneBuilder
from mani_skill.utils.structs.pose import Pose

from langcompo.errors import TaskError
from langcompo.sim.envs import LangcompoTabletopEnv
from langcompo.sim.layout import Layout
from langcompo.sim.objects import ObjectInstance
from langcompo.sim.scripted import min_jerk
from langcompo.sim.spec import TaskSpec
from langcompo.types import GRIPPER_CLOSED, GRIPPER_OPEN

DRAWER_PHASES = (
    "withdraw", "orient", "approach_handle", "grasp_handle", "pull", "release_handle", "back_off", "rise",
    "approach_box", "descend", "grasp", "lift", "transport", "lower", "release", "retreat",
)  # fmt: skip
CLOSED_PHASES = {"grasp_handle", "pull", "grasp", "lift", "transport", "lower"}
WITHDRAW_X, WITHDRAW_Z = -0.13, 0.20  # first move back and up, clear of the cabinet, still top-down
HANDLE_PREGRASP = 0.10  # metres in front of the handle before the straight approach
BACK_OFF = 0.07  # metres backed off the handle after letting go
BOX_PREGRASP = 0.10
CARRY_Z = 0.23  # TCP height while carrying the box over the cabinet
RELEASE_DROP = 0.008  # box bottom above the drawer floor at release
FRONT_PITCH = -math.radians(60)  # about world y: from top-down to the front grasp, tilted 30 deg down
PICK_YAW = math.pi / 2  # about world z: the box is grasped across x, clear of the bay's tall side wall


@dataclass(frozen=True)
class DrawerGeometry:
    """The cabinet's dimensions (metres) from a ``cabinet`` instance, with defaults."""

    bay_width: float
    depth: float
    height: float
    max_opening: float
    open_to: float
    plinth: float = 0.035
    wall: float = 0.012
    drawer_wall: float = 0.008
    drawer_wall_height: float = 0.06
    handle_standoff: float = 0.035
    handle_half: float = 0.007  # half thickness of the bar
    handle_half_length: float = 0.035
    compartment_width: float = 0.18
    compartment_height: float = 0.035

    @classmethod
    def of(cls, inst: ObjectInstance) -> DrawerGeometry:
        p = inst.params
        known = {k: float(v) for k, v in p.items() if k in cls.__dataclass_fields__}
        known.setdefault("open_to", float(p["max_opening"]) - 0.01)
        geo = cls(**known)
        if not 0 < geo.open_to <= geo.max_opening:
            raise TaskError(f"cabinet {inst.id!r}: open_to must lie in (0, max_opening]")
        return geo

    # -- derived, in the cabinet / drawer frame ---------------------------------------------------
    @property
    def floor_top(self) -> float:
        """Height of the drawer floor's top above the table."""
        return self.plinth + 0.003 + self.drawer_wall

    @property
    def drawer_length(self) -> float:
        """Inside length of the drawer along u (front panel to back wall)."""
        return self.depth - self.wall - 0.012

    @property
    def inner_half_width(self) -> float:
        return self.bay_width / 2 - 0.004 - self.drawer_wall

    @property
    def handle_u(self) -> float:
        """The handle bar's centre along u (negative: in front of the drawer)."""
        return -self.wall - 0.001 - self.handle_standoff

    @property
    def handle_z(self) -> float:
        return (self.plinth + self.height) / 2

    def interior(self) -> tuple[np.ndarray, np.ndarray]:
        """The drawer's interior as (lo, hi) in the drawer link's frame."""
        lo = np.array([0.0, -self.inner_half_width, self.floor_top])
        hi = np.array(
            [
                self.drawer_length - self.drawer_wall,
                self.inner_half_width,
                self.floor_top + self.drawer_wall_height,
            ]
        )
        return lo, hi


def build_cabinet(
    scene: Any, inst: ObjectInstance, front_xy: tuple[float, float], name: str = "cabinet"
) -> Any:
    """Build the cabinet articulation (fixed root ``body``, prismatic ``drawer`` link with its handle)."""
    geo = DrawerGeometry.of(inst)
    p = inst.params
    body_mat = sapien.render.RenderMaterial(base_color=[*inst.color, 1.0], roughness=0.7)
    drawer_mat = sapien.render.RenderMaterial(
        base_color=[*p.get("drawer_color", inst.color), 1.0], roughness=0.6
    )
    handle_mat = sapien.render.RenderMaterial(
        base_color=[*p.get("handle_color", (0.15, 0.15, 0.15)), 1.0], roughness=0.4
    )
    physical = sapien.pysapien.physx.PhysxMaterial(static_friction=1.0, dynamic_friction=1.0, restitution=0.0)

    builder = scene.create_articulation_builder()
    builder.initial_pose = sapien.Pose(p=[front_xy[0], front_xy[1], 0.0])
    shapes = {"body": 0, "drawer": 0}

    def box(link: Any, key: str, lo: list[float], hi: list[float], material: Any) -> None:
        centre = [(a + b) / 2 for a, b in zip(lo, hi)]
        half = [(b - a) / 2 for a, b in zip(lo, hi)]
        link.add_box_collision(pose=sapien.Pose(p=centre), half_size=half, material=physical)
        link.add_box_visual(pose=sapien.Pose(p=centre), half_size=half, material=material)
        shapes[key] += 1

    t, d, h, hw = geo.wall, geo.depth, geo.height, geo.bay_width / 2
    body = builder.create_link_builder()
    body.set_name("body")
    box(body, "body", [0, -hw - t, 0], [d, hw + t, geo.plinth], body_mat)  # plinth under the bay
    box(body, "body", [0, hw, geo.plinth], [d, hw + t, h], body_mat)  # side walls
    box(body, "body", [0, -hw - t, geo.plinth], [d, -hw, h], body_mat)
    box(body, "body", [d - t, -hw, geo.plinth], [d, hw, h - t], body_mat)  # back
    box(body, "body", [0, -hw, h - t], [d, hw, h], body_mat)  # top
    cw, ch, y0 = geo.compartment_width, geo.compartment_height, -hw - t  # compartment on the -y side
    box(body, "body", [0, y0 - cw - t, 0], [d, y0 - cw, ch], body_mat)  # its outer wall
    box(body, "body", [0, y0 - cw, 0], [t, y0, ch], body_mat)  # front
    box(body, "body", [d - t, y0 - cw, 0], [d, y0, ch], body_mat)  # back

    drawer = builder.create_link_builder(body)
    drawer.set_name("drawer")
    dw, L, z0 = geo.drawer_wall, geo.drawer_length, geo.plinth + 0.003
    iw = hw - 0.004
    # front panel
    box(
        drawer,
        "drawer",
        [-t - 0.001, -hw - t + 0.002, geo.plinth + 0.002],
        [-0.001, hw + t - 0.002, h - 0.002],
        drawer_mat,
    )
    box(drawer, "drawer", [0, -iw, z0], [L, iw, z0 + dw], drawer_mat)  # floor
    top = geo.floor_top + geo.drawer_wall_height
    box(drawer, "drawer", [0, iw - dw, z0 + dw], [L, iw, top], drawer_mat)  # sides
    box(drawer, "drawer", [0, -iw, z0 + dw], [L, -iw + dw, top], drawer_mat)
    box(drawer, "drawer", [L - dw, -iw + dw, z0 + dw], [L, iw - dw, top], drawer_mat)  # back
    hu, hh, hl, hz = geo.handle_u, geo.handle_half, geo.handle_half_length, geo.handle_z
    box(drawer, "drawer", [hu - hh, -hh, hz - hl], [hu + hh, hh, hz + hl], handle_mat)  # the bar
    for zc in (hz - hl + 0.006, hz + hl - 0.006):  # its two standoffs
        box(drawer, "drawer", [hu + hh, -0.005, zc - 0.005], [-t - 0.001, 0.005, zc + 0.005], handle_mat)
    flip = [0.0, 0.0, 0.0, 1.0]  # the joint's x axis points along -x world: positive q opens
    drawer.set_joint_name("drawer_joint")
    drawer.set_joint_properties(
        type="prismatic",
        limits=[[0.0, geo.max_opening]],
        pose_in_parent=sapien.Pose(q=flip),
        pose_in_child=sapien.Pose(q=flip),
        friction=0.2,
        damping=5.0,
    )
    cabinet = builder.build(name=name, fix_root_link=True)
    for link in cabinet.get_links():
        key = link.name.split("_")[-1] if link.name.split("_")[-1] in shapes else link.name
        built = len(link._bodies[0].collision_shapes)
        if key in shapes and built < shapes[key]:
            raise TaskError(
                f"cabinet {inst.id!r}: {shapes[key] - built} of the {key}'s {shapes[key]} shapes "
                f"failed to build"
            )
    return cabinet


@register_env("LangcompoBoxInDrawer-v1", max_episode_steps=300)
class BoxInDrawerEnv(LangcompoTabletopEnv):
    """Open the drawer by its handle, pick the carton box and place it in the drawer (the paper's task 4).

    ``slot_actors`` = [drawer link, box]: the drawer slot is the moving drawer (with its handle);
    the cabinet's body is background.
    """

    TASK = "box_in_drawer"

    def _load_scene(self, options: dict) -> None:
        self.table_scene = TableSceneBuilder(self, robot_init_qpos_noise=self.robot_init_qpos_noise)
        self.table_scene.build()
        layout = self.layout = self._episode_layout(options)
        self.slot_instances = [self.instance_set[p.instance] for p in layout.slots]
        cab_inst, box_inst = self.slot_instances
        if cab_inst.category != "cabinet" or box_inst.category != "carton":
            raise TaskError("box_in_drawer needs a cabinet and a carton instance")
        self.geometry = DrawerGeometry.of(cab_inst)
        self.front_x = float(self.task_spec.slots[0].x[1])
        self.cabinet = build_cabinet(self.scene, cab_inst, (self.front_x, layout.slots[0].y))
        self.drawer_link = self.cabinet.links_map["drawer"]
        self.drawer_joint = self.cabinet.active_joints[0]
        self.box = self._build_box(box_inst, layout.slots[1])
        self.slot_actors = [self.drawer_link, self.box]
        self.distractor_instances, self.distractor_actors = [], []

    def _build_box(self, inst: ObjectInstance, place: Any) -> Any:
        from langcompo.sim.objects import build_instance

        return build_instance(self.scene, inst, "box", self._box_xyz(inst, place))

    @staticmethod
    def _box_xyz(inst: ObjectInstance, place: Any) -> tuple[float, float, float]:
        return (place.x, place.y, float(inst.params["half_z"]) + 1e-4)

    def opening_of(self, layout: Layout) -> float:
        """The initial opening a layout asks for: the front face's x minus the drawer slot's x."""
        return float(np.clip(self.front_x - layout.slots[0].x, 0.0, self.geometry.max_opening))

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        with torch.device(self.device):
            self.table_scene.initialize(env_idx)
            self.cabinet.set_qpos(torch.tensor([[self.opening_of(self.layout)]], dtype=torch.float32))
            self.cabinet.set_qvel(torch.zeros((1, 1)))
            xyz = self._box_xyz(self.slot_instances[1], self.layout.slots[1])
            self.box.set_pose(Pose.create_from_pq(torch.tensor([xyz], dtype=torch.float32)))

    @property
    def opening(self) -> float:
        """The drawer's current opening (metres)."""
        return float(self.cabinet.get_qpos()[0, 0])

    def evaluate(self) -> dict[str, torch.Tensor]:
        lo, hi = (torch.as_tensor(v, dtype=torch.float32) for v in self.geometry.interior())
        rel = self.box.pose.p - self.drawer_link.pose.p  # the drawer link is not rotated
        inside = ((rel[:, :2] > lo[:2]) & (rel[:, :2] < hi[:2])).all(dim=1)
        inside &= (rel[:, 2] > lo[2]) & (rel[:, 2] < hi[2])
        grasped = self.agent.is_grasping(self.box)
        at_rest = torch.linalg.norm(self.box.linear_velocity, dim=1) < self.SUCCESS_SPEED
        opening = self.cabinet.get_qpos()[:, 0]
        return {
            "success": inside & ~grasped & at_rest,
            "is_placed": inside,
            "is_grasped": grasped,
            "at_rest": at_rest,
            "opening": opening,
        }

    def objects(self) -> list[tuple[ObjectInstance, Any]]:
        return list(zip(self.slot_instances, self.slot_actors))

    # -- the scripted demonstrator ---------------------------------------------------------------
    def scripted_plan(self, spec: TaskSpec, start_pos: np.ndarray, start_quat: np.ndarray):
        """TCP targets pos [T, 3], quat [T, 4] (w, x, y, z), gripper [T] and phase starts [P]."""
        box_xyz = self.box.pose.p[0].cpu().numpy().astype(float)
        return drawer_plan(
            spec, self.geometry, (self.front_x, float(self.layout.slots[0].y)), self.opening, box_xyz,
            self.slot_instances[1], start_pos, start_quat,
        )


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])  # fmt: skip


def slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Spherical interpolation of unit quaternions (w, x, y, z); takes the short way."""
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    dot = float(np.dot(q0, q1))
    if dot < 0:
        q1, dot = -q1, -dot
    if dot > 0.9995:
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = math.acos(dot)
    return (math.sin((1 - s) * theta) * q0 + math.sin(s * theta) * q1) / math.sin(theta)


def _world_rotated(quat: np.ndarray, axis: int, angle: float) -> np.ndarray:
    """``quat`` rotated by ``angle`` about world axis ``axis`` (0 x, 1 y, 2 z), sign kept near ``quat``."""
    r = np.zeros(4)
    r[0], r[1 + axis] = math.cos(angle / 2), math.sin(angle / 2)
    q = _qmul(r, np.asarray(quat, float))
    return q if np.dot(q, quat) >= 0 else -q


def front_quat(down_quat: np.ndarray) -> np.ndarray:
    """The front-grasp orientation: the top-down one pitched about world y so the gripper points
    forward (+x) and 30 degrees down; the fingers still close along world y."""
    return _world_rotated(down_quat, 1, FRONT_PITCH)


def approach_axis(quat: np.ndarray) -> np.ndarray:
    """The gripper's approach direction (the TCP's z axis) in the world frame."""
    w, x, y, z = quat
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def drawer_plan(
    spec: TaskSpec,
    geo: DrawerGeometry,
    front_xy: tuple[float, float],
    opening: float,
    box_xyz: np.ndarray,
    box: ObjectInstance,
    start_pos: np.ndarray,
    start_quat: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The scripted 6-DoF demonstration: pos [T, 3], quat [T, 4], gripper [T], phase starts [P]."""
    missing = [p for p in DRAWER_PHASES if p not in spec.phases]
    if missing or list(spec.phases) != list(DRAWER_PHASES):
        raise ValueError(
            f"task {spec.name}: drawer demonstrations need the phases {list(DRAWER_PHASES)} in order"
        )
    fx, fy = front_xy
    down = np.asarray(start_quat, float) / np.linalg.norm(start_quat)
    front = front_quat(down)
    pick = _world_rotated(down, 2, PICK_YAW)
    axis = approach_axis(front)
    handle0 = np.array([fx - opening + geo.handle_u, fy, geo.handle_z])
    handle1 = np.array([fx - geo.open_to + geo.handle_u, fy, geo.handle_z])
    hz = float(box.params["half_z"])
    grasp = np.array([box_xyz[0], box_xyz[1], hz])
    # the exposed part of the open drawer runs from its front panel's inner face to the cabinet's front
    place_x = fx - geo.open_to / 2
    release = np.array([place_x, fy, geo.floor_top + RELEASE_DROP + hz])
    waypoints = {
        "withdraw": (np.array([WITHDRAW_X, fy / 2, WITHDRAW_Z]), down),
        "orient": (handle0 - HANDLE_PREGRASP * axis, front),
        "approach_handle": (handle0, front),
        "grasp_handle": (handle0, front),
        "pull": (handle1, front),
        "release_handle": (handle1, front),
        "back_off": (handle1 - BACK_OFF * axis, front),
        "rise": (np.array([handle1[0] - BACK_OFF * axis[0], fy, CARRY_Z]), down),
        "approach_box": (np.array([grasp[0], grasp[1], CARRY_Z]), pick),
        "descend": (grasp, pick),
        "grasp": (grasp, pick),
        "lift": (np.array([grasp[0], grasp[1], CARRY_Z]), pick),
        "transport": (np.array([release[0], release[1], CARRY_Z]), down),
        "lower": (release, down),
        "release": (release, down),
        "retreat": (release + [0, 0, 0.10], down),
    }
    pos, quat, grip, phases = [], [], [], []
    cur_p, cur_q = np.asarray(start_pos, float), down
    for name in DRAWER_PHASES:
        phases.append(len(pos))
        goal_p, goal_q = waypoints[name]
        if np.dot(goal_q, cur_q) < 0:
            goal_q = -goal_q
        for s in min_jerk(spec.phases[name]):
            pos.append(cur_p + s * (goal_p - cur_p))
            quat.append(slerp(cur_q, goal_q, float(s)))
            grip.append(GRIPPER_CLOSED if name in CLOSED_PHASES else GRIPPER_OPEN)
        cur_p, cur_q = goal_p, goal_q
    return np.asarray(pos), np.asarray(quat), np.asarray(grip, np.float32), np.asarray(phases, np.int32)
