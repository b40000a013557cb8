"""Where a stock-task run's failures come from: the search, the grasp (position and yaw), or the goal.

    .venv/bin/python -m bench.stock_failures --run RUN [--seed 1000 -n 25] [--tasks-dir DIR]

For ManiSkill's PickCube-v1, StackCube-v1 and PlaceSphere-v1 runs (oracle segmentation; a run of a
task scanned in 3-D, e.g. ``pick_cube_3d``, searches the scene's scan instead). For each
scene (drawn as the sweeps draw their unseen scenes; seeds 1000.. are validation scenes, 100..149
the reported test scenes): generate and execute as the sweeps do, and compare with the scene as
it was reset:

- search: the IoU of the scene model's mask M_i with each slot's true mask (a scan's: the occupied
  voxels in the slot's box), and the search error;
- grasp: at the first step whose gripper command is closed, the predicted TCP position against the
  pick object's centre (cm, world frame: x away from the robot, y to its left, z up), and the grasp
  yaw against the object's yaw. ManiSkill's solutions close along a face normal of the cube
  (the TCP's y axis), so the grasp yaw is that axis' angle about z, and both are compared modulo
  90 degrees (a cube's symmetry). The same is measured on the run's training demonstrations,
  whose layouts set the yaw: there the error is the demonstrator's, about 0;
- goal: the predicted TCP at the end against where the demonstrator ends (the place slot's centre
  raised by :data:`PLACE_ABOVE`), and where the object came to rest against that target;
- time: ``Run.generate``'s seconds per object (segmentation, search and motion), the summary's over
  every scene but the first (which warms torch up).

The goal offset is also split along the scene camera's ray to the target and across it: an
offset mostly along the ray is what one image cannot see (its depth). The object was *held* when
it came to rest within :data:`HELD_CM` of the predicted TCP end (carried there, or released right
below it). A failure is put down to the first of: a search miss (a slot's IoU below
:data:`MISS_IOU`), an object placed where ManiSkill wants it but not at rest or not released (its
``evaluate()`` flag :data:`PLACED_FLAG`), a grasp that did not hold the object, a goal off by more
than the task's :data:`GOAL_CM`; else "other". Grasp offsets over :data:`GRASP_CM` in xy or
:data:`YAW_DEG` in yaw are counted apart. Also how the predicted grasp yaw agrees with the cube's
(:func:`yaw_agreement`, modulo 90 degrees): 1 when the grasp turns with the cube, about
1 / sqrt(n) when it ignores it; and per axis the slope of the predicted goal (grasp)
position against the true one over the scenes: 1 when the prediction moves with the object, below 1
when it keeps towards the training mean. ``--tasks-dir``: the spec folder the run was trained with
(a :mod:`bench.stock_camera` candidate's, whose camera then names the results). Writes
``bench/results/stock_failures_<task>_[<camera>_]<run name>_s<seed>.json``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from langcompo.sim import spec as spec_module

RESULTS = Path(__file__).parent / "results"
# How far above the place slot's centre ManiSkill's solution puts the picked object's centre (m):
# PickCube at the goal; StackCube one cube (2 x 0.02) above cube B; PlaceSphere twice the bin's
# bottom block half-height (2 x 0.025) above the bin's origin.
PLACE_ABOVE = {"pick_cube": 0.0, "stack_cube": 0.04, "place_sphere": 0.05}
# Where the object then rests above the place slot's centre (m): PlaceSphere's sphere drops into the
# bin, onto its 5 mm bottom block (the bin's origin is that block's centre): 0.0025 + 0.02.
PLACE_REST = {"pick_cube": 0.0, "stack_cube": 0.04, "place_sphere": 0.0225}
# ManiSkill's evaluate() flag for "the object is where it should be" (success also needs it at rest
# and released, or the robot static).
PLACED_FLAG = {
    "pick_cube": "is_obj_placed",
    "stack_cube": "is_cubeA_on_cubeB",
    "place_sphere": "is_obj_on_bin",
}
# The place tolerance each task's success allows, roughly (cm): PickCube's goal radius 2.5 cm;
# StackCube's and PlaceSphere's z within 0.5 cm and xy within about 1-2 cm.
GOAL_CM = {"pick_cube": 2.5, "stack_cube": 1.0, "place_sphere": 1.0}
MISS_IOU = 0.3
# The stock task a spec runs, by its env: a variant of a task's spec (pick_cube_3d) is measured as it.
STOCK_ENVS = {"LangcompoPickCube-v1": "pick_cube", "LangcompoStackCube-v1": "stack_cube",
              "LangcompoPlaceSphere-v1": "place_sphere"}
GRASP_CM = 1.5
YAW_DEG = 20.0
HELD_CM = 3.0
TURNED = ("pick_cube", "stack_cube")  # pick objects ManiSkill turns at random (a sphere has no yaw)


def wrap90(deg: np.ndarray | float) -> np.ndarray:
    """An angle (degrees) modulo 90, in [-45, 45)."""
    return (np.asarray(deg) + 45.0) % 90.0 - 45.0


def quat_yaw(q: np.ndarray) -> float:
    """Yaw (degrees) of a wxyz quaternion that turns about z only (a resting object)."""
    return math.degrees(2.0 * math.atan2(float(q[3]), float(q[0])))


def grasp_yaw(q: np.ndarray) -> float:
    """Yaw (degrees) of the TCP's closing axis (its y axis) for a wxyz quaternion."""
    from scipy.spatial.transform import Rotation

    y_axis = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()[:, 1]  # [3] world frame
    return math.degrees(math.atan2(y_axis[1], y_axis[0]))


def yaw_agreement(pred: np.ndarray, truth: np.ndarray) -> float:
    """How the predicted grasp yaw turns with the cube's (degrees, period 90): the mean resultant
    length |mean exp(4i (pred - truth))|, 1 when the grasp keeps a fixed offset to the cube, about
    1 / sqrt(n) when it ignores a cube turned at random (ManiSkill's draws). A circular correlation
    of the two sets was used before; it is ill-conditioned for truths spread over the whole circle
    (a grasp that ignored the cube scored -0.59 on 25 validation scenes)."""
    diff = np.radians(4.0 * (np.asarray(pred, dtype=float) - np.asarray(truth, dtype=float)))
    return float(np.abs(np.exp(1j * diff).mean()))


def held(row: dict, task: str) -> bool:
    """Whether the object came to rest within :data:`HELD_CM` of the predicted TCP end (lowered by
    the task's drop from the release point to the rest point)."""
    drop = np.array([0.0, 0.0, 100.0 * (PLACE_ABOVE[task] - PLACE_REST[task])])
    return float(np.linalg.norm(np.subtract(row["final_offset_cm"], row["goal_offset_cm"]) + drop)) < HELD_CM


def ray_split(row: dict, place: int, eye: tuple[float, float, float]) -> tuple[float, float]:
    """The goal offset's length along the camera's ray to the target and across it (cm)."""
    offset = np.asarray(row["goal_offset_cm"])
    ray = np.asarray(row["target_cm"]) - 100.0 * np.asarray(eye)
    ray = ray / np.linalg.norm(ray)
    along = float(offset @ ray)
    return abs(along), float(np.linalg.norm(offset - along * ray))


def classify(row: dict, task: str) -> str:
    """The first cause a failed scene shows (see the module docstring)."""
    if "not_found" in row or min(row["mask_iou"]) < MISS_IOU:
        return "search miss"
    if row.get("info", {}).get(PLACED_FLAG[task]):
        return "placed, not at rest or not released"
    if not held(row, task):
        return "grasp"
    if np.linalg.norm(row["goal_offset_cm"]) > GOAL_CM[task]:
        return "goal"
    return "other"


def measure(run, seeds: list[int]) -> list[dict]:
    """One row per scene: success, search IoUs, grasp and goal offsets (cm) and yaws (degrees)."""
    from bench.heldout_search import mask_iou
    from langcompo.evaluate.policies import Observation
    from langcompo.pipeline import generate_from_scan, reset_episode, slot_prompts, torch_threads
    from langcompo.pipeline.perception import ViewImage
    from langcompo.scene.volume import occupancy_iou
    from langcompo.segment import build_segmenter
    from langcompo.segment.base import PromptNotFoundError
    from langcompo.sim.demos import observe
    from langcompo.sim.executor import execute, executor_config, gripper_state
    from langcompo.sim.objects import load_instances
    from langcompo.sim.runtime import make_task_env
    from langcompo.sim.scan import capture_scan

    spec = run.spec
    pick = next(k for k, s in enumerate(spec.slots) if s.role == "pick")
    place = next(k for k, s in enumerate(spec.slots) if s.role == "place")
    instances = load_instances(spec.instances_path())
    env = make_task_env(spec, "unseen")
    rows = []
    try:
        with torch_threads():
            for seed in seeds:
                layout = reset_episode(env, spec, seed, "unseen")
                actors = env.unwrapped.slot_actors
                start = [
                    (a.pose.p[0].cpu().numpy().copy(), a.pose.q[0].cpu().numpy().copy()) for a in actors
                ]  # world frame
                target = start[place][0] + np.array([0.0, 0.0, PLACE_ABOVE[STOCK_ENVS[spec.env_id]]])
                observed = observe(env, spec)
                image, seg, _, ids = observed
                prompts = slot_prompts(spec, [instances[p.instance].category for p in layout.slots])
                lookup = dict(zip(prompts, ids.tolist()))
                obs = Observation(
                    image, seg, prompts, lambda p, lookup=lookup: [lookup[p]] if p in lookup else []
                )
                row: dict = {
                    "seed": seed,
                    "object_xyz_cm": [(100.0 * p).round(2).tolist() for p, _ in start],
                    "pick_yaw_deg": round(float(wrap90(quat_yaw(start[pick][1]))), 2),
                }
                try:
                    if run.volume:  # the scan searched, each slot's truth its occupied voxels in its box
                        scan = capture_scan(env, spec.scan, ids)
                        result = generate_from_scan(run, scan, seed)
                        truth = list(scan.slot_voxels())
                        iou = lambda m, t: occupancy_iou(m > 0.5, t)  # noqa: E731 - 3-D masks
                    else:
                        result = run.generate(
                            image,
                            prompts,
                            build_segmenter("oracle", segmentation=seg, resolve=obs.resolve),
                            seed=seed,
                            views=[ViewImage(v.image, build_segmenter("oracle", segmentation=v.segmentation,
                                                                      resolve=obs.resolve))
                                   for v in observed.views],
                        )
                        truth, iou = [seg == i for i in ids], mask_iou
                except PromptNotFoundError as exc:
                    rows.append({**row, "success": False, "not_found": str(exc)})
                    continue
                pos, quat, grip = result.poses()  # [T, 3], [T, 4] wxyz, [T]
                closed = np.flatnonzero(gripper_state(grip) < 0)
                k = int(closed[0]) if closed.size else len(pos) - 1
                done = execute(env, pos, quat, grip, executor_config(spec))
                final = actors[pick].pose.p[0].cpu().numpy()
                yaw_err = wrap90(grasp_yaw(quat[k]) - quat_yaw(start[pick][1])) if closed.size else None
                rows.append(
                    {
                        **row,
                        "success": bool(done.success),
                        "info": done.info,
                        "mask_iou": [
                            round(iou(result.model_masks[i], truth[i]), 3) for i in range(len(truth))
                        ],
                        "search_error": float(np.asarray(result.search_errors)[0]),
                        "generate_s_per_object": round(
                            (result.timings.get("segment_s", 0.0) + result.timings["search_s"]
                             + result.timings["generate_s"]) / len(prompts), 3
                        ),
                        "grasp_offset_cm": (100.0 * (pos[k] - start[pick][0])).round(2).tolist(),
                        "grasp_yaw_deg": round(float(wrap90(grasp_yaw(quat[k]))), 2),
                        "grasp_yaw_err_deg": None if yaw_err is None else round(float(yaw_err), 2),
                        "target_cm": (100.0 * target).round(2).tolist(),
                        "goal_offset_cm": (100.0 * (pos[-1] - target)).round(2).tolist(),
                        "final_offset_cm": (100.0 * (final - target)).round(2).tolist(),
                    }
                )
    finally:
        env.close()
    return rows


def demo_yaw_errors(run) -> list[float]:
    """The grasp-yaw error (degrees, mod 90) of the run's training demonstrations whose layouts set
    the yaw: the demonstrator's own, about 0."""
    from langcompo.sim.dataset import load_dataset
    from langcompo.sim.layout import Layout

    source = str(run.header.get("dataset", "")).split("[")[0]  # "<file>[:n]" for a subset
    if not source or not Path(source).is_file():
        return []
    data = load_dataset(source, task=run.spec.name)
    pick = next(k for k, s in enumerate(run.spec.slots) if s.role == "pick")
    close = list(run.spec.phases).index("close")
    out = []
    for demo, text in zip(data.demos, data.layouts):
        yaw = Layout.from_json(text).slots[pick].yaw
        if yaw is not None:
            out.append(
                round(float(wrap90(grasp_yaw(demo.tcp_quat[demo.phases[close]]) - math.degrees(yaw))), 2)
            )
    return out


def follow_slopes(truth_cm: list, offset_cm: list) -> list[float]:
    """Per axis, the least-squares slope of the predicted position (truth + offset) against the truth
    over the scenes; an axis the scenes do not vary (under 1 cm of spread) gets NaN."""
    t, o = np.asarray(truth_cm, dtype=float), np.asarray(offset_cm, dtype=float)  # [S, 3]
    out = []
    for d in range(t.shape[1]):
        out.append(
            round(float(np.polyfit(t[:, d], t[:, d] + o[:, d], 1)[0]), 2)
            if t[:, d].std() > 1.0
            else float("nan")
        )
    return out


def summarise(rows: list[dict], task: str, eye: tuple[float, float, float]) -> dict:
    """Success, failure causes, and the mean errors of successes and failures apart (``eye``: the
    scene camera's)."""
    slots = spec_module.load_task(task).slots
    place = next(k for k, s in enumerate(slots) if s.role == "place")
    pick = next(k for k, s in enumerate(slots) if s.role == "pick")
    fails = [r for r in rows if not r["success"]]
    out: dict = {"scenes": len(rows), "successes": len(rows) - len(fails), "causes": {}}
    for r in fails:
        r["cause"] = classify(r, task)
        out["causes"][r["cause"]] = out["causes"].get(r["cause"], 0) + 1
    measured = [r for r in fails if "mask_iou" in r]
    out["failures_with"] = {
        "grasp_xy_over": int(sum(np.linalg.norm(r["grasp_offset_cm"][:2]) > GRASP_CM for r in measured)),
        "grasp_yaw_over": int(
            sum(
                r["grasp_yaw_err_deg"] is not None and abs(r["grasp_yaw_err_deg"]) > YAW_DEG for r in measured
            )
        ),
        "not_held": int(sum(not held(r, task) for r in measured)),
        "goal_over": int(sum(np.linalg.norm(r["goal_offset_cm"]) > GOAL_CM[task] for r in measured)),
    }
    for name, group in (("success", [r for r in rows if r["success"]]), ("failure", fails)):
        g = [r for r in group if "mask_iou" in r]
        if not g:
            continue
        grasp = np.array([r["grasp_offset_cm"] for r in g])
        yaw = np.array([abs(r["grasp_yaw_err_deg"]) for r in g if r["grasp_yaw_err_deg"] is not None])
        out[name] = {
            "n": len(g),
            "grasp_mean_cm": grasp.mean(0).round(2).tolist(),
            "grasp_std_cm": grasp.std(0).round(2).tolist(),
            "grasp_xy_cm": round(float(np.linalg.norm(grasp[:, :2], axis=1).mean()), 2),
            "grasp_yaw_abs_err_deg": round(float(yaw.mean()), 1) if len(yaw) else None,
            "goal_cm": round(float(np.mean([np.linalg.norm(r["goal_offset_cm"]) for r in g])), 2),
            "goal_along_ray_cm": round(float(np.mean([ray_split(r, place, eye)[0] for r in g])), 2),
            "goal_across_ray_cm": round(float(np.mean([ray_split(r, place, eye)[1] for r in g])), 2),
            "held": int(sum(held(r, task) for r in g)),
            "final_cm": round(float(np.mean([np.linalg.norm(r["final_offset_cm"]) for r in g])), 2),
            "min_iou": round(float(np.mean([min(r["mask_iou"]) for r in g])), 3),
        }
    timed = [r["generate_s_per_object"] for r in rows[1:] if "generate_s_per_object" in r]
    if timed:  # the first scene warms torch up
        out["generate_s_per_object"] = {"mean": round(float(np.mean(timed)), 3),
                                        "max": round(float(np.max(timed)), 3)}
    found = [r for r in rows if "grasp_yaw_deg" in r]
    if len(found) > 2:  # 1 when the prediction moves with the object; towards 0 when it keeps to the mean
        out["goal_slope"] = follow_slopes(
            [r["target_cm"] for r in found], [r["goal_offset_cm"] for r in found]
        )
        out["grasp_slope"] = follow_slopes(
            [r["object_xyz_cm"][pick] for r in found], [r["grasp_offset_cm"] for r in found]
        )[:2]
    if len(found) > 2 and task in TURNED:  # a sphere has no yaw to follow
        out["yaw_agreement"] = round(
            yaw_agreement([r["grasp_yaw_deg"] for r in found], [r["pick_yaw_deg"] for r in found]), 3
        )
        # a grasp that ignores the cube's yaw: the mean |error| of always turning to the
        # predictions' circular mean
        mean = (
            math.degrees(
                np.angle(np.exp(1j * np.radians(4.0 * np.array([r["grasp_yaw_deg"] for r in found]))).mean())
            )
            / 4.0
        )
        out["yaw_abs_err_deg"] = round(float(np.mean([abs(r["grasp_yaw_err_deg"]) for r in found])), 1)
        out["yaw_abs_err_constant_deg"] = round(
            float(np.mean([abs(wrap90(mean - r["pick_yaw_deg"])) for r in found])), 1
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, help="A trained run folder of a stock task.")
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("-n", type=int, default=25)
    parser.add_argument(
        "--tasks-dir", type=Path, default=None, help="The spec folder the run was trained with."
    )
    parser.add_argument(
        "--resummarise", type=Path, default=None, help="Summarise a results file of this bench again."
    )
    args = parser.parse_args()
    if args.tasks_dir is not None:
        spec_module.TASKS_DIR = args.tasks_dir.resolve()
    if args.resummarise is not None:  # the scenes are kept; only the summary is recomputed
        stored = json.loads(args.resummarise.read_text())
        if stored.get("tasks_dir"):
            spec_module.TASKS_DIR = Path(stored["tasks_dir"]).resolve()
        task = stored["task"]
        stored["summary"] = {
            **summarise(stored["scenes"], task, spec_module.load_task(task).camera.eye),
            "demo_yaw_abs_err_deg": stored["summary"].get("demo_yaw_abs_err_deg", []),
        }
        args.resummarise.write_text(json.dumps(stored, indent=1))
        print(json.dumps({k: v for k, v in stored["summary"].items() if k != "demo_yaw_abs_err_deg"}))
        return
    if args.run is None:
        parser.error("--run is required")
    from langcompo.pipeline import Run

    run = Run.load(args.run)
    if run.spec.env_id not in STOCK_ENVS:
        parser.error(f"{run.spec.name} is not a stock task ({', '.join(PLACE_ABOVE)}) or a variant of one")
    rows = measure(run, list(range(args.seed, args.seed + args.n)))
    summary = summarise(rows, STOCK_ENVS[run.spec.env_id], run.spec.camera.eye)
    summary["demo_yaw_abs_err_deg"] = demo_yaw_errors(run)
    print(json.dumps({k: v for k, v in summary.items() if k != "demo_yaw_abs_err_deg"}))
    if summary["demo_yaw_abs_err_deg"]:
        print(
            "training demonstrations' grasp yaw error (deg): mean |.| "
            f"{np.abs(summary['demo_yaw_abs_err_deg']).mean():.2f}"
        )
    name = (
        "_".join(p for p in args.run.parts[-4:-1] if p != "none")
        if args.run.name == "model"
        else args.run.name
    )
    if args.tasks_dir is not None:  # a bench.stock_camera candidate: name its camera
        name = f"{args.tasks_dir.resolve().parent.name}_{name}"
    out = RESULTS / f"stock_failures_{run.spec.name}_{name}_s{args.seed}.json"
    RESULTS.mkdir(exist_ok=True)
    out.write_text(
        json.dumps(
            {
                "run": str(args.run),
                "task": run.spec.name,
                "tasks_dir": str(args.tasks_dir or ""),
                "seeds": [args.seed, args.seed + args.n],
                "summary": summary,
                "scenes": rows,
            },
            indent=1,
        )
    )
    print(f"wrote {out}")


if __name__ == "__main__":
    from langcompo.sim.runtime import prepare_environment

    prepare_environment()
    main()
