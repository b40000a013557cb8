"""ManiSkill environments for the langcompo tasks, each described by a spec under ``tasks/``.

``LangcompoBallInBox-v1``, ``LangcompoCupOnPaper-v1`` and ``LangcompoPickToBowl-v1`` are built
here from the spec's slots and the instance file; the scene is rebuilt on every reset
(``reconfiguration_freq=1``) from a :class:`~langcompo.sim.layout.Layout` passed as
``options={"layout": ...}`` or drawn from the episode seed. ``LangcompoPickCube-v1``,
``LangcompoStackCube-v1`` and ``LangcompoPlaceSphere-v1`` are ManiSkill's own tasks and success
criteria, subclassed only to add the scene camera (and, for PickCube, to show the goal marker in it,
without which no image-based method can know the goal).

Every env has a fixed ``scene_camera`` (view 0), and one more sensor per further view of its spec
(``TaskSpec.views``): ``scene_camera_1``, ``scene_camera_2``, ... :func:`capture_scene` renders view
0 with the robot hidden (the paper's images show the scene before the robot moves, without the
robot); :func:`capture_views` renders every view at once. A task with a ``scan:`` spec also has
its depth cameras, ``scan_0``, ``scan_1``, ... (:func:`langcompo.sim.scan.capture_scan` renders them):
box_in_drawer's, and a stock task's variant scanned in 3-D.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, ClassVar

import numpy as np
import sapien
import torch
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.envs.tasks.tabletop.pick_cube import PickCubeEnv
from mani_skill.envs.tasks.tabletop.place_sphere import PlaceSphereEnv
from mani_skill.envs.tasks.tabletop.stack_cube import StackCubeEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.registration import register_env
from mani_skill.utils.scene_builder.table import TableSceneBuilder
from mani_skill.utils.structs.pose import Pose

from langcompo.errors import TaskError
from langcompo.sim.layout import Layout, Placement, sample_layouts
from langcompo.sim.objects import ObjectInstance, build_instance, load_instances
from langcompo.sim.spec import TABLETOP_ENV, CameraSpec, ScanSpec, TaskSpec, load_task

SCENE_CAMERA = "scene_camera"
SCAN_PREFIX = "scan_"  # the depth cameras of a task's scan: scan_0, scan_1, ...
ROBOT_BASE = (-0.615, 0.0, 0.0)


def view_camera_name(view: int) -> str:
    """The sensor name of scene camera ``view``: ``scene_camera`` for view 0, else ``scene_camera_<view>``."""
    return SCENE_CAMERA if view == 0 else f"{SCENE_CAMERA}_{view}"


def _scene_camera(camera: CameraSpec, name: str = SCENE_CAMERA) -> CameraConfig:
    pose = sapien_utils.look_at(eye=list(camera.eye), target=list(camera.target))
    return CameraConfig(name, pose, camera.width, camera.height, np.deg2rad(camera.fov), 0.01, 10.0)


def _human_camera() -> CameraConfig:
    pose = sapien_utils.look_at(eye=[0.55, 0.55, 0.55], target=[-0.1, 0.0, 0.1])
    return CameraConfig("render_camera", pose, 384, 384, 1.0, 0.01, 10.0)


class SceneCameraMixin:
    """Adds the spec's fixed scene cameras: view 0 (``camera=CameraSpec(...)`` overrides it) and the
    spec's further views (``views=(CameraSpec(...), ...)`` overrides those; ``()`` drops them), and
    the depth cameras of the spec's scan (``scan=ScanSpec(...)`` overrides it: a variant of a task
    scanned in 3-D)."""

    TASK: ClassVar[str]
    task_spec: TaskSpec
    camera_spec: CameraSpec
    view_specs: tuple[CameraSpec, ...]  # views 1 .. V-1
    scan_spec: ScanSpec | None

    def _init_spec(
        self, camera: CameraSpec | None, task: str | None = None,
        views: tuple[CameraSpec, ...] | None = None, scan: ScanSpec | None = None,
    ) -> None:
        self.task_spec = load_task(task or self.TASK)
        self.camera_spec = camera or self.task_spec.camera
        self.view_specs = self.task_spec.views if views is None else tuple(views)
        self.scan_spec = scan or self.task_spec.scan

    @property
    def scene_cameras(self) -> tuple[CameraSpec, ...]:
        """Every scene camera this env renders, view 0 first."""
        return (self.camera_spec, *self.view_specs)

    def _scene_camera_configs(self) -> list[CameraConfig]:
        """One sensor per scene camera, named by :func:`view_camera_name`, then one per scan camera
        (``scan_<k>``, the scan's shared resolution and field of view)."""
        configs = [_scene_camera(c, view_camera_name(v)) for v, c in enumerate(self.scene_cameras)]
        for k, cam in enumerate(self.scan_spec.cameras if self.scan_spec else ()):
            configs.append(_scene_camera(cam, f"{SCAN_PREFIX}{k}"))
        return configs

    @property
    def _default_sensor_configs(self) -> list[CameraConfig]:
        return self._scene_camera_configs()

    @property
    def _default_human_render_camera_configs(self) -> CameraConfig:
        return _human_camera()

    def object_positions(self) -> np.ndarray:
        """float [N, 3]: the slot objects' world positions, in spec order."""
        return np.stack([a.pose.p[0].cpu().numpy() for a in self.slot_actors]).astype(np.float32)


class LangcompoTabletopEnv(SceneCameraMixin, BaseEnv):
    """A table, a Panda, and the spec's object slots (plus distractors) built from instances.

    Keyword arguments beyond BaseEnv's: ``split`` (which instances a layout drawn from the seed
    uses), ``instances_file`` (a user's instance YAML), ``camera`` (a :class:`CameraSpec`, view 0)
    and ``views`` (the further scene cameras, default the spec's).
    """

    SUPPORTED_ROBOTS = ["panda"]
    SUCCESS_SPEED = 0.05  # m/s: an object still moving faster is not at rest

    def __init__(
        self,
        *args: Any,
        split: str = "train",
        instances_file: str | None = None,
        camera: CameraSpec | None = None,
        robot_init_qpos_noise: float = 0.0,
        task: str | None = None,
        views: tuple[CameraSpec, ...] | None = None,
        scan: ScanSpec | None = None,
        **kwargs: Any,
    ) -> None:
        self._init_spec(camera, task, views, scan)
        self.split = split
        self.instance_set = load_instances(instances_file or self.task_spec.instances_path())
        self.robot_init_qpos_noise = robot_init_qpos_noise
        self.layout: Layout | None = None
        kwargs.setdefault("reconfiguration_freq", 1)
        super().__init__(*args, robot_uids="panda", **kwargs)

    # -- scene ---------------------------------------------------------------------------------
    def _load_agent(self, options: dict) -> None:
        super()._load_agent(options, sapien.Pose(p=list(ROBOT_BASE)))

    def _episode_layout(self, options: dict) -> Layout:
        """The layout of ``options['layout']`` (a Layout or its JSON), else the one the episode seed draws."""
        layout = options.get("layout")
        if isinstance(layout, str):
            layout = Layout.from_json(layout)
        if layout is None:
            seed = int(self._episode_seed[0]) if self._episode_seed is not None else 0
            layout = sample_layouts(self.task_spec, self.instance_set, 1, self.split, seed)[0]
        return layout

    def _load_scene(self, options: dict) -> None:
        self.table_scene = TableSceneBuilder(self, robot_init_qpos_noise=self.robot_init_qpos_noise)
        self.table_scene.build()
        layout = self.layout = self._episode_layout(options)
        self.slot_instances: list[ObjectInstance] = [self.instance_set[p.instance] for p in layout.slots]
        self.distractor_instances = [self.instance_set[p.instance] for p in layout.distractors]
        self.slot_actors = [
            build_instance(self.scene, inst, slot.name, self._rest_xyz(inst, p))
            for slot, inst, p in zip(self.task_spec.slots, self.slot_instances, layout.slots)
        ]
        self.distractor_actors = [
            build_instance(self.scene, inst, f"distractor_{k}", self._rest_xyz(inst, p))
            for k, (inst, p) in enumerate(zip(self.distractor_instances, layout.distractors))
        ]
        for inst, actor in zip(
            [*self.slot_instances, *self.distractor_instances], [*self.slot_actors, *self.distractor_actors]
        ):
            if inst.category == "ball":  # a ball still rolling counts as failure: damp it
                for body in actor._bodies:
                    body.angular_damping = 2.0
                    body.linear_damping = 0.5

    @staticmethod
    def origin_height(inst: ObjectInstance) -> float:
        """How far above its lowest point an instance's actor origin is, m: centred shapes sit at half
        their height, meshes and the generated fixtures have their origin at the bottom."""
        if inst.is_mesh:
            return 0.0
        z = {
            "ball": inst.params.get("radius", 0),
            "cube": inst.params.get("half_size", 0),
            "cylinder": inst.params.get("half_height", 0),
            "carton": inst.params.get("half_z", 0),
        }
        return float(z.get(inst.category, 0.0))

    @classmethod
    def _rest_xyz(cls, inst: ObjectInstance, p: Placement) -> tuple[float, float, float]:
        """Actor origin resting on the table."""
        return (p.x, p.y, cls.origin_height(inst) + 1e-4)

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        with torch.device(self.device):
            self.table_scene.initialize(env_idx)
            for actor, inst, p in zip(
                [*self.slot_actors, *self.distractor_actors],
                [*self.slot_instances, *self.distractor_instances],
                [*self.layout.slots, *self.layout.distractors],
            ):
                actor.set_pose(
                    Pose.create_from_pq(torch.tensor([self._rest_xyz(inst, p)], dtype=torch.float32))
                )

    # -- success -------------------------------------------------------------------------------
    def _picked(self) -> tuple[Any, ObjectInstance]:
        k = next(i for i, s in enumerate(self.task_spec.slots) if s.role == "pick")
        return self.slot_actors[k], self.slot_instances[k]

    def _target(self) -> tuple[Any, ObjectInstance]:
        k = next(i for i, s in enumerate(self.task_spec.slots) if s.role == "place")
        return self.slot_actors[k], self.slot_instances[k]

    def evaluate(self) -> dict[str, torch.Tensor]:
        return self.placement_success(*self._picked(), *self._target())

    def objects(self) -> list[tuple[ObjectInstance, Any]]:
        """Every object in the scene as (instance, actor): the slots, then the distractors."""
        return list(zip(self.slot_instances, self.slot_actors)) + list(
            zip(self.distractor_instances, self.distractor_actors)
        )

    def placement_success(
        self, obj: Any, obj_inst: ObjectInstance, tgt: Any, tgt_inst: ObjectInstance
    ) -> dict[str, torch.Tensor]:
        """Whether ``obj`` rests in (box, bowl) or upright on (paper) ``tgt``, released and at rest.

        The task's success for its slots; multi-object trials call it for the prompted pair.
        """
        rel = obj.pose.p - tgt.pose.p  # [1, 3], in the target's frame (targets are not rotated)
        p = tgt_inst.params
        if tgt_inst.category == "box":
            inside = (rel[:, 0].abs() < p["half_x"] - p["wall"]) & (rel[:, 1].abs() < p["half_y"] - p["wall"])
            placed = inside & (rel[:, 2] < p["height"] + 0.01)
        elif tgt_inst.category == "bowl":
            placed = (torch.linalg.norm(rel[:, :2], dim=1) < p["radius"]) & (rel[:, 2] < p["height"] + 0.02)
        elif tgt_inst.category == "paper":
            bottom = rel[:, 2] - self.origin_height(obj_inst)  # the object's lowest point above the paper's
            on = (rel[:, 0].abs() < p["half_x"]) & (rel[:, 1].abs() < p["half_y"]) & (bottom < 0.01)
            up = obj.pose.to_transformation_matrix()[:, 2, 2] > 0.9  # the object's z axis points up
            placed = on & up
        else:
            raise NotImplementedError(f"no success test for target category {tgt_inst.category}")
        return self.placed_outcome(placed, obj)

    def placed_outcome(self, placed: torch.Tensor, obj: Any) -> dict[str, torch.Tensor]:
        """The success flags of ``obj`` where ``placed`` says it is in place: success needs it also
        released and at rest."""
        grasped = self.agent.is_grasping(obj)
        at_rest = torch.linalg.norm(obj.linear_velocity, dim=1) < self.SUCCESS_SPEED
        return {
            "success": placed & ~grasped & at_rest,
            "is_placed": placed,
            "is_grasped": grasped,
            "at_rest": at_rest,
        }

    def _get_obs_extra(self, info: dict) -> dict:
        return dict(tcp_pose=self.agent.tcp.pose.raw_pose)

    def get_info(self) -> dict:
        """A step's (and a reset's) info: the elapsed steps, without :meth:`evaluate`.

        ManiSkill evaluates success after every control step, for the step's info and reward; no
        caller reads them here (the demonstrators, the executor and the judges call ``evaluate()``
        when they need success), and the grasp test's contact query made it a fifth of a control
        step. Wall Avoidance's touches are tracked after every physics step, apart from it.
        """
        return {"elapsed_steps": self.elapsed_steps}

    def compute_dense_reward(self, obs: Any, action: torch.Tensor, info: dict) -> torch.Tensor:
        return torch.zeros(self.num_envs, device=self.device)  # no reward: imitation only

    def compute_normalized_dense_reward(self, obs: Any, action: torch.Tensor, info: dict) -> torch.Tensor:
        return self.compute_dense_reward(obs, action, info)



@register_env("LangcompoBallInBox-v1", max_episode_steps=200)
class BallInBoxEnv(LangcompoTabletopEnv):
    """Pick a ball and place it in a container (the paper's task 2)."""

    TASK = "ball_in_box"


@register_env("LangcompoCupOnPaper-v1", max_episode_steps=200)
class CupOnPaperEnv(LangcompoTabletopEnv):
    """Pick a cup and place it upright on a sheet of paper (the paper's task 3)."""

    TASK = "cup_on_paper"


@register_env("LangcompoPickToBowl-v1", max_episode_steps=200)
class PickToBowlEnv(LangcompoTabletopEnv):
    """Pick the prompted tabletop object and drop it into the bowl (the paper's task 1)."""

    TASK = "pick_to_bowl"


@register_env(TABLETOP_ENV, max_episode_steps=200)
class TabletopTaskEnv(LangcompoTabletopEnv):
    """Any pick-and-place task of the toolkit's categories from its spec alone (``task=NAME_OR_PATH``).

    The slots, categories, roles and ranges are the spec's; success is the target's category's rule
    (:meth:`placement_success`: in a box, in a bowl, upright on paper), released and at rest.
    """

    def __init__(self, *args: Any, task: str | None = None, **kwargs: Any) -> None:
        if task is None:
            raise TaskError(f"{TABLETOP_ENV} needs task=<a task name or spec path>")
        super().__init__(*args, task=task, **kwargs)


class StockTaskMixin(SceneCameraMixin):
    """ManiSkill's own task with the scene cameras and an optional layout of its objects."""

    def __init__(
        self, *args: Any, camera: CameraSpec | None = None, views: tuple[CameraSpec, ...] | None = None,
        scan: ScanSpec | None = None, **kwargs: Any,
    ) -> None:
        self._init_spec(camera, views=views, scan=scan)
        self.layout = None
        super().__init__(*args, **kwargs)

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        super()._initialize_episode(env_idx, options)
        self._apply_layout(options, self.slot_actors)

    def _apply_layout(self, options: dict, actors: list[Any]) -> None:
        """Move the task's objects to the xy of ``options['layout']``, and to its height and yaw
        where the layout sets them (else ManiSkill's own draw of them stays)."""
        layout = options.get("layout")
        if layout is None:
            return
        if isinstance(layout, str):
            layout = Layout.from_json(layout)
        self.layout = layout
        for actor, place in zip(actors, layout.slots):
            pose = actor.pose.raw_pose.clone()  # [1, 7]: position, quaternion (w, x, y, z)
            pose[:, 0], pose[:, 1] = place.x, place.y
            if place.z is not None:
                pose[:, 2] = place.z
            if place.yaw is not None:  # a turn about the world z axis, as ManiSkill draws it
                pose[:, 3:] = torch.tensor([np.cos(place.yaw / 2), 0.0, 0.0, np.sin(place.yaw / 2)])
            actor.set_pose(Pose.create_from_pq(pose[:, :3], pose[:, 3:]))


@register_env("LangcompoPickCube-v1", max_episode_steps=50)
class LangcompoPickCubeEnv(StockTaskMixin, PickCubeEnv):
    """ManiSkill's PickCube-v1 with the scene camera; the goal marker is visible in it."""

    TASK = "pick_cube"

    def _load_scene(self, options: dict) -> None:
        super()._load_scene(options)
        self._hidden_objects.remove(self.goal_site)
        self.slot_actors = [self.cube, self.goal_site]


@register_env("LangcompoStackCube-v1", max_episode_steps=50)
class LangcompoStackCubeEnv(StockTaskMixin, StackCubeEnv):
    """ManiSkill's StackCube-v1 with the scene camera."""

    TASK = "stack_cube"

    def _load_scene(self, options: dict) -> None:
        super()._load_scene(options)
        self.slot_actors = [self.cubeA, self.cubeB]


@register_env("LangcompoPlaceSphere-v1", max_episode_steps=50)
class LangcompoPlaceSphereEnv(StockTaskMixin, PlaceSphereEnv):
    """ManiSkill's PlaceSphere-v1 (the blue sphere into the shallow bin) with the scene camera."""

    TASK = "place_sphere"

    def _load_scene(self, options: dict) -> None:
        super()._load_scene(options)
        self.slot_actors = [self.obj, self.bin]


@contextmanager
def robot_hidden(env: BaseEnv) -> Iterator[None]:
    """Make the robot's render bodies invisible inside the block; physics is untouched."""
    base = env.unwrapped
    hidden = []
    for link in base.agent.robot.get_links():
        for obj in link._objs:
            body = obj.entity.find_component_by_type(sapien.render.RenderBodyComponent)
            if body is not None and body.visibility > 0:
                hidden.append((body, body.visibility))
                body.visibility = 0.0
    try:
        yield
    finally:
        for body, visibility in hidden:
            body.visibility = visibility


def _capture(env: BaseEnv, names: list[str]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Render the named cameras with the robot hidden, after one render update: per camera
    (rgb uint8 [H, W, 3], segmentation int32 [H, W])."""
    base = env.unwrapped
    with robot_hidden(env):
        base.scene.update_render(update_sensors=True, update_human_render_cameras=False)
        cameras = [base.scene.sensors[name] for name in names]
        for camera in cameras:
            camera.capture()
        obs = [c.get_obs(rgb=True, depth=False, segmentation=True, position=False) for c in cameras]
    rgb = [o["rgb"][0].cpu().numpy().astype(np.uint8) for o in obs]  # [H, W, 3] each
    seg = [o["segmentation"][0, ..., 0].cpu().numpy().astype(np.int32) for o in obs]  # [H, W] each
    return list(zip(rgb, seg))


def capture_scene(env: BaseEnv) -> tuple[np.ndarray, np.ndarray]:
    """Render the scene camera with the robot hidden: (rgb uint8 [H, W, 3], segmentation int32 [H, W]).

    The robot's render bodies are made invisible for this one capture; physics is untouched.
    """
    return _capture(env, [SCENE_CAMERA])[0]


def capture_views(env: BaseEnv) -> list[tuple[np.ndarray, np.ndarray]]:
    """Render every scene camera with the robot hidden, view 0 first: per view (rgb uint8 [H, W, 3],
    segmentation int32 [H, W]), all of the same moment (one render update, one hiding of the robot).

    An env that was given views but registers no sensor for one (it overrides the sensor configs
    without :meth:`SceneCameraMixin._scene_camera_configs`) raises a one-line TaskError.
    """
    base = env.unwrapped
    names = [view_camera_name(v) for v in range(1 + len(getattr(base, "view_specs", ())))]
    missing = [name for name in names if name not in base.scene.sensors]
    if missing:
        raise TaskError(
            f"{type(base).__name__} has no {missing[0]} sensor for its task's view {names.index(missing[0])}"
        )
    return _capture(env, names)


def slot_segmentation_ids(env: BaseEnv) -> np.ndarray:
    """int32 [N]: each slot actor's id in the segmentation image."""
    return np.array([int(a.per_scene_id[0]) for a in env.unwrapped.slot_actors], dtype=np.int32)
