"""CNN-FiLM: a CNN image feature FiLM-conditions the proposed trajectory generator (Sec. V-A).

The generator is the motion model's :class:`~langcompo.motion.modeling.TemporalMoE` in its
"w/o gating" form (``MotionConfig(gating=False)``) with one object whose "latent" is the image
feature, so the comparison with the proposed method is about the representation only. The
feature is already layer-normalised by the encoder, so the module's latent statistics stay the
identity (mean 0, std 1); the state is normalised by :class:`BaselineNet`, so the module's own
state statistics stay the identity too. Trained end-to-end with the Gaussian NLL of Eq. (7).

This network is already a neural field over time FiLM-conditioned on a scene encoding, which is
what the paper's NFMP (Grid) baseline is (NFMP with FiLM in place of its hypernetwork): ``nfmp``
is :class:`CNNFiLMNet` with an :class:`~langcompo.evaluate.baselines.config.NFMPConfig`, i.e.
without the Fourier features of t, trained on the grid of task parameters.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from langcompo.evaluate.baselines.base import BaselineNet, beta_nll
from langcompo.evaluate.baselines.config import CNNFiLMConfig
from langcompo.evaluate.baselines.encoders import ConvEncoder, cnn_input, random_shift
from langcompo.motion.configuration import MotionConfig
from langcompo.motion.modeling import TemporalMoE


class FiLMGenerator(nn.Module):
    """A global feature [B, F] -> normalised mu, sigma [B, T, D] through the FiLM-modulated generator."""

    def __init__(self, motion: MotionConfig, feature_dim: int, num_steps: int) -> None:
        super().__init__()
        self.moe = TemporalMoE(motion, num_objects=1, latent_dim=feature_dim, num_steps=num_steps)

    def reset_parameters(self, generator: torch.Generator) -> None:
        self.moe.reset_parameters(generator)

    def forward(self, feature: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mu, sigma, _ = self.moe(feature[:, None, :])  # the feature is the one "object latent"
        return mu, sigma


class CNNFiLMNet(BaselineNet):
    """Image [B, 3, S, S] -> ConvEncoder -> FiLMGenerator."""

    def __init__(self, config: CNNFiLMConfig, num_steps: int) -> None:
        super().__init__(num_steps)
        self.config = config
        self.encoder = ConvEncoder(config.encoder)
        self.generator = FiLMGenerator(config.motion, config.encoder.feature_dim, num_steps)

    def reset_parameters(self, generator: torch.Generator) -> None:
        super().reset_parameters(generator)
        self.generator.reset_parameters(generator)

    def prepare(self, images: np.ndarray) -> torch.Tensor:
        return cnn_input(images, self.config.encoder.image_size)

    def augment(self, x: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        return random_shift(x, self.config.encoder.shift, generator)

    def loss(self, x: torch.Tensor, y: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        mu, sigma = self.predict(x, generator)
        return beta_nll(y, mu, sigma, self.config.nll_beta)

    def predict(self, x: torch.Tensor, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        return self.generator(self.encoder(x))
