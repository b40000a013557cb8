"""``langcompo diagnose RUN``: where a trained run's episodes fail, measured per episode.

A success rate says how often a run fails, not why. This runs the run on simulated scenes through
the pipeline's one episode runner (:func:`~langcompo.pipeline.reset_episode`,
:func:`~langcompo.pipeline.observe_scene`, :func:`~langcompo.pipeline.run_episode`: observe,
segment, search, generate, execute, judge; the prompts resolved by slot, as ``langcompo evaluate``
measures success) and compares each generation with the scene as it was reset:

- segmentation ("segmenter IoU"): per slot, the IoU of the segmenter's mask with the slot's true
  mask (not for the oracle, whose masks are the truth; not for rgb or 3-D runs, which use none);
- search ("model IoU"): per slot, the IoU of the scene model's mask M_i after the search
  (thresholded at 0.5) with the true mask, for a 3-D run with the slot's occupied voxels in the
  scan; a search that missed an object shows as an IoU near 0;
- grasp: the predicted TCP at the first closed-gripper step (:func:`first_closed_step`) against the
  first pick slot's object centre: the horizontal distance and the height offset (cm, world frame);
- grasp yaw: where that object is a cube, the yaw of the TCP's closing axis (its y axis) against the
  cube's, modulo 90 degrees (a cube's symmetry);
- goal: the predicted trajectory's last point against the target, horizontally (cm): the env's goal
  point where it has one (wall_avoidance), else the last place slot's object centre. The height is
  left out: a trajectory ends above its target by a task's release height.

Each episode gives one record (:func:`measure`); :func:`summarize` gives mean and std over them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from langcompo.evaluate.metrics import first_closed_step, mask_iou, mean_std
from langcompo.pipeline import (
    Episode,
    Run,
    RunPlanner,
    make_task_env,
    observe_scene,
    reset_episode,
    run_episode,
)
from langcompo.sim.layout import Layout
from langcompo.sim.objects import InstanceSet, load_instances
from langcompo.sim.spec import TaskSpec

# The yaw period (degrees) of a pick object's category whose grasp must turn with it: a cube looks
# the same every quarter turn. A sphere or a cylinder standing up has no yaw to follow.
YAW_PERIOD = {"cube": 90.0}
# The numeric measures of a record summarized by :func:`summarize`, in the order they are shown.
MEASURES = ("grasp_xy_cm", "grasp_z_cm", "grasp_yaw_error_deg", "goal_xy_cm")


@dataclass
class SceneTruth:
    """The scene as it was reset, before anything moved: what a generation is measured against.

    slots: the slot names (spec order); masks: bool [N, H, W], each slot's pixels in view 0's
    segmentation; positions: float [N, 3], the slot objects' centres (world frame, metres); pick:
    the first pick slot (None: the task picks nothing); pick_yaw_deg: its yaw about z where its
    category has a :data:`YAW_PERIOD` (yaw_period, degrees), else None; target: float [3], the goal
    the trajectory ends at (None: the task has neither a goal point nor a place slot).
    """

    slots: list[str]
    masks: np.ndarray
    positions: np.ndarray
    pick: int | None
    pick_yaw_deg: float | None
    yaw_period: float | None
    target: np.ndarray | None


def wrap_angle(deg: float | np.ndarray, period: float) -> np.ndarray:
    """An angle (degrees) modulo ``period``, in [-period / 2, period / 2)."""
    return (np.asarray(deg, dtype=np.float64) + period / 2) % period - period / 2


def quat_yaw(q: np.ndarray) -> float:
    """Yaw (degrees) of a (w, x, y, z) quaternion that turns about z only (an object resting on the table)."""
    return math.degrees(2.0 * math.atan2(float(q[3]), float(q[0])))


def grasp_yaw(q: np.ndarray) -> float:
    """Yaw (degrees) of the TCP's closing axis, its y axis, for a (w, x, y, z) quaternion."""
    w, x, y, z = (float(v) for v in np.asarray(q) / np.linalg.norm(q))
    y_axis = (2 * (x * y - w * z), 1 - 2 * (x * x + z * z))  # the rotation matrix's second column, x and y
    return math.degrees(math.atan2(y_axis[1], y_axis[0]))


def scene_truth(env: Any, spec: TaskSpec, layout: Layout, instances: InstanceSet,
                segmentation: np.ndarray) -> SceneTruth:
    """The truth of the env's scene just after its reset to ``layout``; ``segmentation``: int32
    [H, W], view 0's ground-truth segmentation of that moment (the observation's)."""
    from langcompo.sim.envs import slot_segmentation_ids

    ids = slot_segmentation_ids(env)  # [N]
    actors = env.unwrapped.slot_actors
    positions = np.stack([a.pose.p[0].cpu().numpy() for a in actors]).astype(np.float64)  # [N, 3]
    roles = [slot.role for slot in spec.slots]
    pick = roles.index("pick") if "pick" in roles else None
    yaw = period = None
    if pick is not None:
        period = YAW_PERIOD.get(instances[layout.slots[pick].instance].category)
        if period is not None:
            yaw = quat_yaw(actors[pick].pose.q[0].cpu().numpy())
    goal = getattr(env.unwrapped, "goal_point", None)
    places = [k for k, role in enumerate(roles) if role == "place"]
    if callable(goal):
        target = goal()[0].cpu().numpy().astype(np.float64)
    else:
        target = positions[places[-1]] if places else None
    masks = np.asarray(segmentation)[None] == ids[:, None, None]  # [N, H, W]
    return SceneTruth(list(spec.slot_names), masks, positions, pick, yaw, period, target)


def _resized(mask: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """A mask [h, w] (bool, or soft in [0, 1]) as bool [H, W] = ``shape`` (thresholded at 0.5)."""
    mask = np.asarray(mask, dtype=np.float32)
    if mask.shape != tuple(shape):
        import cv2

        mask = cv2.resize(mask, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)
    return mask > 0.5


def _rounded(values: np.ndarray, digits: int = 2) -> list[float]:
    return [round(float(v), digits) for v in values]


def measure(episode: Episode, truth: SceneTruth, segmented: bool) -> dict[str, Any]:
    """One episode's record: its row (seed, success, seconds, the env's flags, not_found) and the
    measures of the module docstring; a measure that does not apply (nothing generated, no pick
    slot, no cube, no segmenter) is None. ``segmented``: the run's masks came from a segmenter
    other than the oracle, so their IoU says something."""
    record: dict[str, Any] = {**episode.row(), "segment_iou": None, "model_iou": None,
                              "grasp_step": None, "grasp_offset_cm": None, "grasp_xy_cm": None,
                              "grasp_z_cm": None, "grasp_yaw_error_deg": None, "goal_offset_cm": None,
                              "goal_xy_cm": None}
    result = episode.result
    if result is None:  # a prompt matched nothing: nothing was generated
        return record
    perceived = getattr(result, "perceived", None)
    if segmented and perceived is not None:
        record["segment_iou"] = {name: round(mask_iou(_resized(m, t.shape), t), 4)
                                 for name, m, t in zip(truth.slots, perceived.masks, truth.masks)}
    model_masks = getattr(result, "model_masks", None)  # [N, H, W] or, 3-D, [N, X, Y, Z]
    scan = getattr(result, "scan", None)
    if scan is not None:
        voxels = scan.slot_voxels()  # [N, X, Y, Z]
        record["model_iou"] = {name: round(mask_iou(m > 0.5, v), 4)
                                for name, m, v in zip(truth.slots, model_masks, voxels)}
    elif model_masks is not None:
        record["model_iou"] = {name: round(mask_iou(_resized(m, t.shape), t), 4)
                                for name, m, t in zip(truth.slots, model_masks, truth.masks)}
    pos, quat, grip = result.poses()  # [T, 3], [T, 4] (w, x, y, z), [T]
    step = first_closed_step(grip)
    if truth.pick is not None and step is not None:
        offset = 100.0 * (pos[step] - truth.positions[truth.pick])  # [3] cm
        record.update(grasp_step=step, grasp_offset_cm=_rounded(offset),
                      grasp_xy_cm=round(float(np.linalg.norm(offset[:2])), 3),
                      grasp_z_cm=round(float(offset[2]), 3))
        if truth.pick_yaw_deg is not None and truth.yaw_period is not None:
            error = wrap_angle(grasp_yaw(quat[step]) - truth.pick_yaw_deg, truth.yaw_period)
            record["grasp_yaw_error_deg"] = round(abs(float(error)), 2)
    if truth.target is not None:
        offset = 100.0 * (pos[-1] - truth.target)  # [3] cm
        record.update(goal_offset_cm=_rounded(offset), goal_xy_cm=round(float(np.linalg.norm(offset[:2])), 3))
    return record


def diagnose(run: Run, seeds: Sequence[int], split: str = "unseen", segmenter: str | None = None,
             instances_file: str | Path | None = None) -> list[dict[str, Any]]:
    """Run ``run`` on the scenes ``seeds`` draw from ``split`` (one env, one segmenter for all) and
    :func:`measure` each episode; ``segmenter``: a backend name or weights folder (default the run's)."""
    from langcompo.progress import progress_bar

    spec = run.spec
    planner = RunPlanner(run, segmenter)
    segmented = (not run.volume and getattr(run.config, "perception", None) == "segmenter"
                 and planner.segmenter != "oracle")
    instances = load_instances(instances_file or spec.instances_path())
    env = make_task_env(spec, split, instances_file)
    records: list[dict[str, Any]] = []
    try:
        with progress_bar(f"diagnose {run.task}", len(seeds)) as advance:
            for seed in seeds:
                layout = reset_episode(env, spec, seed, split, instances_file)
                obs = observe_scene(env, spec, layout, instances, resolve="slots")
                truth = scene_truth(env, spec, layout, instances, obs.segmentation)
                episode = run_episode(env, spec, planner, obs, seed)
                records.append(measure(episode, truth, segmented))
                advance(1, success=float(np.mean([r["success"] for r in records])))
    finally:
        env.close()
    return records


def summarize(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Success count and rate, and {"mean", "std", "n"} of every measure over the records that have
    it: ``segment_iou`` and ``model_iou`` per slot, then :data:`MEASURES`."""
    out: dict[str, Any] = {"episodes": len(records), "successes": int(sum(r["success"] for r in records)),
                           "not_found": int(sum("not_found" in r for r in records))}
    out["success_rate"] = out["successes"] / len(records) if records else float("nan")
    for key in ("segment_iou", "model_iou"):
        slots = dict.fromkeys(name for r in records if r[key] for name in r[key])
        if slots:
            out[key] = {name: mean_std([r[key][name] for r in records if r[key]]) for name in slots}
    for key in MEASURES:
        values = [r[key] for r in records if r[key] is not None]
        if values:
            out[key] = mean_std(values)
    return out
