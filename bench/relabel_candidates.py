"""Latent relabeling's L (Sec. IV-C) against execution: how many candidates per demonstration the
motion model should train on.

    .venv/bin/python -m bench.relabel_candidates [--run runs/ptb] [--candidates 2 8] [--motion-seeds 0 1]
                                                 [--seed 1000 -n 50] [--segmenter oracle]

The default run is the shipped ball_in_box model on 20 scenes with one motion seed.

For each L: relabel the run's training images with its scene model and corner sets, keeping L
candidates within ``--threshold`` x the best error (L = 2 uses the inference search's threshold,
1.5: the relabeling of runs trained before ``pipeline.RELABEL_CANDIDATES``); for each motion seed
train the motion model on the K x L pairs; then generate and execute on the unseen-instance scenes
``--seed`` .. ``--seed + n - 1`` as ``langcompo execute`` does. The scene seeds default to 1000 on,
not the 100-149 that README reports, so that choosing L does not look at the reported scenes.
Per (L, seed): successes and the grasp offset per category (:mod:`bench.grasp_error`). Writes
``bench/results/relabel_candidates_<task>_<run name>.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from bench.data import ensure_dataset
from bench.grasp_error import measure, summarise
from langcompo.motion import train_motion_model
from langcompo.pipeline import SHIPPED, Run, observable_demos, scene_inputs
from langcompo.scene import relabel
from langcompo.sim.dataset import Dataset, load_dataset
from langcompo.types import SceneInputs

RESULTS = Path(__file__).parent / "results"


def training_inputs(run: Run) -> tuple[Dataset, SceneInputs]:
    """The run's training demonstrations (collected if missing) and the scene model's inputs."""
    data_path = ensure_dataset(run.header["dataset"], run.task, "train", seed=0, uniform=False,
                               demos=run.header["demos"])
    dataset, _ = observable_demos(load_dataset(data_path, task=run.task))
    inputs, _ = scene_inputs(dataset, run.spec, run.config)
    return dataset, inputs


def relabeled(run: Run, dataset: Dataset, inputs: SceneInputs, candidates: int, threshold: float,
              motion_seeds: list[int]) -> tuple[list[Run], float]:
    """The run with its latents relabeled at L = ``candidates`` and one motion model per seed
    (held in memory; the run folder is not touched), and the relabeling's seconds."""
    search = dataclasses.replace(run.config.search, relabel_candidates=candidates,
                                 relabel_threshold=threshold)
    t0 = time.perf_counter()
    latents = relabel(run.scene, inputs, run.corners, search, seed=run.config.seed)
    seconds = time.perf_counter() - t0
    arrays = (dataset.stack("tcp_pos"), dataset.stack("tcp_quat"), dataset.stack("gripper"))
    runs = []
    for seed in motion_seeds:
        motion = train_motion_model(latents, *arrays, run.config.motion, seed=seed)
        runs.append(Run(run.folder, run.header, run.scene, run.corners, latents, motion))
    return runs, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, default=SHIPPED)
    parser.add_argument("--candidates", type=int, nargs="+", default=[2, 8])
    parser.add_argument("--threshold", type=float, default=2.0, help="relabeling's lambda for L > 2")
    parser.add_argument("--motion-seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--segmenter", default="oracle")
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("-n", type=int, default=20)
    args = parser.parse_args()
    run = Run.load(args.run)
    seeds = list(range(args.seed, args.seed + args.n))
    dataset, inputs = training_inputs(run)
    rows = []
    for candidates in args.candidates:
        threshold = run.config.search.threshold if candidates <= 2 else args.threshold
        runs, seconds = relabeled(run, dataset, inputs, candidates, threshold, args.motion_seeds)
        for motion_seed, variant in zip(args.motion_seeds, runs):
            scenes = measure(variant, seeds, "unseen", args.segmenter)
            offsets = np.array([s["grasp_offset_cm"] for s in scenes if "grasp_offset_cm" in s])  # [S, 3]
            row = {"candidates": candidates, "threshold": threshold, "motion_seed": motion_seed,
                   "relabel_s": round(seconds, 1), "successes": sum(s["success"] for s in scenes),
                   "scenes": len(scenes),
                   "grasp_x_std_cm": round(float(offsets[:, 0].std()), 2), "per_category": summarise(scenes)}
            rows.append(row)
            print(f"L={candidates} (lambda {threshold}) motion seed {motion_seed}: "
                  f"{row['successes']}/{row['scenes']}, "
                  f"grasp x spread {row['grasp_x_std_cm']} cm, relabeling {seconds:.0f} s", flush=True)
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / f"relabel_candidates_{run.task}_{Path(args.run).name}.json"
    out.write_text(json.dumps({"run": str(args.run), "segmenter": args.segmenter,
                               "seeds": [args.seed, args.seed + args.n],
                               "rows": rows}, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    from langcompo.sim.runtime import prepare_environment

    prepare_environment()
    main()
