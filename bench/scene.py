"""Scene-model benchmark: training time, reconstruction quality, latent-search time per object.

    .venv/bin/python -m bench.scene [--quick]

Synthetic scenes (langcompo.scene.synthetic): 20 training images on the jittered grid, 20
held-out uniform ones, 64 x 64. Trains with the default configs (one thread), grows the corner
sets, relabels the training images, searches every held-out image, and compares a few search
settings on the first 10 held-out images (the SearchConfig defaults against their neighbours).
Writes bench/results/scene.json and the Fig. 1 middle-row panel bench/results/scene_fig1.png.
``--quick``: 6 training and 3 held-out images, a few hundred training steps, a small search and
no settings comparison, into bench/results/quick/.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from langcompo.scene import (
    SceneModelConfig,
    SceneTrainConfig,
    SearchConfig,
    StageConfig,
    find_corner_sets,
    psnr,
    relabel,
    search,
    train_scene_model,
    write_scene_figure,
)
from langcompo.scene.synthetic import SyntheticSceneConfig, make_scenes
from langcompo.types import mask_iou

RESULTS = Path(__file__).resolve().parent / "results"
# --quick: a toy training and search, to check the benchmark runs
QUICK_TRAIN = SceneTrainConfig(background=StageConfig(steps=60, batch_size=1024),
                               objects=StageConfig(steps=60, batch_size=1024),
                               joint=StageConfig(steps=30, batch_size=1024))
QUICK_SEARCH = SearchConfig(num_samples=8, refine_steps=3, max_corners=3)

VARIANTS = {
    "default": {},
    "P128_L'4": {"num_samples": 128, "preselect": 4, "max_candidates": 4},
    "10_steps": {"refine_steps": 10},
    "lr_0.04": {"refine_lr": 0.04},
    "no_blur": {"blur_sigma": 0.0},
}


def evaluate(model, corners, test, config: SearchConfig, count: int) -> dict[str, float]:
    """Search ``count`` held-out images: PSNR; per object mask IoU, centroid error (hard masks) and wall
    seconds; CPU seconds per object (the machine is shared, so wall time includes waiting)."""
    psnrs, ious, cents, secs, cpu = [], [], [], [], []
    for k in range(count):
        began = time.process_time()
        r = search(model, test.inputs.images[k], corners, config, test.inputs.masks[k], seed=0)
        cpu.append((time.process_time() - began) / len(r.seconds))
        pred, true = r.masks > 0.5, test.true_masks[k]
        psnrs.append(float(psnr(r.errors[0])))
        ious.append([mask_iou(p, t) for p, t in zip(pred, true)])
        ys, xs = np.mgrid[0 : true.shape[1], 0 : true.shape[2]]
        w = pred / np.maximum(pred.sum(axis=(1, 2), keepdims=True), 1)
        centroid = np.stack([(w * xs).sum(axis=(1, 2)) + 0.5, (w * ys).sum(axis=(1, 2)) + 0.5], axis=1)
        cents.append(np.linalg.norm(centroid - test.positions[k], axis=1))
        secs.append(r.seconds)
    return {
        "psnr_mean": float(np.mean(psnrs)),
        "iou_mean": np.mean(ious, axis=0).round(3).tolist(),
        "iou_min": np.min(ious, axis=0).round(3).tolist(),
        "centroid_error_px": np.mean(cents, axis=0).round(2).tolist(),
        "seconds_per_object": np.mean(secs, axis=0).round(3).tolist(),
        "cpu_seconds_per_object": round(float(np.mean(cpu)), 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="toy size, no search-settings comparison")
    args = parser.parse_args()
    torch.set_num_threads(1)
    synth = SyntheticSceneConfig()
    num_train, num_test = (6, 3) if args.quick else (20, 20)
    train_config, config = (QUICK_TRAIN, QUICK_SEARCH) if args.quick else (SceneTrainConfig(), SearchConfig())
    train, test = make_scenes(synth, num_train, "train", seed=0), make_scenes(synth, num_test, "test", seed=1)
    out_dir = RESULTS / "quick" if args.quick else RESULTS
    results: dict = {
        "machine": "2-core CPU (shared), no GPU, torch threads 1",
        "images": f"{num_train} train / {num_test} held-out, {synth.size}x{synth.size}",
        "quick": args.quick,
    }

    with tempfile.TemporaryDirectory() as tmp:
        began = time.perf_counter()
        model = train_scene_model(train.inputs, SceneModelConfig(), train_config, Path(tmp), seed=0)
        results["train_seconds"] = round(time.perf_counter() - began, 1)
        metrics = json.loads((Path(tmp) / "metrics.json").read_text())
    results["train_stage_seconds"] = {k: round(v, 1) for k, v in metrics["seconds"].items()}
    results["train_psnr_own_latents"] = round(metrics["train_psnr_mean"], 2)
    print(
        f"training: {results['train_seconds']} s {results['train_stage_seconds']}, PSNR "
        f"{results['train_psnr_own_latents']} dB"
    )

    began = time.perf_counter()
    corners = find_corner_sets(model, train.inputs, config, seed=0)
    results["corner_seconds"] = round(time.perf_counter() - began, 1)
    results["corner_sizes"] = [len(c) for c in corners]
    began = time.perf_counter()
    latents = relabel(model, train.inputs, corners, config, seed=0)
    results["relabel_seconds"] = round(time.perf_counter() - began, 1)
    results["train_psnr_relabeled"] = round(float(psnr(latents.errors[:, 0]).mean()), 2)
    print(
        f"corners {results['corner_sizes']} in {results['corner_seconds']} s; relabeled training PSNR "
        f"{results['train_psnr_relabeled']} dB ({results['relabel_seconds']} s)"
    )

    results["held_out"] = evaluate(model, corners, test, config, len(test.inputs.images))
    print(f"held-out ({num_test}):", results["held_out"])
    if not args.quick:
        results["search_settings_10_held_out"] = {}
        for name, change in VARIANTS.items():
            row = evaluate(model, corners, test, SearchConfig(**change), 10)
            results["search_settings_10_held_out"][name] = row
            print(f"  {name:10s} {row}")

    r = search(model, test.inputs.images[0], corners, config, test.inputs.masks[0], seed=0)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_scene_figure(
        out_dir / "scene_fig1.png", test.inputs.images[0], r.reconstruction, r.masks, ["disc", "square"]
    )
    (out_dir / "scene.json").write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {out_dir / 'scene.json'}")


if __name__ == "__main__":
    main()
