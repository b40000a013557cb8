"""``Run.generate`` latency per object on the shipped model and example image, start-up excluded.

    .venv/bin/python -m bench.generate [--quick] [--model tasks/models/ball_in_box] [--repeats 5]
        [--threads 1 2]

Times ``Run.generate`` on ``tasks/examples/ball_in_box/scene.png`` after a warm-up call:
segmentation (the embedded segmenter when its weights are shipped, else ground-truth masks from
the example's scene), latent search (Algorithm 1, objects in sequence), motion generation and the
reconstruction's rendering, once per torch thread count (``LANGCOMPO_THREADS``) and per search: the
run's (windowed, ``SearchConfig.window_margin``) and the same scoring every pixel. The repeats of
the counts and searches are interleaved so that a change of load hits all of them. Reports each
one's time, its ratios to the first count's and to every pixel's, and the largest differences of
the generated trajectory means and latents (the same search on more threads: under 1e-4). The
1-minute load average before and after is recorded: the times are a quiet machine's only if it is
low. ``--quick``: one timed call per count. Writes ``bench/results/generate.json``
(``bench/results/quick/`` with ``--quick``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from dataclasses import replace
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
    windowed = run.config.search
    variants = {"run": windowed, "every_pixel": replace(windowed, window_margin=None)}
    rows: dict[tuple[str, int], list[dict]] = {(v, t): [] for v in variants for t in args.threads}
    found: dict[tuple[str, int], list] = {key: [] for key in rows}
    for r in range(repeats + 1):  # repeat 0 warms up
        for variant, search_config in variants.items():
            run.config = replace(run.config, search=search_config)
            for threads in args.threads:
                os.environ[THREADS_ENV] = str(threads)
                t0 = time.perf_counter()
                res = run.generate(image, meta["prompts"], segmenter, seed=r)
                if r:
                    rows[variant, threads].append({"total_s": time.perf_counter() - t0, **res.timings})
                    found[variant, threads].append((res.trajectory.mu, res.latents[0], res.search_errors[0]))
    n = len(run.spec.slots)
    model = args.model.resolve()
    first = args.threads[0]

    def mean(key: tuple[str, int], field: str) -> float:
        return float(np.mean([row[field] for row in rows[key]]))

    def largest(key: tuple[str, int], other: tuple[str, int], part: int) -> float:
        return float(max(np.abs(a[part] - b[part]).max() for a, b in zip(found[key], found[other])))

    results = {}
    for variant in variants:
        results[variant] = {}
        for threads in args.threads:
            key = (variant, threads)
            results[variant][str(threads)] = {
                "per_object_s_mean": mean(key, "total_s") / n,
                "per_object_s_std": float(np.std([row["total_s"] for row in rows[key]]) / n),
                "search_s_per_object_mean": mean(key, "per_object_s"),
                "segment_s_mean": mean(key, "segment_s"),
                "motion_s_mean": mean(key, "generate_s"),
                "render_s_mean": mean(key, "render_s"),
                "search_ratio_to_first_threads": mean(key, "per_object_s")
                / mean((variant, first), "per_object_s"),
                "search_ratio_to_every_pixel": mean(key, "per_object_s")
                / mean(("every_pixel", threads), "per_object_s"),
                "max_trajectory_difference_to_first_threads": largest(key, (variant, first), 0),
                "max_trajectory_difference_to_every_pixel": largest(key, ("every_pixel", threads), 0),
                "max_latent_difference_to_every_pixel": largest(key, ("every_pixel", threads), 1),
                "search_error_mean": float(np.mean([f[2] for f in found[key]])),
            }
    out = {
        "date": str(date.today()),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "load_average_1min": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "model": str(model.relative_to(ROOT) if model.is_relative_to(ROOT) else model),
        "segmenter": name,
        "objects": n,
        "window_margin": windowed.window_margin,
        "search": results,
        "repeats": repeats,
    }
    print(json.dumps(out, indent=1))
    write_json((RESULTS / "quick" if args.quick else RESULTS) / "generate.json", out)
    worst = max(v["max_trajectory_difference_to_first_threads"] for r in results.values() for v in r.values())
    if worst > 1e-4:
        raise SystemExit(f"the trajectories differ by {worst:.2g} between thread counts (limit 1e-4)")


if __name__ == "__main__":
    main()
