"""Motion-model variants on a trained box_in_drawer run: key-pose errors with searched and ideal latents.

    .venv/bin/python -m bench.motion3d --run runs/box_in_drawer5 [--variants uniform,proximity+mix64@2 ...]

Keeps the run's scene model and relabeled latents and retrains only the motion model, once per
variant, then measures the position error of the key poses (first step of ``grasp_handle`` and of
``grasp``) on the 8 held-out demonstrations of ``bench/scene3d.py``:
- *searched*: with the latents the search finds on each held-out scan (cached in the run folder,
  ``heldout_latents.npy``);
- *ideal*: with the convex mix of the training latents whose weights reproduce the held-out scene's
  object positions (non-negative least squares), i.e. what a perfect search would return. The
  demonstrations themselves are affine in the positions (the same mix of their key poses is within
  0.13 cm), so an error here is the motion model's interpolation.
A variant is ``+``-joined options, ``@SEED`` for the training seed: ``uniform`` (relevance scores
start at zero), ``proximity`` (at ``proximity_scores``, 5 cm), ``mixN`` (N convex mixes of the
demonstrations), ``entX`` (gating-entropy weight X), ``dropX`` (latent dropout X, warm-up 0.6).
Writes bench/results/motion3d.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import torch
from scipy.optimize import nnls

from bench.scene3d import KEY_PHASES
from langcompo.motion import convex_mixes, proximity_scores, train_motion_model
from langcompo.pipeline import Run, generate_from_scan
from langcompo.sim.dataset import load_dataset
from langcompo.sim.scan import scan_from_points

RESULTS = Path(__file__).parent / "results"


def ideal_latents(train_z: np.ndarray, train_pos: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """Per object, the convex mix of train_z [K, N, d_z] whose xy positions train_pos [K, N, 3] give pos [N,
    3]."""
    out = []
    for i in range(train_z.shape[1]):
        # positions in dm, plus sum-to-one
        a = np.vstack([train_pos[:, i, :2].T * 10, np.ones(len(train_pos))])
        w, _ = nnls(a, np.concatenate([pos[i, :2] * 10, [1.0]]))
        out.append(w @ train_z[:, i])
    return np.stack(out)  # [N, d_z]


def key_pose_errors(model, latents: np.ndarray, demos, starts: dict[str, int]) -> dict[str, float]:
    """Mean key-pose position error (cm) of ``model`` for latents [M, N, d_z] against ``demos``."""
    errors = {name: [] for name in starts}
    for z, demo in zip(latents, demos):
        mu = model.generate(z).mu
        for name, index in starts.items():
            t = int(demo.phases[index])
            errors[name].append(float(np.linalg.norm(mu[t, :3] - demo.tcp_pos[t])) * 100)
    return {name: float(np.mean(v)) for name, v in errors.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=Path, default=Path("runs/box_in_drawer5"))
    parser.add_argument("--train", type=Path, default=Path("data/box_in_drawer_train4.h5"))
    parser.add_argument("--heldout", type=Path, default=Path("data/box_in_drawer_heldout8.h5"))
    parser.add_argument("--variants",
                        default="uniform,uniform+ent1.0,uniform+mix64,proximity,proximity+mix64")
    parser.add_argument("--out", type=Path, default=RESULTS / "motion3d.json")
    args = parser.parse_args()
    torch.set_num_threads(1)
    run = Run.load(args.run)
    train, held = load_dataset(args.train), load_dataset(args.heldout)
    starts = {name: list(run.spec.phases).index(phase) for name, phase in KEY_PHASES.items()}
    cache = args.run / "heldout_latents.npy"
    if cache.is_file():
        searched = np.load(cache)
    else:
        found = []
        for k, stored in enumerate(held.scans):
            scan = scan_from_points(stored.points, run.spec.scan)
            scan.slot_boxes = stored.slot_boxes
            found.append(generate_from_scan(run, scan, seed=k).latents[0])
        searched = np.stack(found)  # [8, N, d_z]
        np.save(cache, searched)
    train_pos = np.stack([np.asarray(d.object_pos) for d in train.demos])  # [K, N, 3]
    ideal = np.stack([ideal_latents(run.latents.z[:, 0], train_pos,
                                    np.asarray(d.object_pos)) for d in held.demos])
    demos = (run.latents, train.stack("tcp_pos"), train.stack("tcp_quat"), train.stack("gripper"))
    th = int(held.demos[0].phases[starts["drawer_handle"]])
    rows = []
    for variant in args.variants.split(","):
        spec, _, seed = variant.partition("@")
        cfg, data, scores = run.config.motion, demos, None
        for option in spec.split("+"):
            if option == "proximity":
                scores = proximity_scores(train.stack("tcp_pos"), train_pos, 0.05)
            elif option.startswith("mix"):
                data = convex_mixes(*demos, count=int(option[3:]), seed=0)
            elif option.startswith("ent"):
                cfg = dataclasses.replace(cfg, gating_entropy=float(option[3:]))
            elif option.startswith("drop"):
                cfg = dataclasses.replace(cfg, latent_dropout=float(option[4:]), dropout_warmup=0.6)
            elif option != "uniform":
                raise SystemExit(f"unknown variant option {option!r}")
        t0 = time.perf_counter()
        model = train_motion_model(*data, cfg, seed=int(seed or 0), initial_scores=scores)
        row = {"variant": variant, "searched_cm": key_pose_errors(model, searched, held.demos, starts),
               "ideal_cm": key_pose_errors(model, ideal, held.demos, starts),
               "gating_at_handle": model.generate(searched[0]).gating[th].round(3).tolist(),
               "train_s": time.perf_counter() - t0}
        print(json.dumps(row), flush=True)
        rows.append(row)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"run": str(args.run), "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
