"""Where a 2-D run's execution failures come from: the predicted grasp against the object.

    .venv/bin/python -m bench.grasp_error [--run runs/ptb] [--segmenter embedded] [--seed 100 -n 50]
        [--split unseen]

The default run is the shipped ball_in_box model on 20 unseen scenes with oracle masks.

For each scene: generate and execute as ``langcompo execute`` does, and at the first step whose
gripper command is *closed* compare the predicted TCP position with the pick slot's object as the
scene was reset (its centre, world frame). Per category of that object: how many scenes succeeded,
and the mean and spread of the grasp offset (x towards the camera's far side, y along the
gripper's closing direction, z up), for successes and failures apart. A failure whose offset is
no larger than the successes' is not a grasp-precision failure. Writes
``bench/results/grasp_error_<task>_<run name>_<segmenter>_<split>[_<search overrides>].json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bench._search_options import add_search_option, with_search_overrides
from langcompo.pipeline import (
    SHIPPED,
    Run,
    RunPlanner,
    make_task_env,
    observe_scene,
    reset_episode,
    run_episode,
)
from langcompo.sim.executor import gripper_state

RESULTS = Path(__file__).parent / "results"


def measure(run: Run, seeds: list[int], split: str, segmenter: str) -> list[dict]:
    """One row per scene: success, the pick object's category and the grasp offset in cm."""
    planner = RunPlanner(run, segmenter)
    env = make_task_env(run.spec, split, None)
    pick = next(k for k, slot in enumerate(run.spec.slots) if slot.role == "pick")
    rows = []
    try:
        for seed in seeds:
            layout = reset_episode(env, run.spec, seed, split, None, True if split == "train" else None)
            target = env.unwrapped.slot_actors[pick].pose.p[0].cpu().numpy().copy()  # [3] world frame
            category = env.unwrapped.slot_instances[pick].category
            episode = run_episode(env, run.spec, planner, observe_scene(env, run.spec, layout), seed)
            if episode.not_found is not None:
                rows.append({"seed": seed, "category": category, "success": False,
                             "not_found": episode.not_found})
                continue
            pos, _, grip = episode.result.poses()  # [T, 3], [T, 4], [T]
            closed = np.flatnonzero(gripper_state(grip) < 0)
            offset = 100.0 * (pos[closed[0]] - target) if closed.size else np.full(3, np.nan)
            rows.append({"seed": seed, "category": category, "success": episode.success,
                         "grasp_offset_cm": [round(float(v), 3) for v in offset]})
    finally:
        env.close()
    return rows


def summarise(rows: list[dict]) -> dict:
    """Per category and outcome: count, mean and std of the offset, mean horizontal distance."""
    out: dict[str, dict] = {}
    for category in sorted({r["category"] for r in rows}):
        mine = [r for r in rows if r["category"] == category]
        entry: dict = {"scenes": len(mine), "successes": sum(r["success"] for r in mine)}
        for outcome, name in ((True, "success"), (False, "failure")):
            offsets = np.array([r["grasp_offset_cm"] for r in mine
                                if r["success"] == outcome and "grasp_offset_cm" in r])
            if len(offsets):
                entry[name] = {"n": len(offsets), "mean_cm": offsets.mean(0).round(2).tolist(),
                               "std_cm": offsets.std(0).round(2).tolist(),
                               "xy_cm": round(float(np.linalg.norm(offsets[:, :2], axis=1).mean()), 2)}
        out[category] = entry
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, default=SHIPPED)
    parser.add_argument("--segmenter", default="oracle")
    parser.add_argument("--split", default="unseen")
    parser.add_argument("--seed", type=int, default=100)
    parser.add_argument("-n", type=int, default=20)
    add_search_option(parser)
    args = parser.parse_args()
    run = Run.load(args.run)
    overrides = with_search_overrides(run, args.search)
    rows = measure(run, list(range(args.seed, args.seed + args.n)), args.split, args.segmenter)
    summary = summarise(rows)
    for category, entry in summary.items():
        line = f"{category:9s} {entry['successes']}/{entry['scenes']}"
        for name, label in (("success", "successes"), ("failure", "failures")):
            if name in entry:
                e = entry[name]
                line += f"  {label}: offset {e['mean_cm']} ± {e['std_cm']} cm, |xy| {e['xy_cm']} cm"
        print(line)
    RESULTS.mkdir(exist_ok=True)
    searched = "".join(f"_{k}={v}" for k, v in overrides.items())  # another search is another file
    name = f"grasp_error_{run.task}_{Path(args.run).name}_{args.segmenter}_{args.split}{searched}.json"
    out = RESULTS / name
    out.write_text(json.dumps({"run": str(args.run), "segmenter": args.segmenter, "split": args.split,
                               "seeds": [args.seed, args.seed + args.n], "search": overrides,
                               "summary": summary, "scenes": rows}, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    from langcompo.sim.runtime import prepare_environment

    prepare_environment()
    main()
