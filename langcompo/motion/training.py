"""Training the temporal MoE on the K x L relabeled latents (Sec. IV-C, IV-D).

Every candidate latent set z^(k, l) is paired with demonstration k's trajectory, so the K
demonstrations give K x L training sequences. A few demonstrations (all their candidates) are held
out; their NLL picks the best weights and stops training early (Sec. V-B). Latent dropout masks
whole objects before pooling during the warm-up (Sec. IV-D). The loss is the Gaussian NLL of
Eq. (7) plus a small entropy penalty on the gating weights (see ``MotionTrainConfig``).
"""

from __future__ import annotations

import copy
import math
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from pathlib import Path

import numpy as np
import torch

from langcompo.motion.configuration import MotionTrainConfig
from langcompo.motion.modeling import MotionModel, TemporalMoE, gaussian_nll, read_starts
from langcompo.motion.rotations import quat_normalize
from langcompo.motion.trajectory import encode_states, med_cm
from langcompo.progress import progress_bar
from langcompo.types import GRIPPER_CLOSED, GRIPPER_OPEN, Latents


def split_demos(num_demos: int, val_fraction: float, rng: np.random.Generator) -> tuple[np.ndarray,
                                                                                        np.ndarray]:
    """Random (train, val) demonstration indices; at least one of each when K >= 2 and val_fraction > 0."""
    order = rng.permutation(num_demos)
    n_val = 0 if val_fraction == 0 or num_demos < 2 else max(1, round(val_fraction * num_demos))
    return np.sort(order[n_val:]), np.sort(order[:n_val])


def _check_inputs(z: np.ndarray, tcp_pos: np.ndarray, tcp_quat: np.ndarray, gripper: np.ndarray) -> None:
    if z.ndim != 4:
        raise ValueError(f"latents.z must be [K, L, N, d_z], got {z.shape}")
    K, T = tcp_pos.shape[:2]
    expected = {"tcp_pos": (K, T, 3), "tcp_quat": (K, T, 4), "gripper": (K, T)}
    for name, arr in (("tcp_pos", tcp_pos), ("tcp_quat", tcp_quat), ("gripper", gripper)):
        if arr.shape != expected[name]:
            raise ValueError(f"{name} must be {list(expected[name])} (time-aligned), got {list(arr.shape)}")
    if z.shape[0] != K:
        raise ValueError(f"latents hold {z.shape[0]} demonstrations, trajectories {K}")


def gating_entropy(w: torch.Tensor) -> torch.Tensor:
    """Mean entropy -sum_i w_i(t) log w_i(t) of the gating weights w [B, T, N]."""
    return -(w * torch.log(w.clamp_min(1e-12))).sum(-1).mean()


def proximity_scores(tcp_pos: np.ndarray, object_pos: np.ndarray, scale: float) -> np.ndarray:
    """Relevance scores from where the gripper is: s_i(t) = -mean_k ||p_k(t) - o_k,i|| / scale.

    tcp_pos [K, T, 3] demonstrated TCP positions; object_pos [K, N, 3] the objects' initial
    positions; returns [T, N]. The object the gripper is nearest to at time t scores highest: the
    one it interacts with, a prior on "which object matters when" that the demonstrations give.
    """
    d = np.linalg.norm(tcp_pos[:, :, None, :] - object_pos[:, None, :, :], axis=-1)  # [K, T, N]
    return -d.mean(axis=0) / scale


def convex_mixes(
    latents: Latents, tcp_pos: np.ndarray, tcp_quat: np.ndarray, gripper: np.ndarray, count: int,
    concentration: float = 0.7, seed: int = 0,
) -> tuple[Latents, np.ndarray, np.ndarray, np.ndarray]:
    """The demonstrations followed by ``count`` convex mixes of them, latents and trajectories alike.

    Each mix draws weights w ~ Dirichlet(concentration) over the K demonstrations and takes
    sum_k w_k z^(k, l) for every candidate l, sum_k w_k p_k(t) for the TCP positions, the normalised
    weighted mean of the (sign-aligned) quaternions and the sign of the weighted gripper command.
    A mix is the demonstration of the mixed scene when the demonstrations are time-aligned and
    their waypoints are affine in the objects' positions (scripted demonstrations are, box_in_drawer's
    within its box range), and the scene model's latents vary along the
    segment between two scenes; it fills the space between very few demonstrations, where the
    network would otherwise interpolate as it likes. Inputs as :func:`train_motion_model` takes them.
    """
    z, errors = np.asarray(latents.z), np.asarray(latents.errors)
    w = np.random.default_rng([seed, 11]).dirichlet(np.full(len(z), concentration), size=count)  # [M, K]
    aligned = tcp_quat * np.sign(np.sum(tcp_quat * tcp_quat[:1], axis=-1, keepdims=True))  # one hemisphere
    quat = np.einsum("mk,ktc->mtc", w, aligned)
    grip = np.where(np.einsum("mk,kt->mt", w, gripper) >= 0, GRIPPER_OPEN, GRIPPER_CLOSED)
    mixed = Latents(np.concatenate([z, np.einsum("mk,klnd->mlnd", w, z)]).astype(np.float32),
                    np.concatenate([errors, w @ errors]).astype(np.float32))
    return (mixed, np.concatenate([tcp_pos, np.einsum("mk,ktc->mtc", w, tcp_pos)]),
            np.concatenate([tcp_quat, quat / np.linalg.norm(quat, axis=-1, keepdims=True)]),
            np.concatenate([gripper, grip]).astype(gripper.dtype))


def _sequence_nll(module: TemporalMoE, z: torch.Tensor, x: torch.Tensor) -> float:
    """NLL of normalised states x [B, T, D] under normalised latents z [B, N, d_z], no dropout."""
    with torch.no_grad():
        mu, sigma, _ = module(z)
        return float(gaussian_nll(x, mu, sigma))


def input_noise_scales(config: MotionTrainConfig, z_train: torch.Tensor) -> torch.Tensor | None:
    """Per object and state number the std [N, d_z] of the training noise on normalised states
    z_train [P, N, d_z]: ``input_noise`` times the number's spread over the pairs, on the numbers from
    ``noise_from`` on (0 elsewhere, and on numbers the model does not read); None without noise."""
    if config.input_noise == 0:
        return None
    _, num_objects, dim = z_train.shape
    where = torch.zeros(num_objects, dim)
    for i, start in enumerate(read_starts(config.noise_from, num_objects, "noise_from")):
        where[i, start:] = 1.0
    return config.input_noise * z_train.std(dim=0, unbiased=False) * where


def member_seed(seed: int, member: int) -> int:
    """The training seed of ensemble member ``member``: the run's own for member 0 (so one member
    trains exactly the single model), a SeedSequence draw of (seed, member) for the others."""
    return seed if member == 0 else int(np.random.SeedSequence([seed, member]).generate_state(1)[0])


def train_motion_model(
    latents: Latents,
    tcp_pos: np.ndarray,
    tcp_quat: np.ndarray,
    gripper: np.ndarray,
    config: MotionTrainConfig | None = None,
    out_dir: str | Path | None = None,
    seed: int = 0,
    initial_scores: np.ndarray | None = None,
    stop: threading.Event | None = None,
) -> MotionModel:
    """Fit the temporal MoE to demonstrations; optionally save the checkpoint folder to ``out_dir``.

    latents.z [K, L, N, d_z] relabeled candidates; tcp_pos [K, T, 3]; tcp_quat [K, T, 4] (w, x, y, z);
    gripper [K, T] (+1 open, -1 closed). The orientation reference q_0 is the first demonstration's
    first quaternion (the demonstrations share a home pose). ``initial_scores`` [T, N]: where the
    time-only relevance scores s_i(t) start (least-squares fit of their basis coefficients, e.g.
    :func:`proximity_scores`); None starts them at zero (equal weights). Deterministic for a ``seed``.
    With ``config.members`` > 1 every member trains so from :func:`member_seed` (its own validation
    split too), on its own thread, one per core: a member is the same as trained alone, and two
    trained in 33 s where one after the other took 58 s on this 2-core CPU (PickCube). The metrics then hold
    each member's under ``members``, the wall-clock ``train_seconds`` and the members' mean
    ``val_med_cm``. ``stop``: an event another thread sets to end the training at the next step
    (InterruptedError, nothing saved).
    """
    config = config or MotionTrainConfig()
    z_all = np.asarray(latents.z, dtype=np.float32)
    tcp_pos, tcp_quat, gripper = (np.asarray(a, dtype=np.float64) for a in (tcp_pos, tcp_quat, gripper))
    _check_inputs(z_all, tcp_pos, tcp_quat, gripper)
    errors = np.asarray(latents.errors)
    M = config.members
    stop = stop or threading.Event()
    threads, start = torch.get_num_threads(), time.perf_counter()
    try:
        with progress_bar("motion" if M == 1 else f"motion x{M}", M * config.max_steps) as advance:

            def member(m: int) -> MotionModel:
                return _train_member(z_all, errors, tcp_pos, tcp_quat, gripper, config, member_seed(seed, m),
                                     initial_scores, advance, stop)

            if M == 1:
                trained = [member(0)]
            else:  # one thread per core; each member is what it would be trained alone
                with ThreadPoolExecutor(max_workers=min(M, os.cpu_count() or 1)) as pool:
                    futures = [pool.submit(member, m) for m in range(M)]
                    try:  # until every member is done or one has failed
                        wait(futures, return_when=FIRST_EXCEPTION)
                    finally:  # after a member's error or an interrupt the others stop at their next step
                        stop.set()
                    trained = [f.result() for f in futures]  # raises the first error
    finally:
        torch.set_num_threads(threads)
    if any(m.metrics.get("stopped") for m in trained):
        raise InterruptedError("motion training was stopped before it finished")
    if M == 1:
        model = trained[0]
    else:
        member_metrics = [m.metrics for m in trained]
        metrics: dict = {"members": member_metrics,
                         "train_seconds": time.perf_counter() - start}
        if all("val_med_cm" in m for m in member_metrics):
            metrics["val_med_cm"] = float(np.mean([m["val_med_cm"] for m in member_metrics]))
        model = MotionModel([m.module for m in trained], metrics)
    if out_dir is not None:
        model.save(out_dir)
    return model


def _train_member(
    z_all: np.ndarray, errors: np.ndarray, tcp_pos: np.ndarray, tcp_quat: np.ndarray, gripper: np.ndarray,
    config: MotionTrainConfig, seed: int, initial_scores: np.ndarray | None,
    advance: Callable[..., None], stop: threading.Event,
) -> MotionModel:
    """One temporal MoE trained from ``seed`` (:func:`train_motion_model`'s inputs, checked): each
    step advances the progress bar, and training ends early once ``stop`` is set."""
    K, L, N, d_z = z_all.shape
    T = tcp_pos.shape[1]

    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(int(rng.integers(2**31)))
    train_idx, val_idx = split_demos(K, config.val_fraction, rng)

    quat0 = quat_normalize(tcp_quat[0, 0])
    states = encode_states(tcp_pos, tcp_quat, gripper, quat0).astype(np.float32)  # [K, T, D]
    module = TemporalMoE(config.model, N, d_z, T)
    module.reset_parameters(gen)
    module.set_statistics(states[train_idx].reshape(-1, states.shape[-1]),
                          z_all[train_idx].reshape(-1, N, d_z), quat0)
    if initial_scores is not None:
        module.init_scores(np.asarray(initial_scores, np.float64))

    def pairs(idx: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """All (demonstration, candidate) pairs of ``idx``: z [P, N, d_z], x [P, T, D], normalised."""
        z = torch.from_numpy(z_all[idx].reshape(-1, N, d_z))
        x = torch.from_numpy(np.repeat(states[idx], L, axis=0))
        return module.normalize_latents(z), module.normalize_state(x)

    z_train, x_train = pairs(train_idx)
    z_val, x_val = pairs(val_idx) if len(val_idx) else (None, None)
    noise = input_noise_scales(config, z_train)  # [N, d_z] or None
    initial_nll = _sequence_nll(module, z_train, x_train)

    optimizer = torch.optim.Adam(module.parameters(), lr=config.lr)
    schedule = torch.optim.lr_scheduler.LambdaLR(
        optimizer,
        lambda s: config.final_lr_ratio
        + (1 - config.final_lr_ratio) * 0.5 * (1 + math.cos(math.pi * s / config.max_steps)),
    )
    warmup_steps = int(config.dropout_warmup * config.max_steps)
    batch = min(config.batch_size, len(z_train))
    best = {"val_nll": math.inf, "step": 0, "state": copy.deepcopy(module.state_dict())}
    stale, step, history, info, stopped = 0, 0, [], {}, False
    torch.set_num_threads(config.num_threads)  # in this thread: OpenMP's setting is per thread
    start = time.perf_counter()
    module.train()
    for step in range(1, config.max_steps + 1):
        pick = torch.randperm(len(z_train), generator=gen)[:batch]
        keep = None
        if step <= warmup_steps and config.latent_dropout > 0 and N > 1:
            keep = torch.rand(batch, N, generator=gen) >= config.latent_dropout  # [B, N]
            rescue = torch.randint(N, (batch,), generator=gen)  # keep >= 1 object per sample
            keep[torch.arange(batch), rescue] |= ~keep.any(dim=1)
        z = z_train[pick]
        if noise is not None:
            z = z + noise * torch.randn(z.shape, generator=gen)
        mu, sigma, w = module(z, keep)
        loss = gaussian_nll(x_train[pick], mu, sigma)
        if config.gating_entropy > 0 and config.model.gating:
            loss = loss + config.gating_entropy * gating_entropy(w)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(module.parameters(), config.grad_clip)
        optimizer.step()
        schedule.step()
        if step % config.eval_every == 0 or step == config.max_steps:
            val_nll = _sequence_nll(module, z_val,
                                    x_val) if z_val is not None else float(loss.detach())
            history.append({"step": step, "train_nll": float(loss.detach()), "val_nll": val_nll})
            if step > warmup_steps:  # dropout changes the objective; compare only after it
                if val_nll < best["val_nll"]:
                    best = {"val_nll": val_nll, "step": step,
                            "state": copy.deepcopy(module.state_dict())}
                    stale = 0
                else:
                    stale += 1
            info = {"nll": float(loss.detach()), "val": val_nll}
        advance(1, **info)
        if stale >= config.patience:
            break
        if stop.is_set():  # another thread asked it to end: not a finished training
            stopped = True
            break
    seconds = time.perf_counter() - start
    if best["step"] > 0:
        module.load_state_dict(best["state"])
    module.eval()
    metrics = {
        "train_seconds": seconds,
        "steps": step,
        "best_step": best["step"],
        "initial_train_nll": initial_nll,
        "train_nll": _sequence_nll(module, z_train, x_train),
        "val_nll": best["val_nll"] if z_val is not None else None,
        "num_train_demos": len(train_idx),
        "val_demos": val_idx.tolist(),
        "history": history,
        **({"stopped": True} if stopped else {}),
    }
    model = MotionModel(module, metrics)
    if len(val_idx):
        best_candidate = np.argmin(errors[val_idx], axis=1)  # lowest reconstruction error
        pred = model.generate_batch(z_all[val_idx, best_candidate])[0]
        model.metrics["val_med_cm"] = float(np.mean([med_cm(p[:, :3],
                                                            tcp_pos[k]) for p, k in zip(pred, val_idx)]))
    return model
