"""Where NFMP (Grid) on Wall Avoidance loses to the paper's: the time encoding, the training budget.

    .venv/bin/python -m bench.nfmp_grid [--variants nfmp_1500 film_on_grid nfmp] [--reuse MODEL]

Trains each variant on the task's grid pool (``data/<task>_grid_s0.h5``, training seed 0) and
measures it as a sweep job does (MED on the 10 unseen held-out demonstrations, success on the 20
unseen scenes of seeds 100-119), plus the MED on its own 81 training demonstrations (how well it
fits the grid) and the episodes' wall touches and goal reaches. Variants:

- ``nfmp_1500``: NFMP (Grid) at CNN-FiLM's 1500 training steps;
- ``film_on_grid``: CNN-FiLM's config (t with 12 Fourier frequencies, 1500 steps) on the same grid;
- ``nfmp``: the shipped NFMP (Grid) config (raw t, 4000 steps); ``--reuse`` takes the model of a
  sweep job instead of training it again.

``--uniform N`` only adds, for the variants trained before, the MED on N demonstrations of the
*training* instances at uniform positions (seed 1; ``data/<task>_train<N>_uniform_s1.h5``): off the
grid's levels, but the grid's walls and goal, which separates interpolation from unseen instances.

Writes bench/results/nfmp_grid_<task>.json (merged with an earlier run's variants).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from langcompo.evaluate.baselines import train_baseline
from langcompo.evaluate.baselines.registry import config_class
from langcompo.evaluate.data import HELDOUT_SEED, ensure_dataset, grid_path, heldout_path
from langcompo.evaluate.metrics import heldout_med, success_episodes
from langcompo.evaluate.policies import load_policies
from langcompo.pipeline import observable_demos
from langcompo.sim.dataset import load_dataset
from langcompo.sim.spec import load_task

RESULTS = Path(__file__).resolve().parent / "results"
VARIANTS: dict[str, tuple[str, dict]] = {
    "nfmp_1500": ("nfmp", {"max_steps": 1500}),
    "film_on_grid": ("cnn_film", {}),
    "nfmp": ("nfmp", {}),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="wall_avoidance")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--reuse", type=Path, default=None, help="A trained nfmp model (shipped config).")
    parser.add_argument("--out", type=Path, default=Path("runs/nfmp_grid"))
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--uniform", type=int, default=0, help="Only: MED on N uniform training scenes.")
    args = parser.parse_args()
    spec = load_task(args.task)
    if args.uniform:
        uniform_med(args.task, args.uniform)
        return
    grid = load_dataset(grid_path(args.task, Path("data")), task=args.task)
    heldout = load_dataset(heldout_path(args.task, 10, Path("data")), task=args.task)
    path = RESULTS / f"nfmp_grid_{args.task}.json"
    results = json.loads(path.read_text()) if path.is_file() else {}
    for name in args.variants:
        method, overrides = VARIANTS[name]
        folder = args.reuse if name == "nfmp" and args.reuse else args.out / name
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


def uniform_med(task: str, n: int) -> None:
    """Add each earlier variant's MED on ``n`` uniform training-instance demonstrations."""
    spec = load_task(task)
    held = ensure_dataset(Path("data") / f"{task}_train{n}_uniform_s{HELDOUT_SEED}.h5", task, n, "train",
                          HELDOUT_SEED, uniform=True)
    data = load_dataset(held, task=task)
    path = RESULTS / f"nfmp_grid_{task}.json"
    results = json.loads(path.read_text())
    for name, r in results.items():
        policy = load_policies(r["method"], Path(r["model"]), ("rgb",))["rgb"]
        r["uniform_train_instances_med_cm"] = heldout_med(policy, spec, data)
        med = r["uniform_train_instances_med_cm"]["mean"]
        print(f"{name}: MED {med:.2f} cm on {n} uniform training-instance scenes")
    path.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
