"""Training any baseline end-to-end from (image, trajectory) demonstrations.

The states are the motion model's (:func:`~langcompo.motion.trajectory.encode_states` about
q_0 = the first demonstration's first quaternion), z-scored with the training statistics. Every
demonstration is trained on for ``max_steps`` Adam steps with a cosine learning-rate decay; the
method's own loss and augmentation come from its :class:`BaselineNet`. Deterministic for a seed:
weights, batches, augmentation and noise all come from one ``torch.Generator``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import torch

from langcompo.evaluate.baselines.base import torch_threads
from langcompo.evaluate.baselines.config import BaselineConfig
from langcompo.evaluate.baselines.policy import BaselinePolicy
from langcompo.evaluate.baselines.registry import baseline_config, build_net, config_class
from langcompo.motion.rotations import quat_normalize
from langcompo.motion.trajectory import encode_states
from langcompo.progress import progress_bar


def _check_inputs(images: np.ndarray, tcp_pos: np.ndarray, tcp_quat: np.ndarray, gripper: np.ndarray) -> None:
    if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
        raise ValueError(f"images must be uint8 [K, H, W, 3], got {images.dtype} {list(images.shape)}")
    K, T = tcp_pos.shape[:2]
    expected = {"tcp_pos": (K, T, 3), "tcp_quat": (K, T, 4), "gripper": (K, T)}
    for name, arr in (("tcp_pos", tcp_pos), ("tcp_quat", tcp_quat), ("gripper", gripper)):
        if arr.shape != expected[name]:
            raise ValueError(f"{name} must be {list(expected[name])} (time-aligned), got {list(arr.shape)}")
    if images.shape[0] != K:
        raise ValueError(f"{images.shape[0]} images for {K} demonstrations")
    if T < 2:
        raise ValueError(f"trajectories need at least 2 steps, got {T}")


def train_baseline(
    method: str,
    images: np.ndarray,
    tcp_pos: np.ndarray,
    tcp_quat: np.ndarray,
    gripper: np.ndarray,
    config: BaselineConfig | None = None,
    out_dir: str | Path | None = None,
    seed: int = 0,
) -> BaselinePolicy:
    """Fit baseline ``method`` to K demonstrations; optionally save the checkpoint folder to ``out_dir``.

    images uint8 [K, H, W, 3] (the task camera, RGB or colorized); tcp_pos [K, T, 3] metres;
    tcp_quat [K, T, 4] (w, x, y, z); gripper [K, T] (+1 open, -1 closed). ``config`` defaults to
    ``baseline_config(method)`` and must be exactly that method's config class (``TypeError`` otherwise).
    """
    config = config if config is not None else baseline_config(method)
    if type(config) is not config_class(method):  # nfmp's config derives cnn_film's: exact class
        raise TypeError(f"{method} needs a {config_class(method).__name__}, got {type(config).__name__}")
    images = np.asarray(images)
    tcp_pos, tcp_quat, gripper = (np.asarray(a, dtype=np.float64) for a in (tcp_pos, tcp_quat, gripper))
    _check_inputs(images, tcp_pos, tcp_quat, gripper)
    K, T = tcp_pos.shape[:2]
    quat0 = quat_normalize(tcp_quat[0, 0])
    states = encode_states(tcp_pos, tcp_quat, gripper, quat0).astype(np.float32)  # [K, T, D]

    generator = torch.Generator().manual_seed(seed)
    with torch_threads(config.num_threads):
        start = time.perf_counter()
        net = build_net(config, T)
        net.reset_parameters(generator)
        net.set_statistics(states, quat0, config.std_floor)
        inputs = net.prepare(images)  # [K, ...]: resized images, or frozen features
        net.fit_inputs(inputs)
        y_all = net.normalize_state(torch.from_numpy(states))  # [K, T, D]
        optimizer = torch.optim.Adam(net.parameters(), lr=config.lr)
        schedule = torch.optim.lr_scheduler.LambdaLR(
            optimizer,
            lambda s: config.final_lr_ratio
            + (1 - config.final_lr_ratio) * 0.5 * (1 + math.cos(math.pi * s / config.max_steps)),
        )
        batch = min(config.batch_size, K)
        losses = []
        net.train()
        with progress_bar(config.METHOD, config.max_steps) as advance:
            for _ in range(config.max_steps):
                pick = torch.randperm(K, generator=generator)[:batch]
                loss = net.loss(net.augment(inputs[pick], generator), y_all[pick], generator)
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(net.parameters(), config.grad_clip)
                optimizer.step()
                schedule.step()
                losses.append(float(loss.detach()))
                advance(1, loss=losses[-1])
        seconds = time.perf_counter() - start
    tail = losses[-max(1, len(losses) // 20) :]
    metrics = {
        "method": config.METHOD,
        "train_seconds": seconds,
        "steps": config.max_steps,
        "initial_loss": losses[0],
        "final_loss": float(np.mean(tail)),  # mean over the last 5 % of steps (one batch is noisy)
        "num_train_demos": K,
        "seed": seed,
    }
    policy = BaselinePolicy(net, metrics)
    if out_dir is not None:
        policy.save(out_dir)
    return policy
