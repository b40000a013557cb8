"""Where a run's held-out error comes from: per demonstration, the search against the trajectory.

    .venv/bin/python -m bench.heldout_search
        [--run runs/sweeps/table1/jobs/stack_cube/ours/none/n50_s0/model] [--segmenter embedded]

The default run is the shipped ball_in_box model. A 3-D run (a task scanned in 3-D, e.g.
``pick_cube_3d``) searches each demonstration's scan; its IoU is with the slot's occupied voxels in
its box.

For each unseen-instance held-out demonstration of the run's task (oracle segmentation as
``heldout_med``, or the embedded segmenter, whose masks' IoU with the truth is then given too): MED, the
position error at the pick slot's grasp (the first step of the
``close`` phase) and at the end, the IoU of the scene model's mask M_i with each slot's true mask
after the search, the search's reconstruction error and its seconds per object (the summary's
without the first demonstration, which warms torch up). A search that misses an object shows as
an IoU near 0 with a search error several times the others'. An *outlier* is a demonstration whose
grasp (MED where the task has no ``close`` phase) is over 10 cm off. Seeds as in the sweeps
(the run's seed + demonstration index), so MED equals the sweep's. Writes
``bench/results/heldout_search_<task>_<run name>.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np

from bench._search_options import add_search_option, with_search_overrides
from langcompo.evaluate.data import HELDOUT_SEED, ensure_dataset, heldout_path
from langcompo.evaluate.policies import Observation
from langcompo.pipeline import SHIPPED, Run, demo_prompts, generate_from_scan, torch_threads
from langcompo.scene.volume import occupancy_iou
from langcompo.segment import build_segmenter
from langcompo.segment.base import PromptNotFoundError
from langcompo.sim.dataset import load_dataset

RESULTS = Path(__file__).parent / "results"


def mask_iou(model_mask: np.ndarray, truth: np.ndarray) -> float:
    """IoU of a soft model mask (thresholded at 0.5, resized to the truth's size) with a bool mask."""
    m = cv2.resize(model_mask.astype(np.float32), truth.shape[::-1], interpolation=cv2.INTER_LINEAR) > 0.5
    union = np.logical_or(m, truth).sum()
    return 1.0 if union == 0 else float(np.logical_and(m, truth).sum() / union)


OUTLIER_CM = 10.0


def run_label(folder: Path) -> str:
    """A run's name in result files: a sweep job's (.../jobs/<task>/<method>/<variant>/n<size>_s<seed>/model)
    method, variant unless none, and key; else the run folder's name."""
    if folder.name != "model":
        return folder.name
    return "_".join(p for p in folder.parts[-4:-1] if p != "none")


def measure(run: Run, heldout_file: Path, segmenter: str = "oracle") -> list[dict]:
    spec = run.spec
    shared = None if segmenter == "oracle" else build_segmenter(segmenter)
    held = load_dataset(heldout_file, task=spec.name)
    close = list(spec.phases).index("close") if "close" in spec.phases else None
    rows = []
    with torch_threads():
        for k, (demo, prompts) in enumerate(zip(held.demos, demo_prompts(spec, held))):
            obs = Observation.of_demo(demo, prompts)
            seg = shared or build_segmenter("oracle", segmentation=obs.segmentation, resolve=obs.resolve)
            try:
                if run.volume:  # a 3-D run searches the demonstration's scan
                    result = generate_from_scan(run, held.scans[k], seed=run.config.seed + k)
                else:
                    result = run.generate(obs.image, obs.prompts, seg, seed=run.config.seed + k)
            except PromptNotFoundError as exc:
                rows.append({"demo": k, "not_found": str(exc)})
                continue
            pos = result.poses()[0]
            err = np.linalg.norm(pos - demo.tcp_pos, axis=1) * 100.0  # [T] cm
            if run.volume:  # each slot's occupied voxels in its box; no segmenter
                scan = held.scans[k]
                truth = scan.slot_voxels()
                ious = [occupancy_iou(result.model_masks[i] > 0.5, truth[i]) for i in range(len(truth))]
                segment = [1.0] * len(truth)
            else:
                truth = demo.true_masks()
                ious = [mask_iou(result.model_masks[i], truth[i]) for i in range(len(truth))]
                segment = [mask_iou(result.perceived.masks[i].astype(np.float32), truth[i])
                           for i in range(len(truth))]
            rows.append({
                "demo": k,
                "med_cm": float(err.mean()),
                "grasp_cm": float(err[demo.phases[close]]) if close is not None else None,
                "end_cm": float(err[-1]),
                "mask_iou": ious,
                "segment_iou": segment,
                "search_error": float(np.asarray(result.search_errors)[0]),
                "search_s_per_object": result.timings["per_object_s"],
                "object_xy_cm": (np.asarray(demo.object_pos)[:, :2] * 100.0).round(1).tolist(),
            })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, default=SHIPPED, help="A trained run folder.")
    parser.add_argument("--heldout", type=int, default=10,
                        help="Held-out demonstrations (the sweeps' default: 10).")
    parser.add_argument("--data-dir", type=Path, default=Path("data"))
    parser.add_argument("--segmenter", default="oracle", choices=["oracle", "embedded"])
    add_search_option(parser)
    args = parser.parse_args()
    run = Run.load(args.run)
    overrides = with_search_overrides(run, args.search)
    held = heldout_path(run.spec.name, args.heldout, args.data_dir)
    # the sweeps' held-out set; collected if missing
    ensure_dataset(held, run.spec.name, args.heldout, "unseen", HELDOUT_SEED)
    rows = measure(run, held, args.segmenter)
    missing = [r for r in rows if "not_found" in r]
    rows = [r for r in rows if "not_found" not in r]
    med = np.array([r["med_cm"] for r in rows])
    outliers = [r["demo"] for r in rows
                if (r["grasp_cm"] if r["grasp_cm"] is not None else r["med_cm"]) > OUTLIER_CM]
    rest = [r["med_cm"] for r in rows if r["demo"] not in outliers]
    summary = {
        "run": str(args.run), "task": run.spec.name, "segmenter": args.segmenter,
        "search_overrides": overrides,
        "med_cm": float(med.mean()) if rows else None, "not_found": missing,
        "med_cm_without_outliers": float(np.mean(rest)) if rest else None,
        "outliers": outliers,
        "mask_iou_mean": np.mean([r["mask_iou"] for r in rows], axis=0).round(3).tolist() if rows else None,
        # the first demonstration warms torch up
        "search_s_per_object": (float(np.mean([r["search_s_per_object"] for r in rows[1:]]))
                                if rows[1:] else None),
        "rows": rows,
    }
    RESULTS.mkdir(exist_ok=True)
    name = run_label(args.run)
    suffix = ("" if args.segmenter == "oracle" else f"_{args.segmenter}")
    suffix += "".join(f"_{k}-{v}" for k, v in overrides.items())
    out = RESULTS / f"heldout_search_{run.spec.name}_{name}{suffix}.json"
    out.write_text(json.dumps(summary, indent=2) + "\n")
    for r in rows:
        print(f"demo {r['demo']}: MED {r['med_cm']:5.1f} cm  grasp {r['grasp_cm'] or float('nan'):5.1f}  "
              f"end {r['end_cm']:5.1f}  "
              f"IoU {' '.join(f'{x:.2f}' for x in r['mask_iou'])} (segmenter "
              f"{' '.join(f'{x:.2f}' for x in r['segment_iou'])})  "
              f"search error {r['search_error']:.4f}")
    for r in missing:
        print(f"demo {r['demo']}: {r['not_found']}")
    print(f"MED {summary['med_cm']} cm; grasp over {OUTLIER_CM:.0f} cm off in demos {outliers}; MED without "
          f"them {summary['med_cm_without_outliers']}; model-mask IoU {summary['mask_iou_mean']}; search "
          f"{summary['search_s_per_object']} s per object")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
