"""What every baseline network implements, and the state normalisation they share.

A :class:`BaselineNet` maps images to a distribution over whole trajectories of the motion model's
state (D = 7: position, tangent-space axis-angle about q_0, gripper; see
:mod:`langcompo.motion.trajectory`). States are z-scored per dimension with the training
statistics, which live in buffers (and so in the checkpoint) together with q_0. The training loop
(:mod:`langcompo.evaluate.baselines.train`) and :class:`~langcompo.evaluate.baselines.BaselinePolicy`
only use this interface:

* ``prepare(images)``: uint8 images -> the network input (a resized image, or frozen features);
* ``fit_inputs(x)``: fit input statistics on the prepared training inputs (frozen features);
* ``augment(x, generator)``: training-time augmentation of that input;
* ``loss(x, y, generator)``: the method's training loss on normalised states y [B, T, D];
* ``predict(x, generator)``: normalised mu, sigma [B, T, D].
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import torch
from torch import nn

from langcompo.evaluate.baselines.encoders import init_uniform
from langcompo.motion.modeling import STATE_DIM, gaussian_nll, time_grid


def tiled_views(images: list[np.ndarray]) -> np.ndarray:
    """Every view of a scene as one image for the end-to-end baselines: uint8 [H, W_0 + ... , 3], the
    views side by side, each resized (area) to view 0's height H. One view is returned as it is.

    The baselines see what ours sees (each scene camera of the task), in the one image their
    encoders take."""
    if len(images) == 1:
        return images[0]
    import cv2

    h = images[0].shape[0]
    row = [im if im.shape[0] == h else
           cv2.resize(im, (round(im.shape[1] * h / im.shape[0]), h), interpolation=cv2.INTER_AREA)
           for im in images]
    return np.ascontiguousarray(np.concatenate(row, axis=1))


@contextmanager
def torch_threads(num_threads: int) -> Iterator[None]:
    """Run the block with ``num_threads`` torch CPU threads, restoring the previous count after.

    On a shared 2-core machine small-batch convolutions run several times slower on 2 contended
    threads than on 1 (as the latent search does: BENCHMARKS.md, "Generation latency").
    """
    previous = torch.get_num_threads()
    torch.set_num_threads(num_threads)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


class BaselineNet(nn.Module):
    """Base of the baseline networks: state statistics, time grid and the method interface."""

    def __init__(self, num_steps: int) -> None:
        super().__init__()
        self.num_steps = num_steps
        self.register_buffer("t", time_grid(num_steps))  # [T]
        self.register_buffer("state_mean", torch.zeros(STATE_DIM))
        self.register_buffer("state_std", torch.ones(STATE_DIM))
        self.register_buffer("quat0", torch.tensor([1.0, 0.0, 0.0, 0.0]))

    def reset_parameters(self, generator: torch.Generator) -> None:
        """Initialise every weight from ``generator`` (subclasses extend this)."""
        init_uniform(self, generator)

    def set_statistics(self, states: np.ndarray, quat0: np.ndarray, std_floor: float) -> None:
        """Fit the z-score statistics to the training states [K, T, D]; store q_0 [4]."""
        flat = states.reshape(-1, STATE_DIM)
        self.state_mean.copy_(torch.as_tensor(flat.mean(0), dtype=torch.float32))
        self.state_std.copy_(torch.as_tensor(np.maximum(flat.std(0), std_floor), dtype=torch.float32))
        self.quat0.copy_(torch.as_tensor(quat0, dtype=torch.float32))

    def normalize_state(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.state_mean) / self.state_std  # [..., D]

    def denormalize(self, mu: torch.Tensor, sigma: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return mu * self.state_std + self.state_mean, sigma * self.state_std

    def prepare(self, images: np.ndarray) -> torch.Tensor:
        """uint8 images [B, H, W, 3] -> the network input for :meth:`loss` / :meth:`predict`."""
        raise NotImplementedError

    def fit_inputs(self, x: torch.Tensor) -> None:
        """Fit statistics of the prepared training inputs x [K, ...] (default: nothing to fit)."""

    def augment(self, x: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """Training-time augmentation of a batch of prepared inputs (default: none)."""
        return x

    def loss(self, x: torch.Tensor, y: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """Scalar training loss for inputs x [B, ...] and normalised states y [B, T, D]."""
        raise NotImplementedError

    def predict(self, x: torch.Tensor, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """Normalised mu, sigma [B, T, D] (sigma > 0) for inputs x [B, ...]."""
        raise NotImplementedError


def mlp(in_dim: int, hidden: int, num_layers: int, out_dim: int) -> nn.Sequential:
    """``num_layers`` hidden SiLU layers of width ``hidden``, then a linear output layer."""
    layers: list[nn.Module] = []
    for i in range(num_layers):
        layers += [nn.Linear(in_dim if i == 0 else hidden, hidden), nn.SiLU()]
    layers.append(nn.Linear(hidden if num_layers else in_dim, out_dim))
    return nn.Sequential(*layers)


def beta_nll(x: torch.Tensor, mu: torch.Tensor, sigma: torch.Tensor, beta: float) -> torch.Tensor:
    """beta-NLL (Seitzer et al. 2022): the Gaussian NLL of Eq. (7), each term weighted by sigma^(2 beta).

    The weight is not differentiated, so the minimisers are those of the plain NLL; beta = 0 is the
    plain NLL. Trained end-to-end from images, the plain NLL often settles on ignoring the image
    and explaining the image-dependent part by a large sigma (the 1 / sigma^2 factor then starves
    the mean's gradient); beta = 0.5 keeps the mean's gradient, and the image is used.
    """
    if beta == 0:
        return gaussian_nll(x, mu, sigma)
    nll = 0.5 * ((x - mu) / sigma) ** 2 + torch.log(sigma) + 0.5 * math.log(2 * math.pi)  # [..., D]
    return (nll * sigma.detach() ** (2 * beta)).mean()
