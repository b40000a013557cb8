"""Does the pick object's perceived mask say the demonstrated grasp yaw? Leave-one-out linear maps.

    .venv/bin/python -m bench.mask_yaw --task pick_cube --data TRAIN.h5 [HELDOUT.h5 ...]

For each dataset (a stock cube task's demonstrations): the grasp yaw the demonstrator closed at
(:func:`bench.stock_failures.grasp_yaw` of the TCP at the first closed step), taken modulo 90 degrees
as the unit vector of four times the angle, and the pick slot's true mask's shape moments
(:func:`langcompo.scene.data.mask_shapes`: second order, fourth order, both). A linear map (with
intercept) from the moments to that vector is fitted on all demonstrations but one and predicts
the one left out; reported is the mean |error| (degrees, modulo 90) over the demonstrations, beside
the error of the best constant yaw (the demonstrations' circular mean). It bounds what a motion
model reading these numbers (``SceneModelConfig.anchor_shape``) could get from them. Writes
``bench/results/mask_yaw_<task>.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bench.latent_position import loo_predictions
from bench.motion_inputs import closing_step
from bench.stock_failures import grasp_yaw
from langcompo.errors import LangcompoError
from langcompo.scene.data import mask_shapes
from langcompo.sim.dataset import Dataset, load_dataset
from langcompo.sim.spec import load_task

RESULTS = Path(__file__).parent / "results"
MOMENTS = {"second": [0, 1], "fourth": [2, 3], "both": [0, 1, 2, 3]}


def fold_error(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """|pred - truth| modulo 90 degrees, in [0, 45]; angles in radians -> degrees."""
    return np.degrees(np.abs(np.angle(np.exp(4j * (pred - truth))) / 4))


def loo_yaw_errors(features: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """features [K, F], yaw [K] radians -> per demonstration the leave-one-out error (degrees)."""
    unit = loo_predictions(features, np.c_[np.cos(4 * yaw), np.sin(4 * yaw)])  # [K, 2]
    return fold_error(np.arctan2(unit[:, 1], unit[:, 0]) / 4, yaw)


def measure(data: Dataset, pick: int) -> dict:
    demos = data.demos
    yaw = np.radians([grasp_yaw(d.tcp_quat[closing_step(d.gripper)]) for d in demos])  # [K]
    shapes = np.stack([mask_shapes(d.true_masks()[pick]) for d in demos])  # [K, 4]
    constant = np.angle(np.exp(4j * yaw).mean()) / 4
    constant_deg = float(fold_error(np.full_like(yaw, constant), yaw).mean())
    out = {"demos": len(demos), "constant_deg": round(constant_deg, 1)}
    for name, cols in MOMENTS.items():
        errors = loo_yaw_errors(shapes[:, cols], yaw)
        out[f"{name}_deg"] = round(float(errors.mean()), 1)
        out[f"{name}_median_deg"] = round(float(np.median(errors)), 1)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="pick_cube")
    parser.add_argument("--data", type=Path, nargs="+", required=True, help="Datasets of the task.")
    args = parser.parse_args()
    try:
        spec = load_task(args.task)
        pick = next(i for i, s in enumerate(spec.slots) if s.role == "pick")
        rows = {str(path): measure(load_dataset(path, task=spec.name), pick) for path in args.data}
    except (LangcompoError, StopIteration) as exc:
        raise SystemExit(f"error: {exc or 'the task has no pick slot'}") from None
    for path, row in rows.items():
        print(path, json.dumps(row))
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / f"mask_yaw_{args.task}.json"
    out.write_text(json.dumps({"task": args.task, "datasets": rows}, indent=1))
    print(f"-> {out}")


if __name__ == "__main__":
    main()
