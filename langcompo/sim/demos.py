"""Recording demonstrations: scripted ones for our tasks, ManiSkill's mplib solutions for stock ones.

Either way a demonstration is recorded as the TCP pose actually reached at every control step (world
frame) with the gripper command, the phase starts, the scene-camera image taken before the robot
moves (robot hidden), its ground-truth segmentation and the coarse rectangle masks the paper
annotates. A demonstration that fails the task, or whose phase structure differs from the spec, is
dropped (the caller counts it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from langcompo.sim.envs import capture_scene, slot_segmentation_ids
from langcompo.sim.executor import ExecutorConfig, _pose_action
from langcompo.sim.layout import Layout
from langcompo.sim.masks import coarse_masks
from langcompo.sim.scripted import scripted_targets
from langcompo.sim.spec import TaskSpec
from langcompo.types import Demo


@dataclass
class Attempt:
    """The outcome of one recording: a demo, or the reason it was dropped."""

    demo: Demo | None
    reason: str = ""


def tcp_pose(env) -> tuple[np.ndarray, np.ndarray]:
    """The TCP's world pose: position [3] and quaternion [4] (w, x, y, z)."""
    raw = env.unwrapped.agent.tcp.pose.raw_pose[0].cpu().numpy().astype(np.float64)
    return raw[:3], raw[3:]


def observe(env, spec: TaskSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Scene image, segmentation, coarse masks [N, H, W] and slot ids of the env's current state."""
    rgb, seg = capture_scene(env)
    ids = slot_segmentation_ids(env)
    return rgb, seg, coarse_masks(seg, ids), ids


def record_scripted(env, spec: TaskSpec, layout: Layout, seed: int, settle: ExecutorConfig | None = None) -> Attempt:
    """Reset ``env`` to ``layout``, run the scripted top-down demonstrator, and record it."""
    env.reset(seed=seed, options={"layout": layout, "reconfigure": True})
    base = env.unwrapped
    image, seg, masks, ids = observe(env, spec)
    obj_pos = base.object_positions()
    kp = next(i for i, s in enumerate(spec.slots) if s.role == "pick")
    kt = next(i for i, s in enumerate(spec.slots) if s.role == "place")
    start_p, start_q = tcp_pose(env)
    targets, grip, phases = scripted_targets(
        spec, start_p, obj_pos[kp], base.slot_instances[kp], obj_pos[kt], base.slot_instances[kt]
    )
    pos, quat = [], []
    for p, g in zip(targets, grip):
        env.step(_pose_action(env, p, start_q, float(g)))
        p_now, q_now = tcp_pose(env)
        pos.append(p_now)
        quat.append(q_now)
    for _ in range((settle or ExecutorConfig()).settle_steps):
        env.step(_pose_action(env, targets[-1], start_q, float(grip[-1])))
    info = base.evaluate()
    if not bool(info["success"][0]):
        return Attempt(None, "failed")
    return Attempt(
        Demo(
            image=image,
            segmentation=seg,
            coarse_masks=masks,
            tcp_pos=np.asarray(pos, np.float32),
            tcp_quat=_continuous(np.asarray(quat, np.float32)),
            gripper=grip,
            phases=phases,
            seed=seed,
            instances=[p.instance for p in layout.slots],
            slot_ids=ids,
            object_pos=obj_pos,
        )
    )


def _continuous(quat: np.ndarray) -> np.ndarray:
    """Flip quaternion signs so consecutive ones agree (q and -q are the same rotation)."""
    out = quat.copy()
    for t in range(1, len(out)):
        if np.dot(out[t], out[t - 1]) < 0:
            out[t] = -out[t]
    return out
