"""Benchmark of the embedded segmenter on synthetic scenes: training cost, accuracy, latency.

    .venv/bin/python -m bench.segment [--quick] [--steps N] [--scenes N]

Trains the embedded segmenter on the procedural generator's *train* instances (seed 0), evaluates
on scenes of *unseen* instances (default prompts, held-out phrasings, colour prompts, absent
objects), and times ``segment`` at 128x128 on one thread. Prints the numbers and writes them to
``bench/results/segment.json``; the trained folder goes to ``runs/bench_segment`` (not shipped;
rerunning reuses it). Training time is wall-clock under whatever else runs on the machine.
``--quick``: 5 training steps of 2 scenes into a temporary folder, 6 evaluation scenes, into
bench/results/quick/.
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from langcompo.io import read_json, write_json
from langcompo.segment.synthetic import SyntheticConfig, SyntheticScenes
from langcompo.segment.text_encoder import shared_encoder
from langcompo.segment.train import TrainConfig, evaluate_segmenter, train_embedded

RESULTS = Path(__file__).resolve().parent / "results"


def time_segment(segmenter, image: np.ndarray, prompts: list[str], repeats: int) -> float:
    """Median seconds per prompt of ``segment(image, prompts)`` (embeddings already cached)."""
    segmenter.segment(image, prompts)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        segmenter.segment(image, prompts)
        times.append(time.perf_counter() - t0)
    return float(np.median(times)) / len(prompts)


def measure(args: argparse.Namespace, cfg: TrainConfig, out_dir: Path) -> None:
    """Train (or reuse) the segmenter in ``args.out``, evaluate and time it; write
    ``out_dir/segment.json``."""
    # A finished run of this config in --out is reused; its metrics.json keeps the training time.
    segmenter = train_embedded(SyntheticScenes(SyntheticConfig(split="train"), seed=0), cfg, args.out, seed=0)
    trained = read_json(Path(args.out) / "metrics.json")

    unseen = SyntheticScenes(SyntheticConfig(split="unseen"), seed=1)
    seen = SyntheticScenes(SyntheticConfig(split="train"), seed=1)
    metrics_unseen = evaluate_segmenter(segmenter, unseen, num_scenes=args.scenes, seed=1)
    metrics_seen = evaluate_segmenter(segmenter, seen, num_scenes=args.scenes // 2, seed=1)

    image = unseen(0).image
    encoder = shared_encoder()
    t1 = time.perf_counter()
    encoder.encode(["a prompt never seen before"])
    encode_s = time.perf_counter() - t1
    latency = {
        "ms_per_prompt_1": 1e3 * time_segment(segmenter, image, ["ball"], 30),
        "ms_per_prompt_4": 1e3 * time_segment(segmenter, image, ["ball", "box", "cup", "red paper"], 15),
        "ms_encode_new_prompt": 1e3 * encode_s,
    }
    results = {
        "machine": f"{platform.processor() or platform.machine()}, 2-core CPU, no GPU, torch "
                   f"{torch.__version__}, 1 thread",
        "date": time.strftime("%Y-%m-%d"),
        "command": f".venv/bin/python -m bench.segment --steps {args.steps} --scenes {args.scenes}",
        "train_config": cfg.to_dict(),
        "seconds_per_step": trained["seconds_per_step"],
        "train_minutes": trained["seconds_per_step"] * args.steps / 60,
        "loss_history": trained["history"],
        "unseen_instances": metrics_unseen,
        "train_instances": metrics_seen,
        "latency_128px": latency,
        "checkpoint_mb": sum(f.stat().st_size for f in Path(args.out).iterdir()) / 2**20,
    }
    print(json.dumps(results, indent=2))
    write_json(out_dir / "segment.json", results)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="toy training and evaluation")
    parser.add_argument("--steps", type=int, default=1200)
    parser.add_argument("--scenes", type=int, default=200)
    parser.add_argument("--out", default="runs/bench_segment")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.quick:
        with tempfile.TemporaryDirectory(prefix="bench-segment-") as tmp:
            args.steps, args.scenes, args.out = 5, 6, tmp
            toy = TrainConfig(steps=args.steps, batch_images=2, prompts_per_image=2, warmup_steps=1)
            measure(args, toy, RESULTS / "quick")
    else:
        measure(args, TrainConfig(steps=args.steps), RESULTS)


if __name__ == "__main__":
    main()
