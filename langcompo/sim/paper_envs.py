"""The paper's four simulation tasks as ManiSkill environments (its Table I benchmark).

``LangcompoWallAvoidance-v1``, ``LangcompoInclinePickPlace-v1``, ``LangcompoCupStacking-v1`` and
``LangcompoCubeStacking-v1``: a table, the Panda and the spec's slots built from
``tasks/instances_paper.yaml``, rebuilt on every reset from a layout like the other tabletop
tasks (:class:`~langcompo.sim.envs.LangcompoTabletopEnv`). The fixtures these tasks add (walls,
a goal disc, platforms) are kinematic actors built here; the cuboid, cups and cubes are the
shared categories. Each env's docstring states its success rule; the scripted demonstrators are
in :mod:`langcompo.sim.paper_scripted`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sapien
import torch
from mani_skill.utils.registration import register_env

from langcompo.errors import TaskError
from langcompo.sim.envs import LangcompoTabletopEnv
from langcompo.sim.layout import Placement
from langcompo.sim.objects import PAPER_CATEGORIES, ObjectInstance, build_instance
from langcompo.sim.paper_scripted import REACH_Z, cube_stacking_plan, wall_plan
from langcompo.sim.spec import TaskSpec

WALL_CENTRE_X = -0.01  # world x of every wall's middle: a wall spans WALL_CENTRE_X +- half_length
CONTACT_FORCE = 1e-3  # N: a net contact force on a wall above this is a touch
GOAL_RADIUS = 0.02  # m: the TCP within this of the goal point has reached it
STACK_TOLERANCE = 0.012  # m: how far a stacked cube may sit off its support's centre (xy) and height


def build_fixture(scene: Any, inst: ObjectInstance, name: str, place: Placement) -> Any:
    """A kinematic wall, goal disc or platform; its origin at the table surface below ``place``.

    A wall's origin is its opening's centre: two boxes leave a gap ``opening`` wide along x, and
    together span ``WALL_CENTRE_X +- half_length`` whatever the opening's position.
    """
    builder = scene.create_actor_builder()
    material = sapien.render.RenderMaterial(base_color=[*inst.color, 1.0], roughness=0.7)
    physical = sapien.pysapien.physx.PhysxMaterial(static_friction=1.0, dynamic_friction=1.0, restitution=0.0)
    p = inst.params
    boxes: list[tuple[list[float], list[float]]] = []  # (centre, half sizes) in the actor frame
    if inst.category == "wall":
        h, t, gap = float(p["height"]), float(p["thickness"]), float(p["opening"]) / 2
        lo, hi = (
            WALL_CENTRE_X - float(p["half_length"]) - place.x,
            WALL_CENTRE_X + float(p["half_length"]) - place.x,
        )
        if not (lo < -gap and gap < hi):
            raise TaskError(f"wall {inst.id!r}: the opening at x = {place.x:.3f} lies outside the wall")
        boxes += [
            ([(lo - gap) / 2, 0, h / 2], [(-gap - lo) / 2, t / 2, h / 2]),
            ([(hi + gap) / 2, 0, h / 2], [(hi - gap) / 2, t / 2, h / 2]),
        ]
    elif inst.category == "platform":
        boxes.append(
            ([0, 0, float(p["height"]) / 2], [float(p["half_x"]), float(p["half_y"]), float(p["height"]) / 2])
        )
    elif inst.category == "goal":
        vertical = sapien.Pose(
            p=[0, 0, 0.001], q=[np.cos(np.pi / 4), 0, np.sin(np.pi / 4), 0]
        )  # PhysX cylinders lie along x
        builder.add_cylinder_visual(
            pose=vertical, radius=float(p["radius"]), half_length=0.001, material=material
        )
        builder.add_cylinder_collision(
            pose=vertical, radius=float(p["radius"]), half_length=0.001, material=physical
        )
    else:
        raise TaskError(f"instance {inst.id!r}: {inst.category} is not a fixture of the paper's tasks")
    for centre, half in boxes:
        builder.add_box_collision(pose=sapien.Pose(p=centre), half_size=half, material=physical)
        builder.add_box_visual(pose=sapien.Pose(p=centre), half_size=half, material=material)
    builder.initial_pose = sapien.Pose(p=[place.x, place.y, 0.0])
    return builder.build_kinematic(name=name)


class PaperTaskEnv(LangcompoTabletopEnv):
    """A tabletop task of the paper's simulation benchmark; fixtures built by :func:`build_fixture`."""

    def _load_scene(self, options: dict) -> None:
        from mani_skill.utils.scene_builder.table import TableSceneBuilder

        self.table_scene = TableSceneBuilder(self, robot_init_qpos_noise=self.robot_init_qpos_noise)
        self.table_scene.build()
        layout = self.layout = self._episode_layout(options)
        self.slot_instances = [self.instance_set[p.instance] for p in layout.slots]
        for slot, inst in zip(self.task_spec.slots, self.slot_instances):
            if inst.category not in slot.categories:
                raise TaskError(
                    f"{self.task_spec.name}: slot {slot.name!r} takes {'/'.join(slot.categories)}, "
                    f"got {inst.id!r}"
                )
        self.slot_actors = [
            build_fixture(self.scene, inst, slot.name, p) if inst.category in PAPER_CATEGORIES
            else build_instance(self.scene, inst, slot.name, self._rest_xyz(inst, p))
            for slot, inst, p in zip(self.task_spec.slots, self.slot_instances, layout.slots)
        ]  # fmt: skip
        self.distractor_instances, self.distractor_actors = [], []

    @classmethod
    def _rest_xyz(cls, inst: ObjectInstance, p: Placement) -> tuple[float, float, float]:
        """Actor origin resting on the table; the fixtures stand on it exactly, without the clearance."""
        return (p.x, p.y, cls.origin_height(inst) + (1e-4 if inst.category not in PAPER_CATEGORIES else 0.0))

    def _at_rest(self, actor: Any) -> torch.Tensor:
        return torch.linalg.norm(actor.linear_velocity, dim=1) < self.SUCCESS_SPEED

    def _released(self, actor: Any) -> torch.Tensor:
        return ~self.agent.is_grasping(actor)


@register_env("LangcompoWallAvoidance-v1", max_episode_steps=200)
class WallAvoidanceEnv(PaperTaskEnv):
    """Reach the goal through the opening of each of two walls, touching neither.

    Slots: ``wall_1``, ``wall_2`` (their x: the opening's centre; fixed y), ``goal`` (a disc on the
    table). Success: the TCP is within ``GOAL_RADIUS`` of the goal point (``REACH_Z`` above the
    disc's centre) and, since the last reset, no contact force on either wall exceeded
    ``CONTACT_FORCE`` (checked after every physics step, so a touch anywhere in the execution
    counts, not just at its end).
    """

    TASK = "wall_avoidance"

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        super()._initialize_episode(env_idx, options)
        self.wall_touched = torch.zeros(1, dtype=torch.bool, device=self.device)

    def _after_simulation_step(self) -> None:
        if not hasattr(self, "wall_touched"):
            return  # physics steps before the first episode is initialised
        for wall in self.slot_actors[:2]:
            self.wall_touched |= torch.linalg.norm(wall.get_net_contact_forces(), dim=1) > CONTACT_FORCE

    def goal_point(self) -> torch.Tensor:
        """[1, 3] the point the TCP is to reach."""
        return self.slot_actors[2].pose.p + torch.tensor([[0.0, 0.0, REACH_Z]], device=self.device)

    def evaluate(self) -> dict[str, torch.Tensor]:
        dist = torch.linalg.norm(self.agent.tcp.pose.p - self.goal_point(), dim=1)
        reached = dist < GOAL_RADIUS
        touched = self.wall_touched.clone() if hasattr(self, "wall_touched") else torch.zeros_like(reached)
        return {
            "success": reached & ~touched,
            "reached": reached,
            "wall_touched": touched,
            "goal_distance": dist,
        }

    def scripted_plan(self, spec: TaskSpec, start_pos: np.ndarray, start_quat: np.ndarray):
        """TCP targets pos [T, 3], quat [T, 4], gripper [T] (closed throughout) and phase starts [P]."""
        pos = self.object_positions()
        return wall_plan(spec, pos[0], pos[1], pos[2], self.slot_instances[0], start_pos, start_quat)


@register_env("LangcompoInclinePickPlace-v1", max_episode_steps=200)
class InclinePickPlaceEnv(PaperTaskEnv):
    """Pick the cuboid and place it on the platform, whose height varies.

    Success: the cuboid's centre lies over the platform's top (within its half extents) at the
    platform's height plus the cuboid's half height (within 1 cm), released and at rest. The
    scripted demonstrator is the shared top-down one (:mod:`langcompo.sim.scripted`).
    """

    TASK = "incline_pick_place"

    def evaluate(self) -> dict[str, torch.Tensor]:
        (cuboid, platform), (ci, pi) = self.slot_actors, self.slot_instances
        rel = cuboid.pose.p - platform.pose.p  # [1, 3]; the platform's origin is its bottom centre
        over = (rel[:, 0].abs() < pi.params["half_x"]) & (rel[:, 1].abs() < pi.params["half_y"])
        on = over & ((rel[:, 2] - pi.params["height"] - ci.params["half_z"]).abs() < 0.01)
        return self.placed_outcome(on, cuboid)


@register_env("LangcompoCupStacking-v1", max_episode_steps=200)
class CupStackingEnv(PaperTaskEnv):
    """Put the small cup inside the large one; both cups' sizes vary.

    Success: the small cup's base centre lies within the large cup's inner radius of its axis
    (horizontally) and at most 2 cm above its base, the small cup upright (its axis within about
    25 degrees of vertical), released and at rest. The scripted demonstrator is the shared
    top-down one: it releases the small cup 1.5 cm above the large cup's rim.
    """

    TASK = "cup_stacking"

    def evaluate(self) -> dict[str, torch.Tensor]:
        (small, large), (_, li) = self.slot_actors, self.slot_instances
        rel = small.pose.p - large.pose.p  # [1, 3]; cups have their origin at the base centre
        inside = (torch.linalg.norm(rel[:, :2], dim=1) < li.params["radius"]) & (rel[:, 2] < 0.02)
        upright = small.pose.to_transformation_matrix()[:, 2, 2] > 0.9
        return self.placed_outcome(inside & upright, small)


@register_env("LangcompoCubeStacking-v1", max_episode_steps=300)
class CubeStackingEnv(PaperTaskEnv):
    """Stack three cubes: the green (middle) cube onto the red (base) one, then the blue (top) onto the green.

    Success: each upper cube's centre lies within ``STACK_TOLERANCE`` of its support's centre
    horizontally and of the support's centre height plus both half sizes vertically (a tower of
    three), no cube is grasped and all three are at rest.
    """

    TASK = "cube_stacking"

    def evaluate(self) -> dict[str, torch.Tensor]:
        actors, insts = self.slot_actors, self.slot_instances
        halves = [float(i.params["half_size"]) for i in insts]

        def on(k: int) -> torch.Tensor:
            rel = actors[k].pose.p - actors[k - 1].pose.p
            flat = torch.linalg.norm(rel[:, :2], dim=1) < STACK_TOLERANCE
            return flat & ((rel[:, 2] - halves[k] - halves[k - 1]).abs() < STACK_TOLERANCE)

        middle_on, top_on = on(1), on(2)
        released = self._released(actors[1]) & self._released(actors[2])
        at_rest = self._at_rest(actors[0]) & self._at_rest(actors[1]) & self._at_rest(actors[2])
        return {
            "success": middle_on & top_on & released & at_rest,
            "middle_on_base": middle_on,
            "top_on_middle": top_on,
            "is_grasped": ~released,
            "at_rest": at_rest,
        }

    def scripted_plan(self, spec: TaskSpec, start_pos: np.ndarray, start_quat: np.ndarray):
        """TCP targets pos [T, 3], quat [T, 4], gripper [T] (two grasps) and phase starts [P]."""
        return cube_stacking_plan(spec, self.object_positions(), self.slot_instances, start_pos, start_quat)
