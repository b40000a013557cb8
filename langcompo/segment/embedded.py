"""The ``embedded`` backend: a small text-conditioned U-Net, fully offline.

A prompt is embedded by the frozen sentence encoder (:mod:`text_encoder`); the embedding produces
FiLM parameters (Perez et al., the same mechanism as the paper's Sec. IV-E, Eq. (7)-(8): per layer
a scale ``gamma`` and shift ``beta``) that modulate every decoder block of a U-Net over the image.
The encoder half sees only the image, so it runs once per image and the decoder runs once per
prompt: P prompts cost one encoder pass plus a decoder batch of P.

The output is one logit map per prompt; a prompt is *found* when at least ``min_area`` of the
image is above ``threshold`` (an absent object gives an empty mask, which the caller reports).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from langcompo.config import Config, check
from langcompo.io import load_checkpoint, save_checkpoint
from langcompo.segment.base import SegmentationResult, check_image
from langcompo.segment.text_encoder import EMBED_DIM, ENCODER_SHA256, SentenceEncoder, shared_encoder

CHECKPOINT_KIND = "segmenter-embedded"


@dataclass
class EmbeddedConfig(Config):
    """Network shape and decision rule of the embedded segmenter."""

    input_size: int = 128  # images are resized to this square before the network
    widths: tuple[int, ...] = (16, 32, 64, 96)  # channels per U-Net level (the last is the bottleneck)
    film_hidden: int = 128  # hidden width of the prompt -> FiLM MLP
    threshold: float = 0.5  # probability above which a pixel is in the mask
    min_area: float = 0.0015  # fraction of the image a mask needs to count as found

    def validate(self) -> None:
        check(self.input_size % (2 ** (len(self.widths) - 1)) == 0, "input_size must divide by 2^(levels-1)")
        check(len(self.widths) >= 2 and all(w % 8 == 0 for w in self.widths), "widths: >= 2 levels, each /8")
        check(self.film_hidden > 0, "film_hidden must be > 0")
        check(0.0 < self.threshold < 1.0, "threshold must be in (0, 1)")
        check(0.0 <= self.min_area < 0.5, "min_area must be in [0, 0.5)")


class ConvBlock(nn.Module):
    """Two 3x3 conv + GroupNorm + SiLU; an optional FiLM (gamma, beta) after the second norm."""

    def __init__(self, c_in: int, c_out: int):
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c_out, 3, padding=1)
        self.norm1 = nn.GroupNorm(8, c_out)
        self.conv2 = nn.Conv2d(c_out, c_out, 3, padding=1)
        self.norm2 = nn.GroupNorm(8, c_out)

    def forward(self, x: torch.Tensor, film: tuple[torch.Tensor, torch.Tensor] | None = None) -> torch.Tensor:
        h = F.silu(self.norm1(self.conv1(x)))
        h = self.norm2(self.conv2(h))
        if film is not None:
            gamma, beta = film  # [B, C] each
            h = h * (1.0 + gamma[:, :, None, None]) + beta[:, :, None, None]
        return F.silu(h)


class FilmUNet(nn.Module):
    """U-Net whose decoder is FiLM-modulated by a prompt embedding.

    ``encode(images [B, 3, S, S])`` gives the skip features; ``decode(features, index [P],
    embeddings [P, 384])`` gives logits [P, S, S] for prompt p on image ``index[p]``.
    """

    def __init__(self, config: EmbeddedConfig):
        super().__init__()
        w = config.widths
        self.down = nn.ModuleList([ConvBlock(3 if i == 0 else w[i - 1], w[i]) for i in range(len(w))])
        self.up = nn.ModuleList([ConvBlock(w[i + 1] + w[i], w[i]) for i in reversed(range(len(w) - 1))])
        # FiLM for the bottleneck and each decoder block: gamma and beta per channel.
        self.film_sizes = [w[-1]] + [w[i] for i in reversed(range(len(w) - 1))]
        self.film = nn.Sequential(
            nn.Linear(EMBED_DIM, config.film_hidden),
            nn.SiLU(),
            nn.Linear(config.film_hidden, 2 * sum(self.film_sizes)),
        )
        self.bottleneck = ConvBlock(w[-1], w[-1])
        self.head = nn.Conv2d(w[0], 1, 1)

    def reset_parameters(self, generator: torch.Generator) -> None:
        """Seeded init (no global RNG): Kaiming-uniform weights, zero biases, zero final FiLM layer.

        A zero last FiLM layer starts every prompt at gamma = beta = 0, the unmodulated network.
        """
        for module in self.modules():
            if isinstance(module, (nn.Conv2d, nn.Linear)):
                nn.init.kaiming_uniform_(module.weight, a=math.sqrt(5), generator=generator)
                nn.init.zeros_(module.bias)
        nn.init.zeros_(self.film[-1].weight)

    def encode(self, images: torch.Tensor) -> list[torch.Tensor]:
        """images [B, 3, S, S] in [0, 1] -> skip features, finest first: [B, w_i, S/2^i, S/2^i]."""
        feats, h = [], images * 2.0 - 1.0
        for i, block in enumerate(self.down):
            h = block(h if i == 0 else F.max_pool2d(h, 2))
            feats.append(h)
        return feats

    def decode(self, feats: list[torch.Tensor], index: torch.Tensor, embeddings: torch.Tensor) -> torch.Tensor:
        """Logits [P, S, S] for each (image index[p], prompt embedding[p]); embeddings [P, 384]."""
        params = self.film(embeddings)  # [P, 2 * sum(C)]
        films, offset = [], 0
        for c in self.film_sizes:
            films.append((params[:, offset:offset + c], params[:, offset + c:offset + 2 * c]))
            offset += 2 * c
        h = self.bottleneck(feats[-1].index_select(0, index), films[0])  # [P, w_-1, s, s]
        for k, block in enumerate(self.up):
            skip = feats[-2 - k].index_select(0, index)  # [P, w_i, 2s, 2s]
            h = F.interpolate(h, scale_factor=2.0, mode="nearest")
            h = block(torch.cat([h, skip], dim=1), films[k + 1])
        return self.head(h)[:, 0]  # [P, S, S]


def image_tensor(images: np.ndarray, size: int) -> torch.Tensor:
    """uint8 [B, H, W, 3] -> float [B, 3, size, size] in [0, 1] (area-resized when needed)."""
    if images.shape[1:3] != (size, size):
        images = np.stack([cv2.resize(im, (size, size), interpolation=cv2.INTER_AREA) for im in images])
    return torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2).float() / 255.0


class EmbeddedSegmenter:
    """The :class:`~langcompo.segment.base.Segmenter` backed by a trained :class:`FilmUNet`."""

    def __init__(self, model: FilmUNet, config: EmbeddedConfig, encoder: SentenceEncoder | None = None):
        self.model = model.eval()
        self.config = config
        self.encoder = encoder or shared_encoder()

    @torch.no_grad()
    def probabilities(self, image: np.ndarray, prompts: list[str]) -> np.ndarray:
        """float32 [P, S, S]: per-prompt foreground probability at the network's input size."""
        check_image(image)
        feats = self.model.encode(image_tensor(image[None], self.config.input_size))
        emb = torch.from_numpy(self.encoder.encode(prompts))  # [P, 384]
        index = torch.zeros(len(prompts), dtype=torch.long)
        return torch.sigmoid(self.model.decode(feats, index, emb)).numpy()

    def segment(self, image: np.ndarray, prompts: list[str]) -> SegmentationResult:
        h, w = image.shape[:2]
        cfg = self.config
        if not prompts:
            return SegmentationResult(np.zeros((0, h, w), bool), np.zeros(0, np.float32), np.zeros(0, bool))
        probs = self.probabilities(image, prompts)  # [P, S, S]
        on = probs > cfg.threshold
        found = on.mean(axis=(1, 2)) >= max(cfg.min_area, 1e-12)
        scores = np.array([p[m].mean() if f else 0.0 for p, m, f in zip(probs, on, found)], np.float32)
        if (h, w) != probs.shape[1:]:
            probs = np.stack([cv2.resize(p, (w, h), interpolation=cv2.INTER_LINEAR) for p in probs])
        masks = (probs > cfg.threshold) & found[:, None, None]
        return SegmentationResult(masks=masks, scores=scores, found=found)


def build_model(config: EmbeddedConfig, seed: int = 0) -> FilmUNet:
    """A freshly initialised network, deterministic for ``seed``."""
    model = FilmUNet(config)
    model.reset_parameters(torch.Generator().manual_seed(seed))
    return model


def save_embedded(folder: str | Path, model: FilmUNet, config: EmbeddedConfig, meta: dict | None = None) -> None:
    """Write the checkpoint folder (config.json + weights.safetensors), atomically."""
    meta = {"encoder_sha256": ENCODER_SHA256, **(meta or {})}
    save_checkpoint(folder, CHECKPOINT_KIND, EmbeddedConfig.VERSION, config.to_dict(), model.state_dict(), meta)


def load_embedded(folder: str | Path, encoder: SentenceEncoder | None = None) -> EmbeddedSegmenter:
    """Load an embedded segmenter; a :class:`CheckpointError` names what does not match."""
    from langcompo.errors import CheckpointError

    config_dict, state, meta = load_checkpoint(folder, CHECKPOINT_KIND, EmbeddedConfig.VERSION)
    if meta.get("encoder_sha256") != ENCODER_SHA256:
        raise CheckpointError(f"{folder} was trained with another sentence encoder ({meta.get('encoder_sha256')})")
    config = EmbeddedConfig.from_dict(config_dict)
    model = FilmUNet(config)
    try:
        model.load_state_dict(state)
    except RuntimeError as exc:
        raise CheckpointError(f"{folder}: weights do not fit the config: {str(exc).splitlines()[0]}") from exc
    return EmbeddedSegmenter(model, config, encoder)
