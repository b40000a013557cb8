"""CNN-CNMP: Conditional Neural Movement Primitives (Seker et al. 2019) conditioned on a CNN feature.

An encoder MLP maps each context observation (t_j, y_j, image feature) to a representation; their
mean is r. A decoder MLP maps (r, image feature, t) to mu(t), sigma(t) = softplus(.) + floor and is
trained by the Gaussian NLL at random target steps. Each training context holds the start state
(t = 0) plus 0..max_context - 1 random further observations of the same demonstration; at
generation the context is the start state alone (the training demonstrations' mean start, i.e.
the home pose), so the trajectory is determined by the image. Time enters both MLPs through the
motion model's Fourier features [t, sin(pi k t), cos(pi k t)], k = 1..F, so CNMP sees time as the
FiLM generator does. With the original raw scalar t (``num_frequencies=0``) the decoder all but
ignores t: its mean trajectory is nearly constant in time, worse than the mean demonstration.
"""

from __future__ import annotations

import numpy as np
import torch
from torch.nn import functional as F

from langcompo.evaluate.baselines.base import BaselineNet, beta_nll, mlp
from langcompo.evaluate.baselines.config import CNMPConfig
from langcompo.evaluate.baselines.encoders import ConvEncoder, cnn_input, random_shift
from langcompo.motion.modeling import STATE_DIM, fourier_features


def _gather(y: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """States y [B, T, D] at steps idx [B, n] -> [B, n, D]."""
    return torch.gather(y, 1, idx[..., None].expand(-1, -1, y.shape[-1]))


class CNMPNet(BaselineNet):
    """Image [B, 3, S, S] + context {(t_j, y_j)} -> mu, sigma at query times."""

    def __init__(self, config: CNMPConfig, num_steps: int) -> None:
        super().__init__(num_steps)
        self.config = config
        F_dim = config.encoder.feature_dim
        self.encoder = ConvEncoder(config.encoder)
        t_dim = 1 + 2 * config.num_frequencies
        self.context_net = mlp(t_dim + STATE_DIM + F_dim, config.hidden, config.num_layers, config.rep_dim)
        self.decoder = mlp(config.rep_dim + F_dim + t_dim, config.hidden, config.num_layers, 2 * STATE_DIM)
        self.register_buffer("home", torch.zeros(STATE_DIM))  # normalised mean start state
        self.register_buffer("time_features", fourier_features(self.t, config.num_frequencies))  # [T, t_dim]

    def set_statistics(self, states: np.ndarray, quat0: np.ndarray, std_floor: float) -> None:
        super().set_statistics(states, quat0, std_floor)
        start = torch.as_tensor(states[:, 0].mean(0), dtype=torch.float32)
        self.home.copy_(self.normalize_state(start))

    def prepare(self, images: np.ndarray) -> torch.Tensor:
        return cnn_input(images, self.config.encoder.image_size)

    def augment(self, x: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        return random_shift(x, self.config.encoder.shift, generator)

    def decode(
        self, feature: torch.Tensor, ctx_idx: torch.Tensor, y_ctx: torch.Tensor, query_idx: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """feature [B, F], context steps [B, C] and states y [B, C, D], query steps [B, Q] -> mu, sigma [B,
        Q, D]."""
        C, Q = ctx_idx.shape[1], query_idx.shape[1]
        # [B, C, t_dim + D + F]
        ctx = torch.cat([self.time_features[ctx_idx], y_ctx, feature[:, None].expand(-1, C, -1)], dim=-1)
        r = self.context_net(ctx).mean(dim=1)  # [B, rep]
        query = torch.cat([r[:, None].expand(-1, Q, -1), feature[:, None].expand(-1, Q, -1),
                           self.time_features[query_idx]], dim=-1)
        out = self.decoder(query)  # [B, Q, 2D]
        return out[..., :STATE_DIM], F.softplus(out[..., STATE_DIM:]) + self.config.sigma_floor

    def loss(self, x: torch.Tensor, y: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        B, T = y.shape[:2]
        feature = self.encoder(x)  # [B, F]
        extra = int(torch.randint(0, min(self.config.max_context, T), (1,), generator=generator))
        # [B, extra], steps >= 1
        others = torch.rand(B, T - 1, generator=generator).argsort(dim=1)[:, :extra] + 1
        # [B, 1 + extra], start first
        ctx_idx = torch.cat([torch.zeros(B, 1, dtype=torch.long), others], dim=1)
        tgt_idx = torch.rand(B, T, generator=generator).argsort(dim=1)[:, : self.config.num_targets]  # [B, Q]
        mu, sigma = self.decode(feature, ctx_idx, _gather(y, ctx_idx), tgt_idx)
        return beta_nll(_gather(y, tgt_idx), mu, sigma, self.config.nll_beta)

    def predict(self, x: torch.Tensor, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        B = x.shape[0]
        feature = self.encoder(x)
        start = torch.zeros(B, 1, dtype=torch.long)  # the context: step 0 at the home pose
        every = torch.arange(self.num_steps).expand(B, -1)  # [B, T]
        return self.decode(feature, start, self.home.expand(B, 1, STATE_DIM), every)
