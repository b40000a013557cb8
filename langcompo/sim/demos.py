"""Recording demonstrations: scripted ones for our tasks, ManiSkill's mplib solutions for stock ones.

Either way a demonstration is recorded as the TCP pose actually reached at every control step (world
frame) with the gripper command, the phase starts, the scene-camera image taken before the robot
moves (robot hidden), its ground-truth segmentation and the coarse rectangle masks the paper
annotates; a task with further scene cameras (``TaskSpec.views``) records each of them the same way,
at the same moment, as the Demo's ``views``. A demonstration that fails the task, or whose phase
structure differs from the spec, is dropped (the caller counts it). An env with its own 6-DoF
demonstrator (a ``scripted_plan`` method, e.g. box_in_drawer's) is driven by that instead of the
top-down one, and a task with a ``scan:`` spec is also scanned in 3-D before the robot moves
(:mod:`langcompo.sim.scan`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from langcompo.sim.envs import capture_views, slot_segmentation_ids
from langcompo.sim.executor import ExecutorConfig, _pose_action
from langcompo.sim.layout import Layout
from langcompo.sim.masks import coarse_masks
from langcompo.sim.scripted import scripted_targets
from langcompo.sim.spec import TaskSpec
from langcompo.types import Demo, View


@dataclass
class Attempt:
    """The outcome of one recording: a demo, or the reason it was dropped."""

    demo: Demo | None
    reason: str = ""
    scan: Any = None  # a langcompo.sim.scan.Scan for tasks with a scan spec


def tcp_pose(env) -> tuple[np.ndarray, np.ndarray]:
    """The TCP's world pose: position [3] and quaternion [4] (w, x, y, z)."""
    raw = env.unwrapped.agent.tcp.pose.raw_pose[0].cpu().numpy().astype(np.float64)
    return raw[:3], raw[3:]


class Observed(tuple):
    """What :func:`observe` saw: the 4-tuple (image, segmentation, coarse_masks, slot_ids) of view 0,
    unpacked as such by its callers, and ``views``, a :class:`View` per further scene camera.

    image uint8 [H, W, 3]; segmentation int32 [H, W]; coarse_masks bool [N, H, W]; slot_ids int32 [N].
    """

    views: list[View]

    def __new__(
        cls, image: np.ndarray, segmentation: np.ndarray, coarse_masks: np.ndarray, slot_ids: np.ndarray,
        views: list[View] | tuple[View, ...] = (),
    ) -> Observed:
        obs = super().__new__(cls, (image, segmentation, coarse_masks, slot_ids))
        obs.views = list(views)
        return obs

    def __getnewargs__(self) -> tuple:  # what copy and pickle rebuild it from
        return (*self, self.views)


def observe(env, spec: TaskSpec) -> Observed:
    """Scene image, segmentation, coarse masks [N, H, W] and slot ids of the env's current state in
    view 0, and every further view's (:attr:`Observed.views`), all rendered at the same moment."""
    (rgb, seg), *others = capture_views(env)
    ids = slot_segmentation_ids(env)
    views = [View(image, vseg, coarse_masks(vseg, ids)) for image, vseg in others]
    return Observed(rgb, seg, coarse_masks(seg, ids), ids, views)


def record_scripted(
    env, spec: TaskSpec, layout: Layout, seed: int, settle: ExecutorConfig | None = None
) -> Attempt:
    """Reset ``env`` to ``layout``, run the scripted demonstrator, and record it.

    The top-down one, or the env's own ``scripted_plan`` (6-DoF: per-step orientation targets).
    """
    env.reset(seed=seed, options={"layout": layout, "reconfigure": True})
    base = env.unwrapped
    observed = observe(env, spec)
    scan = scan_of(env, spec, observed[3])
    obj_pos = base.object_positions()
    start_p, start_q = tcp_pose(env)
    plan = getattr(base, "scripted_plan", None)
    if plan is not None:
        targets, quats, grip, phases = plan(spec, start_p, start_q)
    else:
        kp = next(i for i, s in enumerate(spec.slots) if s.role == "pick")
        kt = next(i for i, s in enumerate(spec.slots) if s.role == "place")
        targets, grip, phases = scripted_targets(
            spec, start_p, obj_pos[kp], base.slot_instances[kp], obj_pos[kt], base.slot_instances[kt]
        )
        quats = np.repeat(np.asarray(start_q)[None], len(targets), axis=0)
    pos, quat = [], []
    for p, q, g in zip(targets, quats, grip):
        env.step(_pose_action(env, p, q, float(g)))
        p_now, q_now = tcp_pose(env)
        pos.append(p_now)
        quat.append(q_now)
    for _ in range((settle or ExecutorConfig()).settle_steps):
        env.step(_pose_action(env, targets[-1], quats[-1], float(grip[-1])))
    info = base.evaluate()
    if not bool(info["success"][0]):
        return Attempt(None, "failed")
    demo = recorded_demo(observed, obj_pos, pos, quat, grip, phases, seed, layout)
    return Attempt(demo, scan=scan)


def recorded_demo(
    observed: Observed, obj_pos: np.ndarray, pos: list, quat: list, grip, phases, seed: int, layout: Layout
) -> Demo:
    """A :class:`Demo` from what :func:`observe` saw (its further views become the Demo's ``views``)
    and the recorded TCP poses per step."""
    image, seg, masks, ids = observed
    return Demo(
        image=image,
        segmentation=seg,
        coarse_masks=masks,
        tcp_pos=np.asarray(pos, np.float32),
        tcp_quat=sign_continuous(np.asarray(quat, np.float32)),
        gripper=np.asarray(grip, np.float32),
        phases=np.asarray(phases, np.int32),
        seed=seed,
        instances=[p.instance for p in layout.slots],
        slot_ids=ids,
        object_pos=obj_pos,
        views=list(observed.views),
    )


def sign_continuous(quat: np.ndarray) -> np.ndarray:
    """Flip quaternion signs so consecutive ones agree (q and -q are the same rotation)."""
    out = quat.copy()
    for t in range(1, len(out)):
        if np.dot(out[t], out[t - 1]) < 0:
            out[t] = -out[t]
    return out


def resample_move(pos: np.ndarray, quat: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Resample a recorded move (pos [S, 3], quat [S, 4] wxyz) to ``n`` steps, ends kept."""
    from scipy.spatial.transform import Rotation, Slerp

    s = len(pos)
    if s == 1:
        return np.repeat(pos, n, 0), np.repeat(quat, n, 0)
    src = np.linspace(0.0, 1.0, s)
    dst = np.linspace(0.0, 1.0, n + 1)[1:]  # the move's first pose is the previous move's last
    out_p = np.stack([np.interp(dst, src, pos[:, d]) for d in range(3)], axis=1)
    rot = Rotation.from_quat(quat[:, [1, 2, 3, 0]])  # scipy is (x, y, z, w)
    out_q = Slerp(src, rot)(dst).as_quat()[:, [3, 0, 1, 2]]
    return out_p, out_q


def _settled_success(env, hold, steps: int) -> bool:
    """ManiSkill's success at the solution's end, or after ``steps`` more steps holding its last action.

    PlaceSphere's solution ends the moment the gripper opens, with the sphere still rolling into
    the bin (``is_obj_static`` false in every one of 6 seeds); the executor settles as long.
    """
    if bool(env.unwrapped.evaluate()["success"][0]):
        return True
    if hold is None:
        return False
    for _ in range(steps):
        env.step(hold)
    return bool(env.unwrapped.evaluate()["success"][0])


def scan_of(env, spec: TaskSpec, slot_ids: np.ndarray) -> Any:
    """The 3-D scan of the env's current scene for a task with a ``scan:`` spec, else None."""
    if spec.scan is None:
        return None
    from langcompo.sim.scan import capture_scan

    return capture_scan(env, spec.scan, slot_ids)


def record_mplib(plan_env, spec: TaskSpec, layout: Layout, seed: int) -> Attempt:
    """Run ManiSkill's motion-planning solution for a stock task and time-align it.

    ``plan_env`` uses ``pd_joint_pos`` (what the planner drives). Every planned move and gripper
    action is recorded as TCP poses, then each move is resampled to the spec's phase length, so
    index t means the same phase in every demonstration. A solution that silently skipped a move
    (its plan failed) has a different phase structure and is dropped.
    """
    import gymnasium as gym
    from mani_skill.examples.motionplanning.panda import motionplanner as mp
    from mani_skill.examples.motionplanning.panda.solutions import (
        solvePickCube,
        solvePlaceSphere,
        solveStackCube,
    )

    solve = {  # by env, so a variant of a stock task's spec (another camera, views) is solved as it
        "LangcompoPickCube-v1": solvePickCube, "LangcompoStackCube-v1": solveStackCube,
        "LangcompoPlaceSphere-v1": solvePlaceSphere,
    }[spec.env_id]

    class _LayoutReset(gym.Wrapper):
        def reset(self, *, seed=None, options=None):  # the solutions reset the env themselves
            return self.env.reset(seed=seed, options={"layout": layout})

    env = _LayoutReset(plan_env)
    env.reset(seed=seed)
    observed = observe(env, spec)
    scan = scan_of(env, spec, observed[3])
    obj_pos = env.unwrapped.object_positions()
    moves: list[tuple[str, list[np.ndarray], list[np.ndarray], float]] = []
    solver = mp.PandaArmMotionPlanningSolver
    last_action: list = [None]  # the solution's last action, held while the scene settles
    originals = {name: getattr(solver, name) for name in ("follow_path", "open_gripper", "close_gripper")}
    own = {name for name in originals if name in vars(solver)}

    def recorder(name: str):
        def wrapped(self, *args, **kwargs):
            poses: tuple[list, list] = ([], [])
            moves.append((name, poses[0], poses[1], 0.0))
            step = self.env.step

            def recording_step(action):
                last_action[0] = action
                out = step(action)
                p, q = tcp_pose(self.env)
                poses[0].append(p)
                poses[1].append(q)
                return out

            self.env.step = recording_step
            try:
                result = originals[name](self, *args, **kwargs)
            finally:
                del self.env.step
            moves[-1] = (name, poses[0], poses[1], float(self.gripper_state))
            return result

        return wrapped

    try:
        for name in originals:
            setattr(solver, name, recorder(name))
        solve(env, seed=seed, debug=False, vis=False)
    finally:
        for name, fn in originals.items():
            if name in own:
                setattr(solver, name, fn)
            else:
                delattr(solver, name)
    kinds = ["grip" if m[0] != "follow_path" else "move" for m in moves]
    expected = ["grip" if n in ("close", "open") else "move" for n in spec.phases]
    if kinds != expected:
        return Attempt(None, "phase structure differs")
    if not _settled_success(env, last_action[0], spec.settle_steps):
        return Attempt(None, "failed")
    pos, quat, grip, phases = [], [], [], []
    for (name, ps, qs, g), (phase, n) in zip(moves, spec.phases.items()):
        phases.append(len(pos))
        if not ps:
            return Attempt(None, "phase structure differs")
        rp, rq = resample_move(np.asarray(ps), np.asarray(qs), n)
        pos.extend(rp)
        quat.extend(rq)
        grip.extend([g] * n)
    return Attempt(recorded_demo(observed, obj_pos, pos, quat, grip, phases, seed, layout), scan=scan)
