"""Simulation benchmark: demonstrations per second, peak memory, and replay success per task.

    .venv/bin/python -m bench.sim [--quick] [--demos 50] [--tasks ball_in_box cup_on_paper ...]
        [--split train]

Each task runs in its own process so its peak resident memory is its own. Results go to
``bench/results/sim.json`` (a task's row replaces the same task and split's earlier one); a replay
success rate under 0.98 means the demonstrator or the executor lost objects. ``--quick``: 2
demonstrations of ball_in_box, into bench/results/quick/.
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
RESULTS = Path(__file__).resolve().parent / "results"
ROOT = Path(__file__).resolve().parents[1]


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
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 demonstrations of one task")
    parser.add_argument("--demos", type=int, default=50)
    parser.add_argument("--tasks", nargs="*", default=TASKS)
    parser.add_argument("--split", default="train")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--one", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(run_one(args.one, args.demos, args.split, args.seed)))
        return
    if args.quick:
        args.demos, args.tasks = 2, TASKS[:1]
    results = (RESULTS / "quick" if args.quick else RESULTS) / "sim.json"
    rows = []
    for task in args.tasks:
        cmd = [sys.executable, "-m", "bench.sim", "--one", task, "--demos", str(args.demos), "--split",
               args.split, "--seed", str(args.seed)]
        out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        if out.returncode != 0:
            sys.exit(f"bench.sim --one {task} failed:\n{out.stderr[-4000:]}")
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(json.dumps(row))
    results.parent.mkdir(parents=True, exist_ok=True)
    previous = json.loads(results.read_text()) if results.exists() else {"rows": []}
    measured = {(x["task"], x["split"]) for x in rows}
    keep = [r for r in previous.get("rows", []) if (r["task"], r["split"]) not in measured]
    results.write_text(
        json.dumps({"date": str(date.today()),
                    "machine": f"{platform.processor() or platform.machine()}, 2-core CPU, no GPU",
                    "rows": keep + rows}, indent=2)
        + "\n"
    )


if __name__ == "__main__":
    main()
