"""Wall Avoidance's motion model at 10 demonstrations: early stopping on held-out demonstrations or not.

    .venv/bin/python -m bench.wall_motion --variant all_demos [--seeds 0 1 2] [--episodes 20]

At Wall Avoidance's Low size (10 demonstrations) the motion model's early-stopping split
(``val_fraction`` 0.15) holds 2 of the 10 out, so it learns from 8, and it stops where those 2
stop improving. ``bench/wall_goal.py`` found its trajectories ending 0.7-1.4 cm off the goal even on
the training demonstrations' own latents. This bench retrains only the motion model of each seed's
``paper_table1`` sweep job (its scene model and relabeled latents are copied, so the variants
differ in the motion model alone) with a variant's settings, and measures success on validation
scenes (seeds 1000...; the sweep reports on 100...), and the MED on the sweep's 10 unseen
demonstrations. Writes bench/results/wall_motion_<variant>.json.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"
MANIFEST = Path(__file__).resolve().parents[1] / "tasks" / "sweeps" / "paper_table1.yaml"
SWEEP = Path("runs/sweeps/paper_table1")
VALIDATION_SEED = 1000

# Motion-training overrides of each variant (PipelineConfig fields as nested dicts).
VARIANTS: dict[str, dict] = {
    "early_stop": {},  # the default: 2 of 10 held out, patience 10 evaluations
    "all_demos": {"motion": {"val_fraction": 0.0}},  # every demonstration, max_steps (2000)
    "all_demos_4000": {"motion": {"val_fraction": 0.0, "max_steps": 4000}},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", required=True, choices=sorted(VARIANTS))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--demos", type=int, default=10)
    args = parser.parse_args()

    from langcompo.evaluate.jobs import Job, SweepConfig, run_job

    root = Path("runs/wall_motion") / args.variant
    config = SweepConfig(
        name="wall_motion",
        tasks=("wall_avoidance",),
        methods=("ours",),
        train_sizes=(args.demos,),
        seeds=tuple(args.seeds),
        episodes=args.episodes,
        episode_seed=VALIDATION_SEED,
        heldout=10,
        pool=SweepConfig.load(MANIFEST).pool_for("wall_avoidance"),  # the jobs' own pool
        ours=VARIANTS[args.variant],
    )
    rows = []
    for seed in args.seeds:
        job = Job("wall_avoidance", "ours", args.demos, seed)
        source = SWEEP / "jobs" / job.key / "model"
        model = root / "jobs" / job.key / "model"
        if not (source / "relabel.safetensors").is_file():
            raise SystemExit(f"{source} holds no finished job: run tasks/sweeps/paper_table1.yaml first")
        if not (model / "scene").exists():
            model.mkdir(parents=True, exist_ok=True)
            shutil.copytree(source / "scene", model / "scene")
            shutil.copy2(source / "relabel.safetensors", model / "relabel.safetensors")
        result = run_job(job, config, root)
        metrics = json.loads((model / "motion" / "metrics.json").read_text())
        ok, med = result["success"]["oracle"], result["med_cm"]["oracle"]
        rows.append({"seed": seed, "success": ok["rate"], "med_cm": med["mean"],
                     "steps": metrics["steps"], "best_step": metrics["best_step"],
                     "train_demos": metrics["num_train_demos"]})
        print(f"{args.variant} seed {seed}: validation success {ok['rate']:.2f}, MED {med['mean']:.2f} cm, "
              f"motion steps {metrics['steps']} (best {metrics['best_step']}) "
              f"on {metrics['num_train_demos']} demos")
    success = np.array([r["success"] for r in rows])
    med = np.array([r["med_cm"] for r in rows])
    summary = {"variant": args.variant, "overrides": VARIANTS[args.variant], "demos": args.demos,
               "validation_seeds": [VALIDATION_SEED, VALIDATION_SEED + args.episodes], "per_seed": rows,
               "success_mean": float(success.mean()), "success_std": float(success.std()),
               "med_mean": float(med.mean()), "med_std": float(med.std())}
    print(f"{args.variant}: success {success.mean():.2f} ± {success.std():.2f}, "
          f"MED {med.mean():.2f} ± {med.std():.2f}")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"wall_motion_{args.variant}.json").write_text(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
