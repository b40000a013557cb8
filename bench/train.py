"""Training wall time at 20 demonstrations with each 2-D task's default recipe, per task.

    .venv/bin/python -m bench.train [--quick] [--tasks ball_in_box cup_on_paper ...] [--demos 20]

For each task: its first ``--demos`` training demonstrations (``data/<task>_train20_s0.h5``, the
evaluation's training data, collected when missing and not timed), then the path ``langcompo train
TASK --data FILE --out DIR --segmenter oracle`` takes: the config it builds (the task spec's
recipe, perception ``segmenter``, the demonstration images segmented by the
simulator's ground truth, as the evaluation trains and the shipped model was trained; the shipped
embedded segmenter finds no "cuboid" in some of incline_pick_place's demonstrations) and
:func:`langcompo.pipeline.train` into a fresh temporary folder, on one torch thread. Reports the
wall seconds per task and the run's own stage seconds (scene model, corner sets and relabeling,
motion model). The default tasks are the shipped 2-D tasks with scripted demonstrators (the mplib
ones need ManiSkill's motion planner to collect; name them with ``--tasks``). Writes
``bench/results/train.json``. ``--quick``: ball_in_box on 4 demonstrations with a toy config (a
few hundred steps per stage), into bench/results/quick/.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from datetime import date
from pathlib import Path
from typing import Any

from langcompo import checks
from langcompo.evaluate.data import TRAIN_SEED, ensure_dataset, train_path
from langcompo.io import read_json, write_json
from langcompo.pipeline import train
from langcompo.sim.spec import load_task

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).resolve().parent / "results"
# --quick: a toy config (as `langcompo train --config` reads it), to check the benchmark runs
QUICK_CONFIG = {
    "scene_train": {"background": {"steps": 80, "batch_size": 1024},
                    "objects": {"steps": 80, "batch_size": 1024},
                    "joint": {"steps": 40, "batch_size": 1024}},
    "search": {"num_samples": 8, "refine_steps": 3, "max_corners": 3},
    "motion": {"max_steps": 60},
}


def scripted_2d_tasks() -> list[str]:
    """The shipped tasks (tasks/*.yaml) that are photographed, not scanned, and demonstrated by script."""
    names = sorted(p.stem for p in (ROOT / "tasks").glob("*.yaml") if not p.stem.startswith("instances"))
    return [n for n in names if (spec := load_task(n)).scan is None and spec.demonstrator == "scripted"]


def time_training(task: str, demos: int, config_file: Path | None) -> dict[str, Any]:
    """Collect (untimed) and train one task as ``langcompo train`` does; its seconds."""
    data = ensure_dataset(train_path(task, demos), task, demos, "train", TRAIN_SEED)
    config = checks.train_config(task, data, config_file, "segmenter", "oracle", 0)
    with tempfile.TemporaryDirectory(prefix=f"bench-train-{task}-") as tmp:
        began = time.perf_counter()
        run = train(task, data, Path(tmp) / "run", config)
        seconds = time.perf_counter() - began
        metrics = read_json(Path(tmp) / "run" / "metrics.json")
    return {"task": task, "demos": run.header["demos"], "train_s": round(seconds, 1),
            **{k: round(metrics[k], 1) for k in ("scene_s", "relabel_s", "motion_s") if k in metrics},
            "corners": metrics.get("corners")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one task, 4 demonstrations, a toy config")
    parser.add_argument("--tasks", nargs="+", default=None, help="default: the scripted 2-D tasks")
    parser.add_argument("--demos", type=int, default=20)
    args = parser.parse_args()
    os.environ["LANGCOMPO_THREADS"] = "1"  # train() runs under langcompo.pipeline.torch_threads
    tasks = args.tasks or (["ball_in_box"] if args.quick else scripted_2d_tasks())
    demos = 4 if args.quick else args.demos
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-train-") as tmp:
        config_file = None
        if args.quick:
            config_file = Path(tmp) / "toy.json"
            config_file.write_text(json.dumps(QUICK_CONFIG))
        for task in tasks:
            rows.append(time_training(task, demos, config_file))
            print(json.dumps(rows[-1]), flush=True)
    out = {
        "date": str(date.today()),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores (shared), no GPU, "
                   "torch threads 1",
        "recipe": "langcompo train TASK --data FILE --out DIR --segmenter oracle (the spec's recipe)"
                  + (" --config toy" if args.quick else ""),
        "quick": args.quick,
        "rows": rows,
        "total_train_s": round(sum(r["train_s"] for r in rows), 1),
    }
    write_json((RESULTS / "quick" if args.quick else RESULTS) / "train.json", out)
    for r in rows:
        print(f"{r['task']:20s} {r['train_s']:8.1f} s")


if __name__ == "__main__":
    main()
