"""Simulation benchmark: demonstrations per second, peak memory, and replay success per task.

    python -m bench.sim [--demos 50] [--tasks ball_in_box cup_on_paper ...] [--split train]

Each task runs in its own process so its peak resident memory is its own. Results go to
``bench/results/sim.json``; the replay success rate is the issue's acceptance number (>= 0.98).
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

TASKS = ["ball_in_box", "cup_on_paper", "pick_to_bowl", "pick_cube", "stack_cube"]
RESULTS = Path(__file__).parent / "results" / "sim.json"


def run_one(task: str, demos: int, split: str, seed: int) -> dict:
    """Collect and replay one task in this process; returns its numbers."""
    from langcompo.sim.collect import collect, replay

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{task}.h5"
        t0 = time.perf_counter()
        report = collect(task, demos, split, seed, path)
        t_collect = time.perf_counter() - t0
        t0 = time.perf_counter()
        rep = replay(path)
        t_replay = time.perf_counter() - t0
    return {
        "task": task,
        "split": split,
        "demos": demos,
        "dropped": report.dropped,
        "collect_s": round(t_collect, 1),
        "demos_per_s": round(demos / t_collect, 3),
        "replay_s": round(t_replay, 1),
        "replay_success": sum(rep.successes) / len(rep.successes),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 0),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--demos", type=int, default=50)
    parser.add_argument("--tasks", nargs="*", default=TASKS)
    parser.add_argument("--split", default="train")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(run_one(args.one, args.demos, args.split, args.seed)))
        return
    rows = []
    for task in args.tasks:
        cmd = [sys.executable, "-m", "bench.sim", "--one", task, "--demos", str(args.demos), "--split",
               args.split, "--seed", str(args.seed)]
        out = subprocess.run(cmd, capture_output=True, text=True, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(json.dumps(row))
    RESULTS.parent.mkdir(exist_ok=True)
    previous = json.loads(RESULTS.read_text()) if RESULTS.exists() else {"rows": []}
    keep = [r for r in previous.get("rows", []) if (r["task"],
                                                    r["split"]) not in {(x["task"],
                                                                         x["split"]) for x in rows}]
    RESULTS.write_text(
        json.dumps({"date": str(date.today()),
                    "machine": f"{platform.processor() or platform.machine()}, 2-core CPU, no GPU",
                    "rows": keep + rows}, indent=2)
        + "\n"
    )


if __name__ == "__main__":
    main()
