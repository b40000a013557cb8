"""Scripted multi-object trials: per-step success and time of the shipped trial scripts.

    .venv/bin/python -m bench.trial [--model RUN] [--script prompts/trials/ball_in_box.yaml]

Plays the script (5 scenes x 3 steps, unseen instances, oracle masks unless the script says
otherwise) with the given run and reports success per step index and the seconds per step
(observe + segment + search + generate + execute, in one process after start-up; the first step
also makes the env). Writes bench/results/trial.json.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
import torch

from langcompo.io import write_json
from langcompo.pipeline import Run
from langcompo.trial import load_trial_script, run_trial

RESULTS = Path(__file__).resolve().parent / "results"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=Path("tasks/models/ball_in_box"))
    parser.add_argument("--script", type=Path, default=Path("prompts/trials/ball_in_box.yaml"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    script = load_trial_script(args.script)
    run = Run.load(args.model, task=script.task)
    t0 = time.perf_counter()
    report = run_trial(script, run)
    total = time.perf_counter() - t0
    seconds = np.array([r["seconds"] for r in report["steps"]])
    out = {
        "script": str(args.script), "model": str(args.model), "demos": run.header["demos"],
        "segmenter": report["segmenter"],
        "machine": f"{platform.processor() or platform.machine()}, torch threads 1",
        "per_step": report["summary"]["per_step"], "successes": report["summary"]["successes"],
        "steps": report["summary"]["steps"],
        "success_rate": report["summary"]["success_rate"], "step_seconds_first": float(seconds[0]),
        "step_seconds_median_rest": float(np.median(seconds[1:])), "total_seconds": total,
    }
    for s in out["per_step"]:
        print(f"step {s['step']}: {s['successes']}/{s['trials']}")
    print(f"all: {out['successes']}/{out['steps']} = {out['success_rate']:.2f}; first step "
          f"{out['step_seconds_first']:.1f} s "
          f"(makes the env), then median {out['step_seconds_median_rest']:.2f} s per step; total "
          f"{total:.1f} s")
    RESULTS.mkdir(exist_ok=True)
    write_json(RESULTS / "trial.json", out)


if __name__ == "__main__":
    main()
