"""A baseline's training budget against its data: the same method, size and seed at several step counts.

    python -m bench.baseline_budget --task cube_stacking --method cnn_film --size 100 --steps 1500 6000

The baselines train a fixed number of Adam steps (``BaselineConfig.max_steps``, sized for 50
demonstrations in about 90 s on one CPU thread), whatever the training set's size: at the paper's
High sizes (50-100 demonstrations) that is 240-480 passes over the data where the Low sizes get
1200. This bench trains one job per ``--steps`` value (``max_steps`` overridden, everything else
as the sweep's) on the first ``--size`` demonstrations of the task's ``paper_table1`` pool, and
measures it as the sweep does, but on 20 *validation* scenes (seeds 1000...; the sweep reports on
100...). Writes bench/results/baseline_budget_<task>_<method>_n<size>_s<seed>.json.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

RESULTS = Path(__file__).parent / "results"
MANIFEST = Path(__file__).resolve().parents[1] / "tasks" / "sweeps" / "paper_table1.yaml"
VALIDATION_SEED = 1000
TASKS = ("wall_avoidance", "incline_pick_place", "cup_stacking", "cube_stacking")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", required=True, choices=TASKS)
    parser.add_argument("--method", required=True, choices=["cnn_film", "cnn_cnmp", "diffusion_policy"])
    parser.add_argument("--size", type=int, required=True)
    parser.add_argument("--steps", type=int, nargs="+", required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()

    from langcompo.evaluate.jobs import Job, SweepConfig, run_job

    pool = SweepConfig.load(MANIFEST).pool_for(args.task)  # the sweep's pool, so its data are shared
    rows = []
    for steps in args.steps:
        root = Path("runs/baseline_budget") / f"{args.method}_steps{steps}"
        config = SweepConfig(
            name="baseline_budget", tasks=(args.task,), methods=(args.method,), train_sizes=(args.size,),
            seeds=(args.seed,), episodes=args.episodes, episode_seed=VALIDATION_SEED, heldout=10,
            pool=pool, baselines={args.method: {"max_steps": steps}},
        )
        result = run_job(Job(args.task, args.method, args.size, args.seed), config, root)
        med, ok = result["med_cm"]["rgb"], result["success"]["rgb"]
        rows.append({"steps": steps, "med_cm": med["mean"], "med_std": med["std"], "success": ok["rate"],
                     "train_s": result["train_s"]})
        print(f"{args.task} {args.method} @{args.size} seed {args.seed}, {steps} steps: "
              f"MED {med['mean']:.2f} cm, validation success {ok['rate']:.2f}, "
              f"training {result['train_s']:.0f} s", flush=True)
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / f"baseline_budget_{args.task}_{args.method}_n{args.size}_s{args.seed}.json"
    old = json.loads(out.read_text())["rows"] if out.is_file() else []
    rows = sorted({r["steps"]: r for r in [*old, *rows]}.values(), key=lambda r: r["steps"])
    out.write_text(json.dumps({"task": args.task, "method": args.method, "size": args.size, "seed": args.seed,
                               "validation_seeds": [VALIDATION_SEED, VALIDATION_SEED + args.episodes],
                               "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
