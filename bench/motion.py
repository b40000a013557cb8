"""Motion-model benchmark: training time, generation time, held-out MED and phase gating, with "w/o gating".

    .venv/bin/python -m bench.motion [--quick] [--demos 20] [--candidates 8] [--test 10] [--seeds 0 1 2]

On the synthetic task of ``langcompo.motion.synthetic`` (two objects, T = 80, d_z = 8), with the
default ``MotionTrainConfig``. Prints one line per run and writes ``bench/results/motion.json`` and
the gating figure ``bench/results/motion_gating.png`` of the first seed. ``--quick``: 6
demonstrations, 3 held-out, 60 training steps, into bench/results/quick/.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import date
from pathlib import Path

import numpy as np
import torch

from langcompo.motion import (
    MotionConfig,
    MotionTrainConfig,
    med_cm,
    phase_gating,
    segments,
    train_motion_model,
    write_gating_figure,
)
from langcompo.motion.synthetic import PHASES, SLOT_NAMES, SyntheticTask, phase_starts

RESULTS = Path(__file__).resolve().parent / "results"
QUICK_STEPS = 60  # --quick: training steps of each model


def run(gating: bool, demos: int, candidates: int, num_test: int, seed: int, figure: Path,
        max_steps: int | None = None) -> dict:
    """Train one model and measure it on held-out demonstrations of the same synthetic task
    (``max_steps``: cap the training, for a toy run)."""
    task = SyntheticTask.create(seed)
    rng = np.random.default_rng(seed + 1)
    train, test = task.sample(demos, candidates, rng), task.sample(num_test, 1, rng, include_corners=False)
    capped = {} if max_steps is None else {"max_steps": max_steps}
    config = MotionTrainConfig(model=MotionConfig(gating=gating), **capped)
    t0 = time.perf_counter()
    model = train_motion_model(train.latents, train.tcp_pos, train.tcp_quat, train.gripper, config, seed=seed)
    train_s = time.perf_counter() - t0

    trajectories = [model.generate(z) for z in test.latents.z[:, 0]]
    meds = [med_cm(tr.mu[:, :3], pos) for tr, pos in zip(trajectories, test.tcp_pos)]
    w = np.mean([tr.gating for tr in trajectories], axis=0)  # [T, N], mean over held-out scenes
    bounds = [*phase_starts().tolist(), w.shape[0]]
    per_phase = {name: phase_gating(w, a, b).round(3).tolist() for (name, _), a, b in zip(
        PHASES, bounds[:-1], bounds[1:])}
    starts = dict(zip([n for n, _ in PHASES], phase_starts().tolist()))

    z = test.latents.z[0, 0]
    for _ in range(5):
        model.generate(z)
    n = 20 if max_steps is not None else 200
    t0 = time.perf_counter()
    for _ in range(n):
        segments(model.generate(z))
    gen_ms = 1000 * (time.perf_counter() - t0) / n
    if gating and seed == 0:
        write_gating_figure(figure, trajectories[0], SLOT_NAMES, phase_starts(),
                            title="synthetic pick-and-place")
    return {
        "gating": gating,
        "seed": seed,
        "demos": demos,
        "candidates": candidates,
        "train_s": round(train_s, 1),
        "steps": model.metrics["steps"],
        "best_step": model.metrics["best_step"],
        "ms_per_step": round(1000 * model.metrics["train_seconds"] / model.metrics["steps"], 1),
        "generate_ms": round(gen_ms, 2),
        "held_out_med_cm": round(float(np.mean(meds)), 3),
        "held_out_med_max_cm": round(float(np.max(meds)), 3),
        "ball_before_grasp": round(float(phase_gating(w, 0, starts["grasp"])[0]), 3),
        "box_transport_to_release": round(float(phase_gating(w, starts["transport"], w.shape[0])[1]), 3),
        "box_lower_release": round(float(phase_gating(w, starts["lower"], w.shape[0])[1]), 3),
        "gating_per_phase": per_phase,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="toy size")
    parser.add_argument("--demos", type=int, default=20)
    parser.add_argument("--candidates", type=int, default=8)
    parser.add_argument("--test", type=int, default=10)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.quick:
        args.demos, args.candidates, args.test, args.seeds = 6, 4, 3, [0]
    out_dir = RESULTS / "quick" if args.quick else RESULTS
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for seed in args.seeds:
        for gating in (True, False):
            row = run(gating, args.demos, args.candidates, args.test, seed, out_dir / "motion_gating.png",
                      QUICK_STEPS if args.quick else None)
            rows.append(row)
            print(json.dumps({k: v for k, v in row.items() if k != "gating_per_phase"}), flush=True)
    summary = {}
    for gating in (True, False):
        sel = [r for r in rows if r["gating"] == gating]
        summary["gating" if gating else "w/o gating"] = {
            key: [round(float(np.mean([r[key] for r in sel])), 3),
                  round(float(np.std([r[key] for r in sel])), 3)]
            for key in ("train_s", "generate_ms", "held_out_med_cm", "ball_before_grasp",
                        "box_transport_to_release", "box_lower_release")
        }
    print(json.dumps(summary, indent=2))
    (out_dir / "motion.json").write_text(json.dumps({
        "date": str(date.today()),
        "machine": f"{platform.processor() or platform.machine()}, 2-core CPU (shared), no GPU, torch "
                   f"threads 1",
        "command": "python -m bench.motion " + " ".join(
            f"--{k} {' '.join(map(str, v)) if isinstance(v, list) else v}" for k, v in vars(args).items()
            if k != "quick") + (" (--quick)" if args.quick else ""),
        "summary_mean_std": summary,
        "rows": rows,
    }, indent=2) + "\n")


if __name__ == "__main__":
    main()
