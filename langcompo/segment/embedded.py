"""The ``embedded`` backend: a small text-conditioned U-Net, fully offline.

A prompt is embedded by the frozen sentence encoder (:mod:`text_encoder`); the embedding produces
FiLM parameters (Perez et al.; the same mechanism as the paper's Sec. IV-E, Eq. (7)-(8): per layer
a scale ``gamma`` and shift ``beta``) that modulate the U-Net's output head.

Where the FiLM goes is a cost decision. The U-Net (encoder and decoder) sees only the image and
produces per-pixel features once per image; the prompt modulates a per-pixel head on those
features (FiLM, 1x1 conv, FiLM, 1x1 conv), as LSeg-style language segmenters do. P prompts cost
one U-Net pass plus P cheap heads, so training can afford many prompts (positives and negatives)
per image, and every prompt's gradient shapes the shared features. Modulating every decoder block
instead would run the whole decoder once per prompt (about 475 M multiply-adds per prompt at
128x128, against about 20 M for this head).

The head gives a mask logit per pixel and a presence logit per prompt (pooled head features). A
prompt is *found* when its presence probability passes ``presence_threshold`` and at least
``min_area`` of the image is above ``threshold``; an absent object gives an empty mask.

Vocabulary anchoring. The FiLM MLP has only seen the embeddings of the vocabulary's training
prompts (26 phrasings, bare and with each colour word: 325 points of a 384-d sphere); a new
wording lands elsewhere on the sphere, where the MLP extrapolates, and how well it does so
changes from one training run to the next. So a prompt's embedding ``e`` is replaced by an
attention-weighted mixture of the training prompts' embeddings ``a_k``:
``normalise(sum_k softmax_k(<e, a_k> / tau) a_k)``, with ``tau = anchor_temperature``. For a
training prompt this is (almost) its own embedding, so training needs no change; a new wording
becomes a mixture of the trained prompts nearest to it under the sentence encoder, a point the
network was trained near. On unseen-instance renders it lifts the held-out phrasings and leaves
the default prompts and the absent-object rejection as they are (BENCHMARKS.md, "Embedded
segmenter", vocabulary anchoring). The price: any prompt reads as its nearest trained prompts
("banana" as "orange cup"), so whether it is found is up to the image.
"""

from __future__ import annotations

import json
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
from langcompo.segment.instances import ColourModel
from langcompo.segment.text_encoder import EMBED_DIM, ENCODER_SHA256, SentenceEncoder, shared_encoder
from langcompo.segment.vocabulary import Vocabulary, shared_vocabulary

CHECKPOINT_KIND = "segmenter-embedded"
COLOURS_FILE = "colours.json"  # optional, beside the weights: the fitted ColourModel
# optional, beside the weights: the vocabulary a segmenter extended to a user's tasks was trained
# with (its categories and prompts); without it, the shipped prompts/vocabulary.yaml
VOCABULARY_FILE = "vocabulary.yaml"


@dataclass
class EmbeddedConfig(Config):
    """Network shape and decision rule of the embedded segmenter."""

    input_size: int = 128  # images are resized to this square before the network
    widths: tuple[int, ...] = (16, 32, 64, 96)  # channels per U-Net level (the last is the bottleneck)
    head_channels: int = 32  # per-pixel feature width the prompt head works on
    film_hidden: int = 128  # hidden width of the prompt -> FiLM MLP
    threshold: float = 0.5  # probability above which a pixel is in the mask
    presence_threshold: float = 0.5  # presence probability above which a prompt counts as found
    min_area: float = 0.0015  # fraction of the image a mask needs to count as found
    anchor_temperature: float = 0.02  # vocabulary anchoring's softmax temperature (module docstring); 0 = off

    def validate(self) -> None:
        check(self.input_size % (2 ** (len(self.widths) - 1)) == 0, "input_size must divide by 2^(levels-1)")
        check(len(self.widths) >= 2 and all(w % 8 == 0 for w in self.widths), "widths: >= 2 levels, each /8")
        check(self.film_hidden > 0 and self.head_channels % 8 == 0, "film_hidden > 0, head_channels /8")
        check(0.0 < self.threshold < 1.0, "threshold must be in (0, 1)")
        check(0.0 < self.presence_threshold < 1.0, "presence_threshold must be in (0, 1)")
        check(0.0 <= self.min_area < 0.5, "min_area must be in [0, 0.5)")
        check(self.anchor_temperature >= 0.0, "anchor_temperature must be >= 0 (0 turns anchoring off)")


class ConvBlock(nn.Module):
    """Two 3x3 conv + GroupNorm + SiLU."""

    def __init__(self, c_in: int, c_out: int):
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c_out, 3, padding=1)
        self.norm1 = nn.GroupNorm(8, c_out)
        self.conv2 = nn.Conv2d(c_out, c_out, 3, padding=1)
        self.norm2 = nn.GroupNorm(8, c_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.silu(self.norm2(self.conv2(F.silu(self.norm1(self.conv1(x))))))


def film(h: torch.Tensor, gamma: torch.Tensor, beta: torch.Tensor) -> torch.Tensor:
    """Feature-wise linear modulation, ``h * (1 + gamma) + beta`` per channel; h [P, C, S, S], gamma [P,
    C]."""
    return h * (1.0 + gamma[:, :, None, None]) + beta[:, :, None, None]


class FilmUNet(nn.Module):
    """Image U-Net shared by all prompts, and a FiLM-modulated per-pixel prompt head.

    ``encode(images [B, 3, S, S])`` gives per-pixel features [B, C, S, S] (C = head_channels);
    ``decode(features, index [P], embeddings [P, 384])`` gives mask logits [P, S, S] and presence
    logits [P] for prompt p on image ``index[p]``.
    """

    def __init__(self, config: EmbeddedConfig):
        super().__init__()
        w, c = config.widths, config.head_channels
        self.down = nn.ModuleList([ConvBlock(3 if i == 0 else w[i - 1], w[i]) for i in range(len(w))])
        self.bottleneck = ConvBlock(w[-1], w[-1])
        self.up = nn.ModuleList([ConvBlock(w[i + 1] + w[i], w[i]) for i in reversed(range(len(w) - 1))])
        self.project = nn.Conv2d(w[0], c, 1)
        self.film = nn.Sequential(nn.Linear(EMBED_DIM, config.film_hidden), nn.SiLU(),
                                  nn.Linear(config.film_hidden, 4 * c))  # (gamma, beta) for 2 head layers
        self.hidden = nn.Conv2d(c, c, 1)
        self.hidden_norm = nn.GroupNorm(8, c)
        self.mask_out = nn.Conv2d(c, 1, 1)
        self.presence_out = nn.Linear(2 * c, 1)

    def reset_parameters(self, generator: torch.Generator) -> None:
        """Seeded init (no global RNG): Kaiming-uniform weights, zero biases, zero final FiLM layer.

        A zero last FiLM layer starts every prompt at gamma = beta = 0, the unmodulated head.
        """
        for module in self.modules():
            if isinstance(module, (nn.Conv2d, nn.Linear)):
                nn.init.kaiming_uniform_(module.weight, a=math.sqrt(5), generator=generator)
                nn.init.zeros_(module.bias)
        nn.init.zeros_(self.film[-1].weight)

    def encode(self, images: torch.Tensor) -> torch.Tensor:
        """images [B, 3, S, S] in [0, 1] -> per-pixel features [B, C, S, S]."""
        skips, h = [], images * 2.0 - 1.0
        for i, block in enumerate(self.down):
            h = block(h if i == 0 else F.max_pool2d(h, 2))
            skips.append(h)  # [B, w_i, S/2^i, S/2^i]
        h = self.bottleneck(skips[-1])
        for k, block in enumerate(self.up):
            h = F.interpolate(h, scale_factor=2.0, mode="nearest")
            h = block(torch.cat([h, skips[-2 - k]], dim=1))
        return self.project(h)  # [B, C, S, S]

    def decode(
        self, features: torch.Tensor, index: torch.Tensor, embeddings: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(mask logits [P, S, S], presence logits [P]) for image index[p] and prompt embeddings[p]."""
        # Unit-norm sentence embeddings have entries of about 1/sqrt(384) and share a large common
        # component; scaling them to unit-size entries lets prompt differences reach the FiLM.
        g1, b1, g2, b2 = self.film(embeddings * math.sqrt(EMBED_DIM)).chunk(4, dim=1)  # [P, C] each
        h = F.silu(film(features.index_select(0, index), g1, b1))  # [P, C, S, S]
        h = F.silu(film(self.hidden_norm(self.hidden(h)), g2, b2))
        pooled = torch.cat([h.mean(dim=(2, 3)), h.amax(dim=(2, 3))], dim=1)  # [P, 2C]
        return self.mask_out(h)[:, 0], self.presence_out(pooled)[:, 0]


def image_tensor(images: np.ndarray, size: int) -> torch.Tensor:
    """uint8 [B, H, W, 3] -> float [B, 3, size, size] in [0, 1] (area-resized when needed)."""
    if images.shape[1:3] != (size, size):
        images = np.stack([cv2.resize(im, (size, size), interpolation=cv2.INTER_AREA) for im in images])
    return torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2).float() / 255.0


class EmbeddedSegmenter:
    """The :class:`~langcompo.segment.base.Segmenter` backed by a trained :class:`FilmUNet`.

    ``semantic``: a prompt's mask is the union of every object it refers to; callers that need one
    object per prompt wrap it in :class:`~langcompo.segment.instances.InstanceSelector`.
    """

    semantic = True

    def __init__(self, model: FilmUNet, config: EmbeddedConfig, encoder: SentenceEncoder | None = None,
                 colours: ColourModel | None = None, vocabulary: Vocabulary | None = None):
        self.model = model.eval()
        self.config = config
        self.encoder = encoder or shared_encoder()
        # colour names of rendered objects, for instance selection (None: nominal colours)
        self.colours = colours
        self.vocabulary = vocabulary  # whose training prompts anchor new wordings (None: the shipped one)
        self._anchors: np.ndarray | None = None  # float32 [K, 384], encoded on first use

    def anchors(self) -> np.ndarray:
        """Embeddings of every training prompt of the vocabulary, float32 [K, 384] (unit norm)."""
        if self._anchors is None:
            vocab = self.vocabulary or shared_vocabulary()
            self._anchors = self.encoder.encode(vocab.all_prompts("train", with_colours=True))
        return self._anchors

    def embed(self, prompts: list[str]) -> np.ndarray:
        """float32 [P, 384]: the prompts' sentence embeddings, anchored to the trained ones."""
        emb = self.encoder.encode(prompts)  # [P, 384]
        tau = self.config.anchor_temperature
        return emb if tau == 0 or not prompts else anchor_embeddings(emb, self.anchors(), tau)

    @torch.no_grad()
    def probabilities(self, image: np.ndarray, prompts: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """(mask probabilities float32 [P, S, S] at the network's input size, presence [P])."""
        check_image(image)
        features = self.model.encode(image_tensor(image[None], self.config.input_size))  # [1, C, S, S]
        emb = torch.from_numpy(self.embed(prompts))  # [P, 384]
        logits, presence = self.model.decode(features, torch.zeros(len(prompts), dtype=torch.long), emb)
        return torch.sigmoid(logits).numpy(), torch.sigmoid(presence).numpy()

    def segment(self, image: np.ndarray, prompts: list[str]) -> SegmentationResult:
        h, w = image.shape[:2]
        cfg = self.config
        if not prompts:
            return SegmentationResult(np.zeros((0, h, w), bool), np.zeros(0, np.float32), np.zeros(0, bool))
        probs, presence = self.probabilities(image, prompts)  # [P, S, S], [P]
        area = (probs > cfg.threshold).mean(axis=(1, 2))
        found = (presence > cfg.presence_threshold) & (area >= max(cfg.min_area, 1e-12))
        if (h, w) != probs.shape[1:]:
            probs = np.stack([cv2.resize(p, (w, h), interpolation=cv2.INTER_LINEAR) for p in probs])
        masks = (probs > cfg.threshold) & found[:, None, None]
        scores = np.where(found, presence, 0.0).astype(np.float32)
        return SegmentationResult(masks=masks, scores=scores, found=found,
                                  probabilities=probs.astype(np.float32))


def anchor_embeddings(emb: np.ndarray, anchors: np.ndarray, temperature: float) -> np.ndarray:
    """Vocabulary anchoring: ``normalise(softmax(emb @ anchors.T / temperature) @ anchors)``.

    emb: float32 [P, D] and anchors [K, D], unit norm; returns float32 [P, D], unit norm.
    """
    logits = emb @ anchors.T / temperature  # [P, K]
    weights = np.exp(logits - logits.max(axis=1, keepdims=True))
    mixed = (weights / weights.sum(axis=1, keepdims=True)) @ anchors  # [P, D]
    return (mixed / np.linalg.norm(mixed, axis=1, keepdims=True)).astype(np.float32)


def build_model(config: EmbeddedConfig, seed: int = 0) -> FilmUNet:
    """A freshly initialised network, deterministic for ``seed``."""
    model = FilmUNet(config)
    model.reset_parameters(torch.Generator().manual_seed(seed))
    return model


def save_embedded(folder: str | Path, model: FilmUNet, config: EmbeddedConfig,
                  meta: dict | None = None) -> None:
    """Write the checkpoint folder (config.json + weights.safetensors), atomically."""
    meta = {"encoder_sha256": ENCODER_SHA256, **(meta or {})}
    save_checkpoint(folder, CHECKPOINT_KIND, EmbeddedConfig.VERSION, config.to_dict(),
                    model.state_dict(), meta)


def load_embedded(folder: str | Path, encoder: SentenceEncoder | None = None,
                  vocabulary: Vocabulary | None = None) -> EmbeddedSegmenter:
    """Load an embedded segmenter; a :class:`CheckpointError` names what does not match.

    ``vocabulary``: the one it was trained with, whose training prompts anchor new wordings
    (None: the folder's ``vocabulary.yaml`` if it has one, else the shipped ``prompts/vocabulary.yaml``).
    """
    from langcompo.errors import CheckpointError
    from langcompo.segment.vocabulary import load_vocabulary

    config_dict, state, meta = load_checkpoint(folder, CHECKPOINT_KIND, EmbeddedConfig.VERSION)
    if meta.get("encoder_sha256") != ENCODER_SHA256:
        raise CheckpointError(f"{folder} was trained with another sentence encoder "
                              f"({meta.get('encoder_sha256')})")
    config = EmbeddedConfig.from_dict(config_dict)
    model = FilmUNet(config)
    try:
        model.load_state_dict(state)
    except RuntimeError as exc:
        raise CheckpointError(f"{folder}: weights do not fit the config: {str(exc).splitlines()[0]}") from exc
    if vocabulary is None and (Path(folder) / VOCABULARY_FILE).is_file():
        vocabulary = load_vocabulary(Path(folder) / VOCABULARY_FILE)
    colours_file = Path(folder) / COLOURS_FILE
    colours = ColourModel.from_json(json.loads(colours_file.read_text())) if colours_file.is_file() else None
    return EmbeddedSegmenter(model, config, encoder, colours, vocabulary)
