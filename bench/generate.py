"""``Run.generate`` latency per object on the shipped model and example image, start-up excluded.

    .venv/bin/python -m bench.generate [--quick] [--model tasks/models/ball_in_box] [--repeats 5]

Times ``Run.generate`` on ``tasks/examples/ball_in_box/scene.png`` after a warm-up call:
segmentation (the embedded segmenter when its weights are shipped, else ground-truth masks from
the example's scene), latent search (Algorithm 1, objects in sequence) and motion generation, on
one torch thread. ``--quick``: one timed call. Writes ``bench/results/generate.json``
(``bench/results/quick/`` with ``--quick``).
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
import torch

from langcompo.io import read_json, write_json
from langcompo.pipeline import EXAMPLE, SHIPPED, Run, load_image, make_task_env, oracle_resolver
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
    parser.add_argument("--quick", action="store_true", help="one timed call")
    parser.add_argument("--model", type=Path, default=SHIPPED)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    repeats = 1 if args.quick else args.repeats
    torch.set_num_threads(1)
    run = Run.load(args.model)
    meta = read_json(EXAMPLE / "scene.json")
    image, _ = load_image(EXAMPLE / "scene.png", tuple(run.header["image_size"]))
    name, segmenter = example_segmenter(run, meta)
    run.generate(image, meta["prompts"], segmenter)  # warm-up
    rows = []
    for r in range(repeats):
        t0 = time.perf_counter()
        res = run.generate(image, meta["prompts"], segmenter, seed=r)
        rows.append({"total_s": time.perf_counter() - t0, **res.timings})
    n = len(run.spec.slots)
    model = args.model.resolve()
    out = {
        "date": str(date.today()),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, torch threads 1",
        "model": str(model.relative_to(ROOT) if model.is_relative_to(ROOT) else model),
        "segmenter": name,
        "objects": n,
        "per_object_s_mean": float(np.mean([r["total_s"] for r in rows]) / n),
        "per_object_s_std": float(np.std([r["total_s"] for r in rows]) / n),
        "search_s_per_object_mean": float(np.mean([r["per_object_s"] for r in rows])),
        "segment_s_mean": float(np.mean([r["segment_s"] for r in rows])),
        "motion_s_mean": float(np.mean([r["generate_s"] for r in rows])),
        "repeats": repeats,
    }
    print(json.dumps(out, indent=1))
    write_json((RESULTS / "quick" if args.quick else RESULTS) / "generate.json", out)


if __name__ == "__main__":
    main()
