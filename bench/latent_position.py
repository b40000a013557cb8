"""Does each object's latent encode where the object is? A run's latents against its training scenes.

    .venv/bin/python -m bench.latent_position --run RUN --data TRAIN.h5

For every slot of a 2-D run, on the demonstrations it was trained on (no simulation, seconds):

- latent -> image: leave-one-out R^2 of a linear map from the slot's best relabeled latent z_i to
  its true mask's image centroid (u, v, pixels) and sqrt(area). The motion model reads position
  through z_i, and the search moves an object by convex combinations of corner latents, so both
  need z_i to vary smoothly, close to linearly, with the object's position. 1 is a perfect code;
  at or below 0 the latent says no more than the mean. Needs K >= 2 (d_z + 1) demonstrations
  (18 for d_z = 8), else it is reported as None. An anchored run's states [z_i, a_i] are measured by
  z_i alone (a_i, the mask's box centre, is where the object is by construction);
- image -> world: leave-one-out R^2 of a quadratic map from those image descriptors to the
  object's 3-D position (the dataset's ``object_pos``). Near 1 when one view shows where the object
  is (its height through its position and apparent size); below 1 on the axes the view cannot see;
- anchor -> world: for an anchored run, the leave-one-out error (cm) of a quadratic map from what an
  anchor can hold, the coarse mask's box centre at the working resolution and an extent (log sqrt
  of the area share), to the object's 3-D position; the extent taken from the perceived (true) mask
  (``SceneModelConfig.anchor_extent``'s) or from the coarse mask itself;
- the motion model's fit of its own training trajectories: the predicted end of the trajectory
  (TCP position, best latent) against the demonstrated end, its mean error and per-axis slope
  (1: the prediction moves with the demonstrations; below 1: shrunk towards their mean), and the
  predicted standard deviation there;
- with ``--heldout``: the same for held-out demonstrations, their latents found by the run's search
  on their images (oracle masks), as an execution plans: whether the fit carries to new scenes.

``--data`` may hold more demonstrations than the run was trained on: a sweep job trains on the
first K of its pool, and so are they taken here. Writes
``bench/results/latent_position_<task>_<run name, or a sweep job's method_n<size>_s<seed>>.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bench.heldout_search import run_label
from langcompo.errors import LangcompoError
from langcompo.pipeline import Result, Run, demo_oracle, torch_threads
from langcompo.pipeline.perception import demo_prompts, training_masks
from langcompo.scene.data import box_centres, mask_extents, resize_masks
from langcompo.sim.dataset import Dataset, load_dataset

RESULTS = Path(__file__).parent / "results"


def loo_predictions(features: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Each row of targets [K, D] predicted by least squares on features [K, F] (+ 1) fitted to the
    other K - 1 rows: [K, D]."""
    x = np.c_[features, np.ones(len(features))]
    pred = np.zeros_like(targets, dtype=np.float64)
    for k in range(len(x)):
        keep = np.arange(len(x)) != k
        w, *_ = np.linalg.lstsq(x[keep], targets[keep], rcond=None)
        pred[k] = x[k] @ w
    return pred


def loo_r2(features: np.ndarray, targets: np.ndarray) -> list[float] | None:
    """Leave-one-out R^2 per target column of least squares targets [K, D] ~ features [K, F] (+ 1).

    None unless K >= 2 (F + 1): with fewer points each left-out fit is (nearly) an interpolation.
    """
    if len(features) < 2 * (features.shape[1] + 1):
        return None
    pred = loo_predictions(features, targets)
    spread = ((targets - targets.mean(axis=0)) ** 2).sum(axis=0)
    return np.round(1.0 - ((pred - targets) ** 2).sum(axis=0) / np.maximum(spread, 1e-12), 3).tolist()


def image_descriptors(segmentation: np.ndarray, slot_id: int) -> np.ndarray:
    """(u, v, sqrt(area)) in pixels of one slot's true mask; NaN where the slot is out of view."""
    ys, xs = np.nonzero(segmentation == slot_id)
    if len(xs) == 0:
        return np.full(3, np.nan)
    return np.array([xs.mean(), ys.mean(), np.sqrt(len(xs))])


def quadratic(features: np.ndarray) -> np.ndarray:
    """Features [K, F] -> [K, F + F (F + 1) / 2]: the features and their pairwise products."""
    f = features.shape[1]
    pairs = [features[:, a] * features[:, b] for a in range(f) for b in range(a, f)]
    return np.c_[features, np.stack(pairs, axis=1)]


def loo_error_cm(features: np.ndarray, targets: np.ndarray) -> float:
    """Mean leave-one-out error (cm) of least squares targets [K, 3] (metres) ~ features [K, F] (+ 1)."""
    errors = np.linalg.norm(loo_predictions(features, targets) - targets, axis=1)  # [K]
    return round(100 * float(errors.mean()), 2)


def anchor_to_world(run: Run, demos: list, slot: int, objects: np.ndarray) -> dict:
    """Leave-one-out error (cm) of the slot's 3-D position from its anchor: the coarse box centre
    with the extent of the true mask, or of the coarse mask."""
    size = tuple(run.scene.config.image_size)
    centres, fine, coarse = [], [], []
    for d in demos:
        true = d.true_masks()[slot]
        box = training_masks(true[None])  # [1, H, W], the coarse mask the scene model sees
        centres.append(box_centres(resize_masks(box, size))[0])
        fine.append(mask_extents(true[None])[0])
        coarse.append(mask_extents(box)[0])
    centres = np.stack(centres)
    return {kind: loo_error_cm(quadratic(np.c_[centres, np.array(e)]), objects)
            for kind, e in (("true_mask_extent", fine), ("coarse_mask_extent", coarse))}


def measure(run: Run, data: Path) -> dict:
    dataset = load_dataset(data, task=run.task)
    states = run.latents.z[:, 0]  # [K, N, state_dim], the best candidate per demonstration
    z = states[..., : run.scene.config.latent_dim]  # [K, N, d_z]: an anchored model's states end in a_i
    if len(states) > len(dataset.demos):
        raise SystemExit(f"the run was trained on {len(states)} demonstrations, {data} holds "
                         f"{len(dataset.demos)}")
    dataset = dataset.select(list(range(len(z))))  # a sweep job trains on the first K of its pool
    objects = dataset.stack("object_pos")  # [K, N, 3]
    slots = []
    for i, name in enumerate(run.spec.slot_names):
        desc = np.stack([image_descriptors(d.segmentation, int(d.slot_ids[i])) for d in dataset.demos])
        seen = ~np.isnan(desc).any(axis=1)
        slots.append({
            "slot": name,
            "in_view": int(seen.sum()),
            "image_range_px": np.ptp(desc[seen], axis=0).round(1).tolist(),
            "latent_to_image_r2": loo_r2(z[seen, i], desc[seen]),
            "image_to_world_r2": loo_r2(quadratic(desc[seen]), objects[seen, i]),
        })
        if run.scene.config.anchored:
            seen_demos = [d for d, v in zip(dataset.demos, seen) if v]
            slots[-1]["anchor_to_world_cm"] = anchor_to_world(run, seen_demos, i, objects[seen, i])
    with torch_threads():
        mu, sigma, _ = run.motion.generate_batch(states)  # [K, T, D]
    fit = end_fit(dataset.stack("tcp_pos")[:, -1], mu[:, -1, :3], sigma[:, -1, :3])
    return {"run": str(run.folder), "task": run.task, "data": str(data), "slots": slots, "motion_fit": fit}


def end_fit(end_true: np.ndarray, end_pred: np.ndarray, sigma: np.ndarray) -> dict:
    """Predicted trajectory ends [K, 3] (and their sigma [K, 3]) against the demonstrated ones [K, 3]."""
    return {
        "end_error_cm": round(float(100 * np.linalg.norm(end_pred - end_true, axis=1).mean()), 2),
        "end_slope_xyz": [round(float(np.polyfit(end_true[:, a], end_pred[:, a], 1)[0]), 3)
                          for a in range(3)],
        "end_range_cm": np.round(100 * np.ptp(end_true, axis=0).astype(np.float64), 1).tolist(),
        "end_sigma_cm": np.round(100 * sigma.mean(axis=0).astype(np.float64), 2).tolist(),
    }


def heldout_generations(run: Run, held: Dataset) -> list[Result]:
    """The run's generation on each held-out demonstration's image: oracle masks and the run's
    search, as ``langcompo execute`` plans (the demonstration's seed seeds the search)."""
    with torch_threads():
        return [run.generate(d.image, p, demo_oracle(d, p), seed=d.seed)
                for d, p in zip(held.demos, demo_prompts(run.spec, held))]


def heldout_fit(run: Run, data: Path) -> dict:
    """The generated trajectories' ends on held-out demonstrations' images against the demonstrated
    ends."""
    dataset = load_dataset(data, task=run.task)
    results = heldout_generations(run, dataset)
    fit = end_fit(dataset.stack("tcp_pos")[:, -1], np.stack([r.trajectory.mu[-1, :3] for r in results]),
                  np.stack([r.trajectory.sigma[-1, :3] for r in results]))
    return {"data": str(data), "demos": len(results), **fit}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True, help="A trained 2-D run folder.")
    parser.add_argument("--data", type=Path, required=True, help="The dataset the run was trained on.")
    parser.add_argument("--heldout", type=Path, help="Held-out demonstrations: also the fit of their ends.")
    args = parser.parse_args()
    try:
        run = Run.load(args.run)
        result = measure(run, args.data)
        if args.heldout is not None:
            result["heldout_fit"] = heldout_fit(run, args.heldout)
    except LangcompoError as exc:  # a missing run, a dataset of another task: one line
        raise SystemExit(f"error: {exc}") from None
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / f"latent_position_{result['task']}_{run_label(args.run)}.json"
    out.write_text(json.dumps(result, indent=1))
    for s in result["slots"]:
        print(f"{s['slot']}: latent->image (u, v, sqrt area) R2 {s['latent_to_image_r2']}, "
              f"image->world xyz R2 {s['image_to_world_r2']}, image range {s['image_range_px']} px"
              + (f", anchor->world {s['anchor_to_world_cm']} cm" if "anchor_to_world_cm" in s else ""))
    f = result["motion_fit"]
    print(f"motion fit of the training ends: {f['end_error_cm']} cm, slopes {f['end_slope_xyz']}, "
          f"sigma {f['end_sigma_cm']} cm")
    if "heldout_fit" in result:
        h = result["heldout_fit"]
        print(f"held-out ends ({h['demos']} demos, searched): {h['end_error_cm']} cm, "
              f"slopes {h['end_slope_xyz']}, sigma {h['end_sigma_cm']} cm")
    print(f"-> {out}")


if __name__ == "__main__":
    main()
