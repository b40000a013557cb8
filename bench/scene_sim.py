"""Scene model on ManiSkill data: training PSNR, held-out search PSNR and mask IoU.

    python -m bench.scene_sim [--model tasks/models/ball_in_box] [--data data/ball_in_box_unseen.h5]

The held-out images are colorized from ground-truth masks (the oracle segmenter), searched with the
model's corner sets (Algorithm 1), and scored: PSNR of the reconstruction against the colorized
input, IoU of each model mask M_i > 0.5 with the object's true mask, and search seconds per object.
PSNR is given at the model's working resolution (the image area-resized to it, as training,
relabeling and the search see it; comparable with the relabeled training PSNR) and at the
camera's native one (the fields rendered at 128x128 against the 128x128 image: about 3.5 dB lower
on training and held-out images alike, since the fields never saw the finer edges). Results go to
``bench/results/scene_sim.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
from datetime import date
from pathlib import Path

import numpy as np

from bench._search_options import add_search_option, with_search_overrides
from bench.data import ensure_dataset
from langcompo.pipeline import Run, demo_oracle, perceive, torch_threads
from langcompo.scene import psnr, search
from langcompo.sim.dataset import load_dataset

RESULTS = Path(__file__).parent / "results" / "scene_sim.json"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model", default="tasks/models/ball_in_box")
    parser.add_argument("--data", default="data/ball_in_box_unseen.h5")
    parser.add_argument("--out", default=str(RESULTS))
    parser.add_argument("--limit", type=int, default=None, help="search only the first N images")
    add_search_option(parser)
    args = parser.parse_args()
    run = Run.load(args.model)
    overrides = with_search_overrides(run, args.search)
    ensure_dataset(args.data, run.task, "unseen", seed=1, uniform=False)
    data = load_dataset(args.data, task=run.task)
    scores, working, ious, seconds = [], [], [], []
    for d in data.demos[: args.limit]:
        with torch_threads():
            seen = perceive(d.image, run.spec.prompts, "segmenter", demo_oracle(d, run.spec.prompts))
            found = search(run.scene, seen.image, run.corners, run.config.search, masks_hint=seen.masks,
                           seed=d.seed)
        scores.append(float(psnr(np.mean((found.reconstruction - seen.image) ** 2))))  # native resolution
        working.append(float(psnr(found.errors[0])))  # the search's own error, at the working resolution
        truth = d.true_masks()
        ious.append([float(np.logical_and(m > 0.5, t).sum() / max(np.logical_or(m > 0.5, t).sum(),
                                                                  1)) for m, t in zip(found.masks, truth)])
        seconds.append(found.seconds.tolist())
    scene_metrics = json.loads((Path(args.model) / "scene" / "metrics.json").read_text())
    relabel_psnr = float(np.mean(psnr(np.asarray(run.latents.errors)[:, 0])))
    ious_a = np.asarray(ious)
    out = {
        "date": str(date.today()),
        "machine": f"{platform.machine()}, 2-core CPU, no GPU",
        "model": args.model,
        "data": args.data,
        "search_overrides": overrides,
        "train_psnr_autodecoded": scene_metrics["train_psnr_mean"],
        "train_psnr_relabeled": relabel_psnr,
        "heldout_psnr_working_mean": float(np.mean(working)),
        "heldout_psnr_working_min": float(np.min(working)),
        "heldout_psnr_native_mean": float(np.mean(scores)),
        "heldout_psnr_native_min": float(np.min(scores)),
        "heldout_mask_iou_mean": ious_a.mean(0).tolist(),
        "heldout_mask_iou_min": ious_a.min(0).tolist(),
        "search_s_per_object_mean": float(np.mean(seconds)),
        "slots": run.spec.slot_names,
        "n": len(scores),
    }
    print(json.dumps(out, indent=1))
    Path(args.out).parent.mkdir(exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
