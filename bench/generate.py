"""``Run.generate`` latency per object on the shipped model and example image, start-up excluded.

    .venv/bin/python -m bench.generate [--quick] [--model tasks/models/ball_in_box] [--repeats 5]
        [--threads 1 2]

Times ``Run.generate`` on ``tasks/examples/ball_in_box/scene.png`` after a warm-up call:
segmentation (the embedded segmenter when its weights are shipped, else ground-truth masks from
the example's scene), latent search (Algorithm 1, objects in sequence) and motion generation, once
per torch thread count (``LANGCOMPO_THREADS``), the repeats of the counts interleaved so that a
change of load hits both. Reports each count's time, their ratio to the first, and the largest
difference of the generated trajectory means from the first count's (the same search on more
threads: it must stay under 1e-4). The 1-minute load average before and after is recorded: the
times are a quiet machine's only if it is low. ``--quick``: one timed call per count. Writes
``bench/results/generate.json`` (``bench/results/quick/`` with ``--quick``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from datetime import date
from pathlib import Path

import numpy as np

from langcompo.io import read_json, write_json
from langcompo.pipeline import EXAMPLE, SHIPPED, THREADS_ENV, Run, load_image, make_task_env, oracle_resolver
from langcompo.segment import build_segmenter
from langcompo.segment.builder import DEFAULT_EMBEDDED_WEIGHTS
from langcompo.sim.demos import observe
from langcompo.sim.layout import Layout

RESULTS = Path(__file__).resolve().parent / "results"
ROOT = Path(__file__).resolve().parents[1]


def example_segmenter(run: Run, meta: dict) -> tuple[str, object]:
    """The embedded segmenter if its weights are shipped, else the oracle of the example's scene."""
    if (DEFAULT_EMBEDDED_WEIGHTS / "config.json").is_file():
        return "embedded", build_segmenter("embedded")
    env = make_task_env(run.spec, meta["split"])
    try:
        layout = Layout.from_json(meta["layout"])
        env.reset(seed=meta["seed"], options={"layout": layout, "reconfigure": True})
        _, seg, _, _ = observe(env, run.spec)
        return "oracle", build_segmenter("oracle", segmentation=seg, resolve=oracle_resolver(env))
    finally:
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one timed call per thread count")
    parser.add_argument("--model", type=Path, default=SHIPPED)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    repeats = 1 if args.quick else args.repeats
    run = Run.load(args.model)
    meta = read_json(EXAMPLE / "scene.json")
    image, _ = load_image(EXAMPLE / "scene.png", tuple(run.header["image_size"]))
    name, segmenter = example_segmenter(run, meta)
    load_before = os.getloadavg()[0]
    rows: dict[int, list[dict]] = {t: [] for t in args.threads}
    means: dict[int, list[np.ndarray]] = {t: [] for t in args.threads}
    for r in range(repeats + 1):  # repeat 0 warms up
        for threads in args.threads:
            os.environ[THREADS_ENV] = str(threads)
            t0 = time.perf_counter()
            res = run.generate(image, meta["prompts"], segmenter, seed=r)
            if r:
                rows[threads].append({"total_s": time.perf_counter() - t0, **res.timings})
                means[threads].append(res.trajectory.mu)
    n = len(run.spec.slots)
    model = args.model.resolve()
    first = args.threads[0]
    per_threads = {}
    for threads, timed in rows.items():
        per_threads[str(threads)] = {
            "per_object_s_mean": float(np.mean([r["total_s"] for r in timed]) / n),
            "per_object_s_std": float(np.std([r["total_s"] for r in timed]) / n),
            "search_s_per_object_mean": float(np.mean([r["per_object_s"] for r in timed])),
            "segment_s_mean": float(np.mean([r["segment_s"] for r in timed])),
            "motion_s_mean": float(np.mean([r["generate_s"] for r in timed])),
            "search_ratio_to_first": float(np.mean([r["per_object_s"] for r in timed])
                                           / np.mean([r["per_object_s"] for r in rows[first]])),
            "max_trajectory_difference": float(max(np.abs(a - b).max()
                                                   for a, b in zip(means[threads], means[first]))),
        }
    out = {
        "date": str(date.today()),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "load_average_1min": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "model": str(model.relative_to(ROOT) if model.is_relative_to(ROOT) else model),
        "segmenter": name,
        "objects": n,
        "threads": per_threads,
        "repeats": repeats,
    }
    print(json.dumps(out, indent=1))
    write_json((RESULTS / "quick" if args.quick else RESULTS) / "generate.json", out)
    worst = max(v["max_trajectory_difference"] for v in per_threads.values())
    if worst > 1e-4:
        raise SystemExit(f"the trajectories differ by {worst:.2g} between thread counts (limit 1e-4)")


if __name__ == "__main__":
    main()
