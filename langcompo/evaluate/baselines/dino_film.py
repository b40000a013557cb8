"""DINO-FiLM: frozen pretrained DINO features FiLM-condition the proposed trajectory generator (Sec. V-A).

The backbone is loaded from ``config.dino_path`` (local files only) and never trained or saved:
the checkpoint stores the path and the load re-reads the weights from it. Each image's feature,
[CLS token, mean patch token], is computed once (training images are not augmented, the features
being frozen) and z-scored per dimension with the training images' statistics (buffers, as the
motion model normalises its latents): the differences between scenes are a small part of the
feature's scale (about 3 % per dimension for a random tiny DINOv2 on the test scenes, where a
LayerNorm head learned nothing). A small MLP maps it to the FiLM feature of the same generator as
CNN-FiLM.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from langcompo.evaluate.baselines.base import BaselineNet, beta_nll, mlp
from langcompo.evaluate.baselines.cnn_film import FiLMGenerator
from langcompo.evaluate.baselines.config import DINOFiLMConfig
from langcompo.evaluate.baselines.encoders import dino_dim, dino_features, load_dino


@dataclass(frozen=True)
class FrozenBackbone:
    """The DINO model held outside the trainable module, so it is neither trained nor saved."""

    model: nn.Module
    image_size: int
    batch: int

    @classmethod
    def load(cls, config: DINOFiLMConfig) -> FrozenBackbone:
        return cls(load_dino(config.dino_path), config.dino_image_size, config.dino_batch)

    @property
    def dim(self) -> int:
        return dino_dim(self.model)

    def __call__(self, images: np.ndarray) -> torch.Tensor:
        """uint8 [B, H, W, 3] -> features [B, 2 x hidden]."""
        return dino_features(self.model, images, self.image_size, self.batch)


class DINOFiLMNet(BaselineNet):
    """Images -> frozen DINO features (``prepare``) -> z-score, MLP, LayerNorm -> FiLMGenerator."""

    def __init__(self, config: DINOFiLMConfig, num_steps: int, backbone: FrozenBackbone) -> None:
        super().__init__(num_steps)
        self.config = config
        self.backbone = backbone
        self.head = nn.Sequential(mlp(backbone.dim, config.head_hidden, 1, config.feature_dim),
                                  nn.LayerNorm(config.feature_dim))
        self.register_buffer("feature_mean", torch.zeros(backbone.dim))
        self.register_buffer("feature_std", torch.ones(backbone.dim))
        self.generator = FiLMGenerator(config.motion, config.feature_dim, num_steps)

    def reset_parameters(self, generator: torch.Generator) -> None:
        super().reset_parameters(generator)
        self.generator.reset_parameters(generator)

    def prepare(self, images: np.ndarray) -> torch.Tensor:
        return self.backbone(images)

    def fit_inputs(self, x: torch.Tensor) -> None:
        """Per-dimension mean and std of the training images' DINO features x [K, dim]."""
        self.feature_mean.copy_(x.mean(0))
        self.feature_std.copy_(x.std(0, correction=0).clamp_min(self.config.std_floor))

    def loss(self, x: torch.Tensor, y: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        mu, sigma = self.predict(x, generator)
        return beta_nll(y, mu, sigma, self.config.nll_beta)

    def predict(self, x: torch.Tensor, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        return self.generator(self.head((x - self.feature_mean) / self.feature_std))
