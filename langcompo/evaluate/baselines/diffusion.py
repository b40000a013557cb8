"""Diffusion Policy (Chi et al. 2023) generating the whole trajectory, conditioned on a CNN feature.

A 1-D temporal U-Net (Conv1d residual blocks with GroupNorm and Mish, halving / doubling the
length between levels, skip connections) denoises the normalised trajectory x [T, D]; every
residual block is FiLM-conditioned on [sinusoidal embedding of the diffusion step, image
feature]. As in the paper's footnote, normalised time t in [0, 1] is an extra input channel, so
every method predicts the same time-indexed quantity. The network predicts the clean trajectory
(``prediction_type='sample'``; Chi et al.'s noise prediction leaves the image unused here, see the config);
training uses diffusers' ``DDPMScheduler`` and generation ``DDIMScheduler`` built from the same
config, without clipping (the states are z-scored, not scaled to [-1, 1]). A trajectory
distribution is read off ``num_samples`` samples: mu their mean, sigma their spread.
"""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import torch
from diffusers import DDIMScheduler, DDPMScheduler
from torch import nn
from torch.nn import functional as F

from langcompo.evaluate.baselines.base import BaselineNet
from langcompo.evaluate.baselines.config import DiffusionConfig
from langcompo.evaluate.baselines.encoders import ConvEncoder, cnn_input, random_shift
from langcompo.motion.modeling import STATE_DIM


def step_embedding(steps: torch.Tensor, dim: int) -> torch.Tensor:
    """Sinusoidal embedding of diffusion steps [B] -> [B, dim] (transformer positional form)."""
    half = dim // 2
    # [half]
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float32) / max(half - 1, 1))
    angles = steps.float()[:, None] * freqs[None]  # [B, half]
    return torch.cat([torch.sin(angles), torch.cos(angles)], dim=-1)


class ResBlock1D(nn.Module):
    """Two Conv1d-GroupNorm-Mish layers with a FiLM (scale, shift) from ``cond`` between them, residual."""

    def __init__(self, c_in: int, c_out: int, cond_dim: int, kernel_size: int, groups: int) -> None:
        super().__init__()
        pad = kernel_size // 2
        g = math.gcd(groups, c_out)
        self.conv1 = nn.Sequential(nn.Conv1d(c_in, c_out, kernel_size, padding=pad),
                                   nn.GroupNorm(g, c_out), nn.Mish())
        self.conv2 = nn.Sequential(nn.Conv1d(c_out, c_out, kernel_size, padding=pad),
                                   nn.GroupNorm(g, c_out), nn.Mish())
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, 2 * c_out))
        self.skip = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        """x [B, C_in, L], cond [B, cond_dim] -> [B, C_out, L]."""
        scale, shift = self.film(cond)[..., None].chunk(2, dim=1)  # [B, C_out, 1] each
        h = (1.0 + scale) * self.conv1(x) + shift
        return self.conv2(h) + self.skip(x)


class TemporalUNet(nn.Module):
    """Conditional 1-D U-Net: x [B, C_in, L] (L a multiple of 2^(levels - 1)), cond -> [B, C_out, L]."""

    def __init__(self, c_in: int, c_out: int, channels: tuple[int, ...], cond_dim: int, kernel_size: int,
                 groups: int) -> None:
        super().__init__()
        block = partial(ResBlock1D, cond_dim=cond_dim, kernel_size=kernel_size, groups=groups)
        levels = len(channels)
        self.down = nn.ModuleList([block(c_in if i == 0 else channels[i - 1],
                                         c) for i, c in enumerate(channels)])
        self.downsample = nn.ModuleList([nn.Conv1d(c, c, 3, stride=2, padding=1) for c in channels[:-1]])
        self.mid = block(channels[-1], channels[-1])
        self.upsample = nn.ModuleList([nn.ConvTranspose1d(c, c, 4, stride=2,
                                                          padding=1) for c in channels[1:]])
        self.up = nn.ModuleList([block(channels[i + 1] + channels[i],
                                       channels[i]) for i in range(levels - 1)])
        self.out = nn.Conv1d(channels[0], c_out, 1)

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        skips = []
        h = x
        for i, block in enumerate(self.down):
            h = block(h, cond)
            if i < len(self.downsample):
                skips.append(h)  # [B, c_i, L / 2^i]
                h = self.downsample[i](h)
        h = self.mid(h, cond)
        for i in reversed(range(len(self.up))):
            h = self.up[i](torch.cat([self.upsample[i](h), skips[i]], dim=1), cond)  # [B, c_i, L / 2^i]
        return self.out(h)


class DiffusionNet(BaselineNet):
    """Image [B, 3, S, S] -> ConvEncoder feature; the U-Net denoises trajectories conditioned on it."""

    def __init__(self, config: DiffusionConfig, num_steps: int) -> None:
        super().__init__(num_steps)
        self.config = config
        d = config.step_embed_dim
        self.encoder = ConvEncoder(config.encoder)
        self.step_mlp = nn.Sequential(nn.Linear(d, 4 * d), nn.Mish(), nn.Linear(4 * d, d))
        self.unet = TemporalUNet(
            STATE_DIM + 1, STATE_DIM, config.unet_channels, d + config.encoder.feature_dim,
            config.kernel_size, config.groups
        )
        self.train_scheduler = DDPMScheduler(
            num_train_timesteps=config.num_train_timesteps,
            beta_schedule=config.beta_schedule,
            clip_sample=False,
            prediction_type=config.prediction_type,
        )
        self.sample_scheduler = DDIMScheduler.from_config(self.train_scheduler.config)
        self.multiple = 2 ** (len(config.unet_channels) - 1)

    def prepare(self, images: np.ndarray) -> torch.Tensor:
        return cnn_input(images, self.config.encoder.image_size)

    def augment(self, x: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        return random_shift(x, self.config.encoder.shift, generator)

    def denoise(self, x: torch.Tensor, steps: torch.Tensor, feature: torch.Tensor) -> torch.Tensor:
        """Predicted noise for noisy trajectories x [B, T, D] at diffusion steps [B] -> [B, T, D]."""
        B, T, _ = x.shape
        cond = torch.cat([self.step_mlp(step_embedding(steps, self.config.step_embed_dim)), feature], dim=-1)
        h = torch.cat([x.transpose(1, 2), self.t.expand(B, 1, T)], dim=1)  # [B, D + 1, T], time as a channel
        pad = -T % self.multiple
        h = F.pad(h, (0, pad), mode="replicate")  # [B, D + 1, T + pad]
        return self.unet(h, cond)[..., :T].transpose(1, 2)

    def loss(self, x: torch.Tensor, y: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        feature = self.encoder(x)
        noise = torch.randn(y.shape, generator=generator)
        steps = torch.randint(0, self.config.num_train_timesteps, (y.shape[0],), generator=generator)
        noisy = self.train_scheduler.add_noise(y, noise, steps)
        target = noise if self.config.prediction_type == "epsilon" else y
        return F.mse_loss(self.denoise(noisy, steps, feature), target)

    def predict(self, x: torch.Tensor, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        B, S = x.shape[0], self.config.num_samples
        feature = self.encoder(x).repeat_interleave(S, dim=0)  # [B * S, F]
        sample = torch.randn((B * S, self.num_steps, STATE_DIM), generator=generator)
        scheduler = self.sample_scheduler
        scheduler.set_timesteps(self.config.num_inference_steps)
        for step in scheduler.timesteps:
            out = self.denoise(sample, step.expand(B * S), feature)  # noise or x_0, as the scheduler knows
            sample = scheduler.step(out, step, sample, generator=generator).prev_sample
        sample = sample.reshape(B, S, self.num_steps, STATE_DIM)
        return sample.mean(dim=1), sample.std(dim=1) + self.config.sigma_floor
