"""Scripted multi-object trials: per-step success and time of the shipped trial scripts.

    .venv/bin/python -m bench.trial [--quick] [--model tasks/models/ball_in_box]
        [--script prompts/trials/ball_in_box.yaml]

Plays the script (5 scenes x 3 steps, unseen instances, oracle masks unless the script says
otherwise) with the given run and reports success per step index and the seconds per step
(observe + segment + search + generate + execute, in one process after start-up; the first step
also makes the env). Writes bench/results/trial.json. ``--quick``: the script's first scene, into
bench/results/quick/.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time
from pathlib import Path

import numpy as np
import torch

from langcompo.io import write_json
from langcompo.pipeline import SHIPPED, Run
from langcompo.trial import load_trial_script, run_trial

RESULTS = Path(__file__).resolve().parent / "results"
ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "prompts" / "trials" / "ball_in_box.yaml"


def shown(path: Path) -> str:
    """``path`` relative to the checkout where it lies inside it (results files name no machine's folders)."""
    path = path.resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the script's first scene only")
    parser.add_argument("--model", type=Path, default=SHIPPED)
    parser.add_argument("--script", type=Path, default=SCRIPT)
    args = parser.parse_args()
    torch.set_num_threads(1)
    script = load_trial_script(args.script)
    if args.quick:
        script = dataclasses.replace(script, scenes=script.scenes[:1])
    run = Run.load(args.model, task=script.task)
    t0 = time.perf_counter()
    report = run_trial(script, run)
    total = time.perf_counter() - t0
    seconds = np.array([r["seconds"] for r in report["steps"]])
    out = {
        "script": shown(args.script), "model": shown(args.model), "demos": run.header["demos"],
        "quick": args.quick, "segmenter": report["segmenter"],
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
    write_json((RESULTS / "quick" if args.quick else RESULTS) / "trial.json", out)


if __name__ == "__main__":
    main()
