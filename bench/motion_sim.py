"""Motion model on ManiSkill data with latents from the scene model's search.

    python -m bench.motion_sim [--model tasks/models/ball_in_box] [--train data/ball_in_box_train.h5]
                               [--heldout data/ball_in_box_heldout.h5]

For each held-out demonstration (training objects at uniform positions:
``langcompo collect ball_in_box -n 20 --split train --uniform --seed 7 --out data/ball_in_box_heldout.h5``)
the image is colorized from ground-truth masks, searched (Algorithm 1) and the trajectory generated:
MED (cm) against the demonstrated TCP positions, and the gating weight on each slot before the grasp
and from transport to release. The "w/o gating" ablation is trained on the same relabeled latents.
Results go to ``bench/results/motion_sim.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from datetime import date
from pathlib import Path

import numpy as np

from bench.data import ensure_dataset
from langcompo.motion import MotionTrainConfig, med_cm, train_motion_model, trajectory_poses
from langcompo.pipeline import Run, demo_oracle, perceive, torch_threads
from langcompo.scene import search
from langcompo.sim.dataset import load_dataset

RESULTS = Path(__file__).parent / "results" / "motion_sim.json"


def evaluate(run: Run, motion, heldout, latents: list[np.ndarray]) -> dict:
    names = list(run.spec.phases)
    meds, before, carry, place = [], [], [], []
    for d, z in zip(heldout.demos, latents):
        traj = motion.generate(z)
        pos, _, _ = trajectory_poses(traj)
        meds.append(med_cm(pos, d.tcp_pos))
        p = dict(zip(names, d.phases.tolist()))
        before.append(traj.gating[: p["grasp"]].mean(0))
        carry.append(traj.gating[p["transport"] : p["retreat"]].mean(0))
        place.append(traj.gating[p["lower"] : p["retreat"]].mean(0))
    return {
        "med_cm_mean": float(np.mean(meds)),
        "med_cm_std": float(np.std(meds)),
        "med_cm_max": float(np.max(meds)),
        "gating_before_grasp": np.mean(before, 0).tolist(),
        "gating_transport_to_release": np.mean(carry, 0).tolist(),
        "gating_lower_and_release": np.mean(place, 0).tolist(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model", default="tasks/models/ball_in_box")
    parser.add_argument("--train", default="data/ball_in_box_train.h5")
    parser.add_argument("--heldout", default="data/ball_in_box_heldout.h5")
    args = parser.parse_args()
    run = Run.load(args.model)
    ensure_dataset(args.train, run.task, "train", seed=0, uniform=False)
    ensure_dataset(args.heldout, run.task, "train", seed=7, uniform=True)
    heldout = load_dataset(args.heldout, task=run.task)
    train = load_dataset(args.train, task=run.task)
    latents = []
    with torch_threads():
        for d in heldout.demos:
            seen = perceive(d.image, run.spec.prompts, "segmenter", demo_oracle(d, run.spec.prompts))
            latents.append(search(run.scene, seen.image, run.corners, run.config.search,
                                  masks_hint=seen.masks, seed=d.seed).latents[0])
        t0 = time.perf_counter()
        no_gating_cfg = MotionTrainConfig.from_dict({**run.config.motion.to_dict(),
                                                     "model": {**run.config.motion.model.to_dict(),
                                                               "gating": False}})
        no_gating = train_motion_model(run.latents, train.stack("tcp_pos"), train.stack("tcp_quat"),
                                       train.stack("gripper"), no_gating_cfg, None, seed=0)
        t_no = time.perf_counter() - t0
    out = {
        "date": str(date.today()),
        "machine": f"{platform.machine()}, 2-core CPU, no GPU",
        "model": args.model,
        "heldout": args.heldout,
        "n": len(heldout),
        "slots": run.spec.slot_names,
        "ours": evaluate(run, run.motion, heldout, latents),
        "without_gating": {**evaluate(run, no_gating, heldout, latents), "train_s": t_no},
    }
    print(json.dumps(out, indent=1))
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
