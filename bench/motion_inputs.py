"""What should the motion model read of an anchored run's object states [z_i, a_i]?

    .venv/bin/python -m bench.motion_inputs --run RUN --data TRAIN.h5 --heldout HELDOUT.h5 \\
        [--variants whole 8 8,0 noise2] [--motion-seeds 0 1] [--motion '{"val_fraction": 0.0}']

Keeps the run's scene model and relabeled latents and retrains only its motion model (about 25 s
each on this CPU) for every variant and motion seed:

- ``whole``: the whole states (``motion.model.read_from`` empty, the paper's reading);
- ``R`` or ``R0,R1,...``: ``read_from`` = (R,) or per slot; R = d_z reads the anchors a_i alone
  (the box centres of the objects' masks), 0 the whole state;
- ``mixM``: the whole states, with M convex mixes of the demonstrations added (as the 3-D runs'
  ``mix_demos``, :func:`~langcompo.motion.convex_mixes`);
- ``noiseK``: the whole states, with three extra copies of every candidate whose z_i carry Gaussian
  noise of K times each latent number's spread over the demonstrations (a regulariser that keeps
  z_i in the motion model's input but lets it trust a_i more);
- ``depth``: the run's own reading, with each object's extent (a run with ``anchor_extent``, one
  view) replaced by its true depth along the scene camera's axis, from the recorded object
  positions (m): an oracle, what a depth image could at best add to the image-space anchors.

``--motion``: a partial MotionTrainConfig (JSON) over the run's own, for every variant.
``--ensemble``: also a row per variant for its motion seeds' models together (an ensemble: the mean
of their trajectories).

Each model is scored on its own training trajectories and on held-out demonstrations, whose states
the run's search finds once on their images (oracle masks, as ``langcompo execute`` plans): the
error of the trajectory's end, of the TCP at the grasp (the first step the demonstrated gripper
closes) and of the TCP's orientation there (degrees). Writes
``bench/results/motion_inputs_<task>_<run name>.json``. A variant's success is measured by training
with it (``--config``, or the task's ``training:``) and ``langcompo execute``.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from bench.heldout_search import run_label
from bench.latent_position import heldout_generations
from langcompo.errors import LangcompoError
from langcompo.motion import MotionModel, convex_mixes, train_motion_model
from langcompo.motion.rotations import quat_angle, tangent_to_quats
from langcompo.pipeline import Run, torch_threads
from langcompo.sim.dataset import Dataset, load_dataset
from langcompo.types import Latents

RESULTS = Path(__file__).parent / "results"
NOISE_COPIES = 3


def closing_step(gripper: np.ndarray) -> int:
    """The first step whose gripper command is closed (< 0), else the last step; gripper [T]."""
    closed = np.flatnonzero(gripper < 0)
    return int(closed[0]) if closed.size else len(gripper) - 1


def scores(models: list[MotionModel], states: np.ndarray, data: Dataset) -> dict:
    """End, grasp position (cm) and grasp orientation (degrees) errors of states [K, N, d] against
    the K demonstrations of ``data``; also the ends' mean signed offset (x, y, z; cm), which a model
    biased along the camera's ray shows where the mean error does not. Several models (trained on
    the same data, so with the same reference quaternion) are scored by their mean trajectory."""
    with torch_threads():
        mu = np.mean([m.generate_batch(states)[0] for m in models], axis=0)  # [K, T, D]
    quat0 = models[0].module.quat0.numpy().astype(np.float64)
    end, offset, grasp, turn = [], [], [], []
    for k, demo in enumerate(data.demos):
        s = closing_step(demo.gripper)
        offset.append(mu[k, -1, :3] - demo.tcp_pos[-1])
        end.append(np.linalg.norm(offset[-1]))
        grasp.append(np.linalg.norm(mu[k, s, :3] - demo.tcp_pos[s]))
        turn.append(np.degrees(quat_angle(tangent_to_quats(mu[k, s, 3:6].astype(np.float64), quat0),
                                          demo.tcp_quat[s])))
    return {"end_cm": round(100 * float(np.mean(end)), 2),
            "end_bias_cm": (100 * np.mean(offset, axis=0)).round(2).tolist(),
            "grasp_cm": round(100 * float(np.mean(grasp)), 2),
            "grasp_turn_deg": round(float(np.mean(turn)), 1)}


def variant_inputs(name: str, latents: Latents, latent_dim: int,
                   seed: int) -> tuple[tuple[int, ...], Latents]:
    """A variant's ``read_from`` and the training latents it sees (noise copies added for noiseK)."""
    if name in ("whole",) or name.startswith("mix"):
        return (), latents
    if name.startswith("noise"):
        scale = float(name[len("noise"):])
        z = np.asarray(latents.z)  # [K, L, N, d]
        spread = z[:, 0, :, :latent_dim].std(axis=0)  # [N, d_z]
        rng = np.random.default_rng([seed, 17])
        copies = [z]
        for _ in range(NOISE_COPIES):
            noisy = z.copy()
            noisy[..., :latent_dim] += scale * spread * rng.standard_normal(noisy[..., :latent_dim].shape)
            copies.append(noisy)
        return (), Latents(np.concatenate(copies, axis=1).astype(np.float32),
                           np.tile(np.asarray(latents.errors), (1, NOISE_COPIES + 1)).astype(np.float32))
    return tuple(int(r) for r in name.split(",")), latents


def true_depth(run: Run, data: Dataset) -> np.ndarray:
    """[K, N] each slot object's centre depth along the scene camera's axis (m), from ``object_pos``."""
    eye, target = np.asarray(run.spec.camera.eye), np.asarray(run.spec.camera.target)
    axis = (target - eye) / np.linalg.norm(target - eye)
    return np.stack([(d.object_pos - eye) @ axis for d in data.demos])


def with_true_depth(run: Run, states: np.ndarray, data: Dataset) -> np.ndarray:
    """States [K, ..., N, d] with the extent number replaced by :func:`true_depth` (``depth`` variant)."""
    config = run.scene.config
    if not config.anchor_extent or config.num_views != 1:
        raise LangcompoError("the depth variant replaces the extent of a single-view run with anchor_extent")
    out = np.array(states, copy=True)
    depth = true_depth(run, data)  # [K, N]
    out[..., config.latent_dim + config.coord_dim] = depth.reshape(depth.shape[0], *[1] * (out.ndim - 3),
                                                                   depth.shape[1])
    return out


def heldout_states(run: Run, held: Dataset) -> np.ndarray:
    """The run's best searched state per held-out demonstration, [K, N, d] (oracle masks)."""
    return np.stack([r.latents[0] for r in heldout_generations(run, held)])


def measure(run: Run, train_file: Path, heldout_file: Path, variants: list[str], seeds: list[int],
            overrides: dict | None = None, ensemble: bool = False) -> dict:
    if not run.scene.config.anchored:
        raise LangcompoError(f"{run.folder} is not an anchored run: its states hold no anchors to read")
    train = load_dataset(train_file, task=run.task)
    train = train.select(list(range(len(run.latents.z))))  # a sweep job trains on the first K of its pool
    held = load_dataset(heldout_file, task=run.task)
    held_z = heldout_states(run, held)
    train_z = np.asarray(run.latents.z)[:, 0]  # [K, N, d], each demonstration's best candidate
    rows = []
    for name in variants:
        models = []
        scored = (train_z, held_z)
        if name == "depth":
            scored = (with_true_depth(run, train_z, train), with_true_depth(run, held_z, held))
        for seed in seeds:
            if name == "depth":
                read_from = run.config.motion.model.read_from
                latents = Latents(with_true_depth(run, run.latents.z, train), run.latents.errors)
            else:
                read_from, latents = variant_inputs(name, run.latents, run.scene.config.latent_dim, seed)
            motion = run.config.motion.with_overrides(overrides or {})
            config = replace(motion, model=replace(motion.model, read_from=read_from))
            start = time.perf_counter()
            demos = (latents, train.stack("tcp_pos"), train.stack("tcp_quat"), train.stack("gripper"))
            if name.startswith("mix"):
                demos = convex_mixes(*demos, count=int(name[len("mix"):]), seed=run.config.seed)
            with torch_threads():
                model = train_motion_model(*demos, config, seed=seed)
            seconds = round(time.perf_counter() - start, 1)
            models.append(model)
            rows.append({"variant": name, "motion_seed": seed, "train_s": seconds,
                         "training": scores([model], scored[0], train),
                         "heldout": scores([model], scored[1], held)})
            print(json.dumps(rows[-1]), flush=True)
        if ensemble and len(models) > 1:  # the mean trajectory of the variant's motion seeds
            rows.append({"variant": name, "motion_seed": f"mean of {seeds}",
                         "training": scores(models, scored[0], train),
                         "heldout": scores(models, scored[1], held)})
            print(json.dumps(rows[-1]), flush=True)
    return {"run": str(run.folder), "task": run.task, "data": str(train_file), "heldout": str(heldout_file),
            "heldout_demos": len(held.demos), "motion": overrides or {}, "rows": rows}


def flat_fields(overrides: dict, prefix: str = "") -> dict:
    """A nested partial config as dotted field names: {"model": {"read_to": [15, 10]}} ->
    {"model.read_to": [15, 10]}."""
    flat: dict = {}
    for key, value in overrides.items():
        if isinstance(value, dict):
            flat.update(flat_fields(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True, help="An anchored 2-D run folder.")
    parser.add_argument("--data", type=Path, required=True, help="The dataset the run was trained on.")
    parser.add_argument("--heldout", type=Path, required=True, help="Held-out demonstrations of the task.")
    parser.add_argument("--variants", nargs="+", default=["whole", "8"])
    parser.add_argument("--motion-seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--motion", type=json.loads, default={}, help="Partial MotionTrainConfig, JSON.")
    parser.add_argument("--ensemble", action="store_true",
                        help="Also score each variant's motion seeds together, by their mean trajectory.")
    args = parser.parse_args()
    try:
        result = measure(Run.load(args.run), args.data, args.heldout, args.variants, args.motion_seeds,
                         args.motion, args.ensemble)
    except LangcompoError as exc:  # a missing or unanchored run, a dataset of another task: one line
        raise SystemExit(f"error: {exc}") from None
    RESULTS.mkdir(exist_ok=True)
    # other training, other file; lists as 11,11 and nested fields as model.read_to (a name without
    # spaces or brackets)
    changed = "".join(f"_{k}={','.join(map(str, v)) if isinstance(v, list) else v}"
                      for k, v in sorted(flat_fields(args.motion).items()))
    out = RESULTS / f"motion_inputs_{result['task']}_{run_label(args.run)}{changed}.json"
    out.write_text(json.dumps(result, indent=1))
    print(f"-> {out}")


if __name__ == "__main__":
    main()
