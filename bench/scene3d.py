"""3-D scene model benchmark on box_in_drawer: training time, search time per object, key-pose errors,
success.

    .venv/bin/python -m bench.scene3d [--episodes 10] [--run runs/box_in_drawer5] [--seed 0]
        [--search FIELD=VALUE ...]

Trains the pipeline (occupancy MoE + motion model) on 4 training demonstrations (collected when
missing: ``langcompo collect box_in_drawer -n 4 --split train --seed 0``), then on 8 held-out
demonstrations of the training objects at uniform positions (``-n 8 --split train --uniform
--seed 7``) searches each scan (rebuilt from its fused points alone, as ``generate --scan`` does)
and measures the position error of the predicted key poses against the demonstration: the TCP at
the first step of ``grasp_handle`` (the drawer-handle grasp) and of ``grasp`` (the box grasp).
With ``--episodes N`` it also executes N novel configurations in ManiSkill (``langcompo execute
--split train --uniform``, seeds 100..). Writes bench/results/scene3d.json and the figure
bench/results/scene3d_meshes.png (scan meshes beside the reconstructions, three held-out scenes).
``--search`` overrides fields of the run's SearchConfig for the held-out searches and the episodes
(the trained run is unchanged), to compare search settings on one trained model.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from bench._search_options import add_search_option, with_search_overrides
from bench.data import ensure_dataset
from langcompo.pipeline import (
    VolumePipelineConfig,
    execute_many,
    generate_from_scan,
    train,
    write_scan_figure,
)
from langcompo.scene.volume import occupancy_iou
from langcompo.sim.dataset import load_dataset
from langcompo.sim.scan import scan_from_points

RESULTS = Path(__file__).parent / "results"
DATA = Path("data")
KEY_PHASES = {"drawer_handle": "grasp_handle", "box": "grasp"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=Path, default=Path("runs/box_in_drawer5"))
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0, help="training seed (VolumePipelineConfig.seed)")
    parser.add_argument("--out", type=Path, default=RESULTS / "scene3d.json")
    add_search_option(parser)
    args = parser.parse_args()
    torch.set_num_threads(1)

    train_data = ensure_dataset(DATA / "box_in_drawer_train4.h5", "box_in_drawer", "train", seed=0,
                                uniform=False, demos=4)
    heldout_data = ensure_dataset(DATA / "box_in_drawer_heldout8.h5", "box_in_drawer", "train", seed=7,
                                  uniform=True, demos=8)
    began = time.perf_counter()
    run = train("box_in_drawer", train_data, args.run, VolumePipelineConfig(seed=args.seed))
    train_wall = time.perf_counter() - began
    overrides = with_search_overrides(run, args.search)
    metrics = json.loads((args.run / "metrics.json").read_text())
    scene_metrics = json.loads((args.run / "scene" / "metrics.json").read_text())

    held = load_dataset(heldout_data)
    starts = {name: list(run.spec.phases).index(phase) for name, phase in KEY_PHASES.items()}
    errors = {name: [] for name in KEY_PHASES}
    per_object, cpu_per_object, ious, rows = [], [], [], []
    for k, (demo, stored) in enumerate(zip(held.demos, held.scans)):
        scan = scan_from_points(stored.points, run.spec.scan)  # from the fused points alone
        scan.slot_boxes = stored.slot_boxes  # the simulator's segmentation orders the search (as in execute)
        cpu = time.process_time()
        result = generate_from_scan(run, scan, seed=k)
        cpu_per_object.append((time.process_time() - cpu) / len(run.spec.slots))
        per_object.append(result.timings["per_object_s"])
        ious.append(occupancy_iou(result.reconstruction > 0.5, stored.occupancy()))
        pos, _, _ = result.poses()
        for name, index in starts.items():
            t = int(demo.phases[index])
            errors[name].append(float(np.linalg.norm(pos[t] - demo.tcp_pos[t])) * 100)
        if k < 3:
            rows.append((f"held-out {k}", stored, result.reconstruction))
    write_scan_figure(RESULTS / "scene3d_meshes.png", rows, run.spec)

    report: dict = {
        "task": "box_in_drawer",
        "train_demos": len(run.latents.z),
        "heldout_demos": len(held),
        "train_wall_s": train_wall,
        "scene_train_s": scene_metrics["seconds"],
        "scene_train_iou": scene_metrics.get("train_iou_mean"),
        "relabel_s": metrics.get("relabel_s"),
        "motion_s": metrics.get("motion_s"),
        "corners": metrics.get("corners"),
        "search_s_per_object": {"mean": float(np.mean(per_object)), "max": float(np.max(per_object))},
        "search_cpu_s_per_object": float(np.mean(cpu_per_object)),
        "heldout_occupancy_iou": {"mean": float(np.mean(ious)), "min": float(np.min(ious))},
        "key_pose_error_cm": {
            name: {"mean": float(np.mean(v)), "max": float(np.max(v)),
                   "per_demo": [round(x, 3) for x in v]} for name, v in errors.items()
        },
        "threads": 1,
        "train_seed": args.seed,
        "search_overrides": overrides,
    }
    if args.episodes:
        seeds = range(args.first_seed, args.first_seed + args.episodes)
        ex = execute_many(run, seeds, "train", uniform=True)
        report["execute"] = {"command": f"langcompo execute --model {args.run} --seed {args.first_seed} "
                                        f"--episodes {args.episodes} --split train --uniform",
                             "successes": ex["successes"], "episodes": len(ex["episodes"]),
                             "rows": ex["episodes"]}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1) + "\n")
    shown = {k: v for k, v in report.items() if k != "execute"}
    if "execute" in report:
        shown["successes"] = report["execute"]["successes"]
    print(json.dumps(shown, indent=1))


if __name__ == "__main__":
    main()
