"""Where NFMP (Grid) on Wall Avoidance loses to the paper's: the time encoding, the training budget.

    .venv/bin/python -m bench.nfmp_grid [--variants nfmp film_on_grid nfmp_4000] [--reuse-nfmp MODEL]

Trains each variant on the task's grid pool (``data/<task>_grid_s0.h5``, training seed 0) and
measures it as a sweep job does (MED on the 10 unseen held-out demonstrations, success on the 20
unseen scenes of seeds 100-119), plus the MED on its own 81 training demonstrations (how well it
fits the grid) and the episodes' wall touches and goal reaches. Variants:

- ``nfmp``: the shipped NFMP (Grid) config (raw t, 1500 steps); ``--reuse-nfmp`` takes the model
  of a sweep job instead of training it again;
- ``film_on_grid``: CNN-FiLM's config (t with 12 Fourier frequencies) on the same grid;
- ``nfmp_4000``: NFMP with 4000 steps.

Writes bench/results/nfmp_grid_<task>.json (merged with an earlier run's variants).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from langcompo.evaluate.baselines import train_baseline
from langcompo.evaluate.baselines.registry import config_class
from langcompo.evaluate.data import grid_path, heldout_path
from langcompo.evaluate.metrics import heldout_med, success_episodes
from langcompo.evaluate.policies import load_policies
from langcompo.pipeline import observable_demos
from langcompo.sim.dataset import load_dataset
from langcompo.sim.spec import load_task

RESULTS = Path(__file__).resolve().parent / "results"
VARIANTS: dict[str, tuple[str, dict]] = {
    "nfmp": ("nfmp", {}),
    "film_on_grid": ("cnn_film", {}),
    "nfmp_4000": ("nfmp", {"max_steps": 4000}),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="wall_avoidance")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--reuse-nfmp", type=Path, default=None, help="A trained nfmp model folder.")
    parser.add_argument("--out", type=Path, default=Path("runs/nfmp_grid"))
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    spec = load_task(args.task)
    grid = load_dataset(grid_path(args.task, Path("data")), task=args.task)
    heldout = load_dataset(heldout_path(args.task, 10, Path("data")), task=args.task)
    path = RESULTS / f"nfmp_grid_{args.task}.json"
    results = json.loads(path.read_text()) if path.is_file() else {}
    for name in args.variants:
        method, overrides = VARIANTS[name]
        folder = args.reuse_nfmp if name == "nfmp" and args.reuse_nfmp else args.out / name
        t0 = time.perf_counter()
        if not (folder / "config.json").is_file():
            data, _ = observable_demos(grid)
            train_baseline(method, data.stack("image"), data.stack("tcp_pos"), data.stack("tcp_quat"),
                           data.stack("gripper"), config_class(method)().with_overrides(overrides),
                           out_dir=folder, seed=0)
        policy = load_policies(method, folder, ("rgb",))["rgb"]
        success = success_episodes(policy, spec, list(range(100, 100 + args.episodes)))
        episodes = success["episodes"]
        results[name] = {
            "method": method, "overrides": overrides, "model": str(folder),
            "train_metrics": json.loads((folder / "metrics.json").read_text()),
            "train_med_cm": heldout_med(policy, spec, grid)["mean"],
            "heldout_med_cm": heldout_med(policy, spec, heldout),
            "success": success["rate"],
            "wall_touched": sum(e.get("wall_touched", False) for e in episodes),
            "reached": sum(e.get("reached", False) for e in episodes),
            "seconds": time.perf_counter() - t0,
        }
        r = results[name]
        print(f"{name}: train MED {r['train_med_cm']:.2f} cm, held-out MED {r['heldout_med_cm']['mean']:.2f}"
              f" cm, success {r['success']:.2f} (wall touched {r['wall_touched']}, reached {r['reached']})")
        path.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
