"""``generate`` latency per object, process start-up excluded.

    python -m bench.generate [--model tasks/models/ball_in_box] [--repeats 5]

Times ``Run.generate`` on the shipped example image after a warm-up call: segmentation (the
embedded segmenter when its weights are shipped, else ground-truth masks from the example's scene),
latent search (Algorithm 1, objects in sequence) and motion generation. Results go to
``bench/results/generate.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import date
from pathlib import Path

import numpy as np

from langcompo.io import read_json
from langcompo.pipeline import EXAMPLE, SHIPPED, Run, load_image, make_task_env, oracle_resolver
from langcompo.segment import build_segmenter
from langcompo.segment.builder import DEFAULT_EMBEDDED_WEIGHTS
from langcompo.sim.demos import observe
from langcompo.sim.layout import Layout

RESULTS = Path(__file__).parent / "results" / "generate.json"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model", default=str(SHIPPED))
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    run = Run.load(args.model)
    meta = read_json(EXAMPLE / "scene.json")
    image, _ = load_image(EXAMPLE / "scene.png", tuple(run.header["image_size"]))
    if (DEFAULT_EMBEDDED_WEIGHTS / "config.json").is_file():
        name, segmenter = "embedded", build_segmenter("embedded")
    else:
        env = make_task_env(run.spec, meta["split"])
        env.reset(seed=meta["seed"],
                  options={"layout": Layout.from_json(meta["layout"]), "reconfigure": True})
        _, seg, _, _ = observe(env, run.spec)
        name, segmenter = "oracle", build_segmenter("oracle", segmentation=seg, resolve=oracle_resolver(env))
        env.close()
    run.generate(image, meta["prompts"], segmenter)  # warm-up
    rows = []
    for r in range(args.repeats):
        t0 = time.perf_counter()
        res = run.generate(image, meta["prompts"], segmenter, seed=r)
        rows.append({"total_s": time.perf_counter() - t0, **res.timings})
    n = len(run.spec.slots)
    out = {
        "date": str(date.today()),
        "machine": f"{platform.machine()}, 2-core CPU, no GPU",
        "model": args.model,
        "segmenter": name,
        "objects": n,
        "per_object_s_mean": float(np.mean([r["total_s"] for r in rows]) / n),
        "per_object_s_std": float(np.std([r["total_s"] for r in rows]) / n),
        "search_s_per_object_mean": float(np.mean([r["per_object_s"] for r in rows])),
        "segment_s_mean": float(np.mean([r["segment_s"] for r in rows])),
        "motion_s_mean": float(np.mean([r["generate_s"] for r in rows])),
        "repeats": args.repeats,
    }
    print(json.dumps(out, indent=1))
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
