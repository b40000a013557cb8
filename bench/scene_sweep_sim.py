"""Convex weights along a 1-D sweep of an object's true position, on ManiSkill renders.

    python -m bench.scene_sweep_sim [--model tasks/models/ball_in_box] [--steps 9]

The first training layout of the model's dataset is re-rendered with the picked object (the ball)
slid along x across its whole training range, everything else fixed. Each image is colorized from
ground-truth masks and searched (Algorithm 1); the best candidate's convex weights alpha over the
ball's corner set give an implied position sum_j alpha_j x(c_j), x(c_j) being the true x of the
training demonstration whose latent is corner j. The implied positions must increase with the true
x. Results go to ``bench/results/scene_sweep_sim.json`` and a PNG beside it.
"""

from __future__ import annotations

import argparse
import json
import platform
from dataclasses import replace
from datetime import date
from pathlib import Path

import numpy as np

from langcompo.pipeline import Run, perceive, torch_threads
from langcompo.scene import search
from langcompo.segment import build_segmenter
from langcompo.sim.dataset import Dataset, load_dataset
from langcompo.sim.layout import Layout

RESULTS = Path(__file__).parent / "results" / "scene_sweep_sim.json"


def corner_positions(run: Run, dataset: Dataset, slot: int) -> np.ndarray:
    """float [C, 3]: the true position of the training object behind each corner of ``slot``."""
    z = run.scene.latents.detach().numpy()[:, slot]  # [K, d_z]
    rows = [int(np.flatnonzero(np.all(np.isclose(z, c), axis=1))[0]) for c in run.corners[slot]]
    return np.stack([dataset.demos[k].object_pos[slot] for k in rows])


def sweep(run: Run, dataset: Dataset, slot: int = 0, steps: int = 9) -> dict:
    """Slide ``slot``'s object along x over its range; the implied x of each search."""
    from langcompo.sim.demos import observe
    from langcompo.sim.runtime import make_task_env

    spec = run.spec
    base = Layout.from_json(dataset.layouts[0])
    lo, hi = spec.slots[slot].x
    xs = np.linspace(lo, hi, steps)
    corners = corner_positions(run, dataset, slot)
    env = make_task_env(spec, "train")
    implied, implied_y = [], []
    try:
        for x in xs:
            placements = list(base.slots)
            placements[slot] = replace(placements[slot], x=float(x))
            env.reset(seed=0,
                      options={"layout": Layout(tuple(placements), base.distractors), "reconfigure": True})
            image, seg, _, ids = observe(env, spec)
            lookup = dict(zip(spec.prompts, ids.tolist()))
            oracle = build_segmenter("oracle", segmentation=seg, resolve=lambda p, lookup=lookup: [lookup[p]])
            with torch_threads():
                seen = perceive(image, spec.prompts, "segmenter", oracle)
                found = search(run.scene, seen.image, run.corners, run.config.search,
                               masks_hint=seen.masks, seed=0)
            alpha = found.weights[slot][0]  # [C]
            implied.append(float(alpha @ corners[:, 0]))
            implied_y.append(float(alpha @ corners[:, 1]))
    finally:
        env.close()
    implied_a = np.asarray(implied)
    return {
        "slot": spec.slot_names[slot],
        "true_x": xs.tolist(),
        "implied_x": implied,
        "implied_y": implied_y,
        "true_y": float(base.slots[slot].y),
        "corner_x": corners[:, 0].tolist(),
        "monotone": bool(np.all(np.diff(implied_a) > 0)),
        "correlation": float(np.corrcoef(xs, implied_a)[0, 1]),
    }


def write_figure(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4, 3.4))
    ax.plot(result["true_x"], result["implied_x"], "o-", label="implied by the convex weights")
    ax.plot(result["true_x"], result["true_x"], "k--", lw=0.8, label="identity")
    ax.scatter(result["corner_x"], result["corner_x"], marker="x", c="r", label="corners")
    ax.set(xlabel=f"true {result['slot']} x (m)", ylabel="sum_j alpha_j x(c_j) (m)",
           title="ball_in_box: sweep along x")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model", default="tasks/models/ball_in_box")
    parser.add_argument("--steps", type=int, default=9)
    parser.add_argument("--out", default=str(RESULTS))
    args = parser.parse_args()
    run = Run.load(args.model)
    from bench.data import ensure_dataset

    data_path = ensure_dataset(run.header["dataset"], run.task, "train", seed=0, uniform=False,
                               demos=run.header["demos"])
    result = sweep(run, load_dataset(data_path, task=run.task), steps=args.steps)
    out = {"date": str(date.today()), "machine": f"{platform.machine()}, 2-core CPU, no GPU",
           "model": args.model, **result}
    print(json.dumps(out, indent=1))
    Path(args.out).parent.mkdir(exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    write_figure(result, Path(args.out).with_suffix(".png"))


if __name__ == "__main__":
    main()
