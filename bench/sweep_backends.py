"""Wall time of ``tasks/sweeps/ci.yaml`` from nothing on each sweep backend.

    .venv/bin/python -m bench.sweep_backends [--quick] [--runs local1 local2 ray2]

``local1``: the local backend, 1 worker (the jobs in this process); ``local2``: the local pool,
2 workers; ``ray2``: the ray backend on a local Ray instance with 2 CPUs (its start-up is timed
apart). The data are collected first, once, and not timed; DINO-FiLM runs on a tiny random DINOv2
as in the tests. Each run starts from an empty sweep folder. Writes ``bench/results/sweep_backends.json``
with the machine's CPU count and load averages before and after each run. ``--quick``: the
manifest cut to ours without robustness variants, on ``local1`` alone, into bench/results/quick/.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path

from langcompo.evaluate.data import ensure_task_data
from langcompo.evaluate.jobs import SweepConfig
from langcompo.evaluate.sweep import run_sweep

RESULTS = Path(__file__).resolve().parent / "results"
MANIFEST = Path(__file__).parents[1] / "tasks" / "sweeps" / "ci.yaml"


def tiny_dino(path: Path) -> Path:
    from transformers import Dinov2Config, Dinov2Model

    config = Dinov2Config(
        hidden_size=32,
        num_hidden_layers=2,
        num_attention_heads=2,
        intermediate_size=64,
        patch_size=8,
        image_size=32,
    )
    Dinov2Model(config).save_pretrained(path)
    return path


def timed(config: SweepConfig, root: Path, run: str) -> dict:
    """One sweep from nothing on the backend ``run`` names: seconds and the load around it."""
    load_before = os.getloadavg()
    started = time.perf_counter()
    ray_start = None
    if run == "ray2":
        import ray

        ray.init(
            num_cpus=2,
            include_dashboard=False,
            _temp_dir=tempfile.mkdtemp(prefix="ray", dir="/tmp"),
            log_to_driver=False,
        )
        ray_start = time.perf_counter() - started
        try:
            run_sweep(config, root, backend="ray")
        finally:
            ray.shutdown()
    else:
        run_sweep(config, root, workers=int(run.removeprefix("local")))
    seconds = time.perf_counter() - started
    return {
        "run": run,
        "seconds": seconds,
        "ray_start_s": ray_start,
        "load_before": load_before,
        "load_after": os.getloadavg(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="ours alone, no variants, local1 alone")
    parser.add_argument(
        "--runs", nargs="+", default=["local1", "local2", "ray2"], choices=["local1", "local2", "ray2"]
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="sweep-bench-") as tmp:
        tmp = Path(tmp)
        config = replace(SweepConfig.load(MANIFEST), data_dir=str(tmp / "data"))
        if args.quick:
            config = replace(config, methods=("ours",), variants=("none",))
            args.runs = ["local1"]
        else:
            config = replace(config, dino_path=str(tiny_dino(tmp / "dino")))
        task = config.tasks[0]
        ensure_task_data(task, config.pool_for(task), config.heldout, Path(config.data_dir))
        runs = []
        for run in args.runs:
            runs.append(timed(config, tmp / run, run))
            print(json.dumps(runs[-1]), flush=True)
    out = {
        "manifest": "tasks/sweeps/ci.yaml" + (" (ours, no variants)" if args.quick else ""),
        "date": datetime.now(timezone.utc).isoformat(timespec="minutes"),
        "cpus": os.cpu_count(),
        "runs": runs,
    }
    out_dir = RESULTS / "quick" if args.quick else RESULTS
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "sweep_backends.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
