"""Where Wall Avoidance's trajectory ends against where it should: scene latents, search, unseen goals.

    .venv/bin/python -m bench.wall_goal --candidate runs/stock_camera/wall_avoidance/<name> [--key n10_s0]
    .venv/bin/python -m bench.wall_goal --candidate runs/sweeps/paper_table1 --data-dir data --method cnn_film

For a :mod:`bench.stock_camera` candidate of wall_avoidance (its spec copy, data and trained job),
the predicted trajectory's last point minus the goal point (cm, x y z) in three ways:

- ``fit``: the motion model on each training demonstration's own relabeled latents (the best
  candidate), no search: what the latents and the motion model carry of the goal's position;
- ``train``: the whole pipeline (search on the image, oracle masks) on the training images;
- ``unseen``: the same on the 10 unseen-instance demonstrations MED is measured on (other goal
  radii and colours);

and on the unseen demonstrations the per-phase MED and the x error (prediction minus
demonstration) where each phase ends: at ``pass_1`` and ``pass_2`` the TCP has just crossed a
wall's opening. ``demo_end`` is each demonstration's own last recorded point minus the goal point.
Writes bench/results/wall_goal_<candidate>_<key>.json.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from langcompo.sim import spec as spec_module

RESULTS = Path(__file__).parent / "results"


def summary(err: np.ndarray) -> dict[str, list[float]]:
    """Mean and mean absolute error per axis of ``err`` [K, 3]."""
    err = np.asarray(err, dtype=np.float64)
    return {"mean": err.mean(0).round(2).tolist(), "mean_abs": np.abs(err).mean(0).round(2).tolist()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--candidate", type=Path, required=True)
    parser.add_argument("--key", default="n10_s0", help="The job folder (n<demos>_s<seed>).")
    parser.add_argument("--method", default="ours", help="The job's method: a baseline gets the "
                        "train and unseen rows (no latents to fit).")
    parser.add_argument("--data-dir", type=Path, default=None,
                        help="Where the datasets are (default: the candidate's data/; a sweep's: data).")
    args = parser.parse_args()
    if (args.candidate / "tasks").is_dir():  # a stock_camera candidate's own copy of tasks/
        spec_module.TASKS_DIR = (args.candidate / "tasks").resolve()
    data_dir = args.data_dir or args.candidate / "data"

    from langcompo.evaluate.policies import Observation, load_policies
    from langcompo.motion import trajectory_poses
    from langcompo.pipeline import demo_prompts, torch_threads
    from langcompo.sim.dataset import load_dataset
    from langcompo.sim.paper_scripted import REACH_Z
    from langcompo.sim.spec import load_task

    model = args.candidate / "jobs" / "wall_avoidance" / args.method / "none" / args.key / "model"
    ours = args.method.startswith("ours")
    policy = next(iter(load_policies(args.method, model, ("oracle",)).values()))  # baselines: "rgb"
    run, spec = (policy.run, policy.run.spec) if ours else (None, load_task("wall_avoidance"))
    names = list(spec.phases)
    train = load_dataset(next(data_dir.glob("wall_avoidance_train*_s0.h5")))
    unseen = load_dataset(next(data_dir.glob("wall_avoidance_unseen*_s1.h5")))
    n = int(args.key.split("_")[0][1:])  # the training demonstrations, the first n of the pool

    def goal(demo) -> np.ndarray:
        return demo.object_pos[2] + np.array([0.0, 0.0, REACH_Z])

    out: dict = {"candidate": str(args.candidate), "key": args.key, "method": args.method}
    with torch_threads():
        if ours:
            fit = [
                100 * (trajectory_poses(run.motion.generate(run.latents.z[k, 0]))[0][-1] - goal(demo))
                for k, demo in enumerate(train.demos[:n])
            ]
            out["fit"] = summary(np.array(fit))
        for name, data in (("train", train), ("unseen", unseen)):
            rows, phase_med, crossing = [], [], []
            for k, (demo, prompts) in enumerate(list(zip(data.demos, demo_prompts(spec, data)))[:n]):
                pos = trajectory_poses(policy.predict(Observation.of_demo(demo, prompts), seed=k))[0]
                rows.append(100 * (pos[-1] - goal(demo)))
                dist = 100 * np.linalg.norm(pos - demo.tcp_pos, axis=1)
                bounds = [*demo.phases.tolist(), len(dist)]
                phase_med.append([dist[bounds[i] : bounds[i + 1]].mean() for i in range(len(names))])
                ends = [bounds[names.index(p) + 1] - 1 for p in ("pass_1", "pass_2", "reach")]
                crossing.append(100 * (pos[ends, 0] - demo.tcp_pos[ends, 0]))
            out[name] = {
                **summary(np.array(rows)),
                "per_demo": np.array(rows).round(2).tolist(),
                "goals": [goal(d)[:2].round(3).tolist() for d in data.demos[:n]],
                "demo_end": summary(np.array([100 * (d.tcp_pos[-1] - goal(d)) for d in data.demos[:n]])),
            }
            if name == "unseen":
                out[name]["med_cm"] = float(np.mean(phase_med))
                out[name]["phase_med_cm"] = dict(
                    zip(names, np.mean(phase_med, 0).astype(float).round(2).tolist())
                )
                out[name]["x_error_at_end_of"] = {
                    "phases": ["pass_1", "pass_2", "reach"],
                    **summary(np.array(crossing)),
                }
    print(json.dumps({k: v for k, v in out.items()}, indent=None))
    RESULTS.mkdir(exist_ok=True)
    label = "" if args.method == "ours" else f"_{args.method}"
    path = RESULTS / f"wall_goal_{args.candidate.name}{label}_{args.key}.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
