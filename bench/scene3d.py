"""3-D scene model benchmark on box_in_drawer: training time, search time per object, key-pose errors,
success.

    .venv/bin/python -m bench.scene3d [--quick] [--episodes 10] [--seed 0] [--run DIR]
        [--search FIELD=VALUE ...]

Trains the pipeline (occupancy MoE + motion model) on 4 training demonstrations
(``data/box_in_drawer_train4_s0.h5``, collected when missing), then on 8 held-out demonstrations of
the training objects at uniform positions (``data/box_in_drawer_uniform8_s7.h5``) searches each
scan (rebuilt from its fused points alone, as ``generate --scan`` does) and measures the position
error of the predicted key poses against the demonstration: the TCP at the first step of
``grasp_handle`` (the drawer-handle grasp) and of ``grasp`` (the box grasp). With ``--episodes N``
it also executes N novel configurations in ManiSkill (``langcompo execute --split train
--uniform``, seeds 100..). Training goes to a temporary folder, so its time is a fresh run's
(``--run DIR`` keeps it; a finished run there is reloaded, not retrained). ``--search`` overrides
fields of the run's SearchConfig for the held-out searches and the episodes (the trained run is
unchanged), to compare search settings on one trained model. Writes bench/results/scene3d.json and
the figure bench/results/scene3d_meshes.png (scan meshes beside the reconstructions, three held-out
scenes). ``--quick``: 2 training and 2 held-out demonstrations, a toy training and search, no
episodes, into bench/results/quick/.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from langcompo.data.dataset import load_dataset
from langcompo.evaluate.data import DATA_DIR, ensure_dataset
from langcompo.motion import MotionTrainConfig
from langcompo.pipeline import (
    Run,
    VolumePipelineConfig,
    execute_many,
    generate_from_scan,
    train,
    write_scan_figure,
)
from langcompo.scene import SceneTrainConfig, SearchConfig, StageConfig
from langcompo.sim.scan import scan_from_points
from langcompo.types import mask_iou

RESULTS = Path(__file__).resolve().parent / "results"
TASK = "box_in_drawer"
KEY_PHASES = {"drawer_handle": "grasp_handle", "box": "grasp"}
# --quick: a toy training and search, to check the benchmark runs
QUICK = VolumePipelineConfig(
    scene_train=SceneTrainConfig(background=StageConfig(steps=30, batch_size=512),
                                 objects=StageConfig(steps=30, batch_size=512),
                                 joint=StageConfig(steps=20, batch_size=512), surface_fraction=0.5),
    search=SearchConfig(num_samples=8, refine_steps=2, min_corners=2, max_corners=2, surface_points=512,
                        free_points=128, refine_space="weights", refine_lr=0.05),
    motion=MotionTrainConfig(max_steps=30, val_fraction=0.0),
)


def with_search_overrides(run: Run, items: list[str]) -> dict[str, Any]:
    """Replace ``run.config.search`` by a copy with the ``FIELD=VALUE`` items applied (each value read as
    YAML: ``window_margin=0.5``, ``window_margin=null``); returns the overrides, for the results file."""
    overrides = {k: yaml.safe_load(v) for k, v in (item.split("=", 1) for item in items)}
    run.with_search(overrides)
    return overrides


def measure(run: Run, heldout: Path) -> tuple[dict[str, Any], list[tuple[str, Any, np.ndarray]]]:
    """Search every held-out scan: seconds per object, occupancy IoU and key-pose errors (cm); also the
    figure rows of the first three scenes."""
    held = load_dataset(heldout, task=TASK)
    starts = {name: list(run.spec.phases).index(phase) for name, phase in KEY_PHASES.items()}
    errors: dict[str, list[float]] = {name: [] for name in KEY_PHASES}
    per_object, cpu_per_object, ious, rows = [], [], [], []
    for k, (demo, stored) in enumerate(zip(held.demos, held.scans)):
        scan = scan_from_points(stored.points, run.spec.scan)  # from the fused points alone
        scan.slot_boxes = stored.slot_boxes  # the simulator's segmentation orders the search (as in execute)
        cpu = time.process_time()
        result = generate_from_scan(run, scan, seed=k)
        cpu_per_object.append((time.process_time() - cpu) / len(run.spec.slots))
        per_object.append(result.timings["per_object_s"])
        ious.append(mask_iou(result.reconstruction > 0.5, stored.occupancy()))
        pos, _, _ = result.poses()  # [T, 3]
        for name, index in starts.items():
            t = int(demo.phases[index])
            errors[name].append(float(np.linalg.norm(pos[t] - demo.tcp_pos[t])) * 100)
        if k < 3:
            rows.append((f"held-out {k}", stored, result.reconstruction))
    report = {
        "heldout_demos": len(held),
        "search_s_per_object": {"mean": float(np.mean(per_object)), "max": float(np.max(per_object))},
        "search_cpu_s_per_object": float(np.mean(cpu_per_object)),
        "heldout_occupancy_iou": {"mean": float(np.mean(ious)), "min": float(np.min(ious))},
        "key_pose_error_cm": {
            name: {"mean": float(np.mean(v)), "max": float(np.max(v)), "per_demo": [round(x, 3) for x in v]}
            for name, v in errors.items()
        },
    }
    return report, rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="toy size, no episodes")
    parser.add_argument("--run", type=Path, default=None, help="keep the trained run in this folder")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0, help="training seed (VolumePipelineConfig.seed)")
    parser.add_argument("--search", action="append", default=[], metavar="FIELD=VALUE",
                        help="override a SearchConfig field of the run's search (repeatable), e.g. "
                             "refine_steps=60")
    args = parser.parse_args()
    torch.set_num_threads(1)
    num_train, num_held = (2, 2) if args.quick else (4, 8)
    episodes = 0 if args.quick else args.episodes
    out_dir = RESULTS / "quick" if args.quick else RESULTS
    base = QUICK if args.quick else VolumePipelineConfig()

    train_data = ensure_dataset(DATA_DIR / f"{TASK}_train{num_train}_s0.h5", TASK, num_train, "train", 0)
    heldout = ensure_dataset(DATA_DIR / f"{TASK}_uniform{num_held}_s7.h5", TASK, num_held, "train", 7,
                             uniform=True)
    with tempfile.TemporaryDirectory(prefix="bench-scene3d-") as tmp:
        folder = args.run or Path(tmp) / "run"
        began = time.perf_counter()
        run = train(TASK, train_data, folder, dataclasses.replace(base, seed=args.seed))
        train_wall = time.perf_counter() - began
        overrides = with_search_overrides(run, args.search)
        metrics = json.loads((folder / "metrics.json").read_text())
        scene_metrics = json.loads((folder / "scene" / "metrics.json").read_text())
        searched, rows = measure(run, heldout)
        out_dir.mkdir(parents=True, exist_ok=True)
        write_scan_figure(out_dir / "scene3d_meshes.png", rows, run.spec)
        report: dict[str, Any] = {
            "task": TASK,
            "quick": args.quick,
            "train_demos": len(run.latents.z),
            "train_wall_s": train_wall,
            "scene_train_s": scene_metrics["seconds"],
            "scene_train_iou": scene_metrics.get("train_iou_mean"),
            "relabel_s": metrics.get("relabel_s"),
            "motion_s": metrics.get("motion_s"),
            "corners": metrics.get("corners"),
            **searched,
            "threads": 1,
            "train_seed": args.seed,
            "search_overrides": overrides,
        }
        if episodes:
            seeds = range(args.first_seed, args.first_seed + episodes)
            ex = execute_many(run, seeds, "train", uniform=True)
            report["execute"] = {"command": f"langcompo execute --model RUN --seed {args.first_seed} "
                                            f"--episodes {episodes} --split train --uniform",
                                 "successes": ex["successes"], "episodes": len(ex["episodes"]),
                                 "rows": ex["episodes"]}
    (out_dir / "scene3d.json").write_text(json.dumps(report, indent=1) + "\n")
    shown = {k: v for k, v in report.items() if k != "execute"}
    if "execute" in report:
        shown["successes"] = report["execute"]["successes"]
    print(json.dumps(shown, indent=1))


if __name__ == "__main__":
    main()
