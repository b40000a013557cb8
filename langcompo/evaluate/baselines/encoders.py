"""Image encoders of the baselines: a small CNN trained end-to-end, and a frozen DINO backbone.

The CNN (cnn_film, cnn_cnmp, diffusion_policy) sees images resized to ``image_size`` and scaled
to [-1, 1], with random-shift augmentation while training (the demonstrations are few). Its
feature is spatial-softmax keypoints (where each channel fires, which is what the trajectory
depends on) concatenated with mean-pooled activations (what is there), mapped linearly to
``feature_dim`` and layer-normalised.

DINO (dino_film) is loaded from a local folder only and kept frozen; its feature is the CLS token
concatenated with the mean patch token of the last layer.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from langcompo.errors import LangcompoError
from langcompo.evaluate.baselines.config import CNNEncoderConfig

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def init_uniform(module: nn.Module, generator: torch.Generator) -> None:
    """Re-initialise every Linear / Conv layer of ``module`` from ``generator`` (no global RNG).

    Uniform(+-1 / sqrt(fan_in)) for weights and biases, the scale of PyTorch's default init (whose
    fan_in is ``weight[0].numel()`` for every one of these layer types).
    """
    for m in module.modules():
        if isinstance(m, nn.Linear | nn.Conv1d | nn.Conv2d | nn.ConvTranspose1d):
            bound = 1.0 / math.sqrt(m.weight[0].numel())
            with torch.no_grad():
                m.weight.uniform_(-bound, bound, generator=generator)
                if m.bias is not None:
                    m.bias.uniform_(-bound, bound, generator=generator)


def image_tensor(images: np.ndarray, size: int, mean: tuple[float, ...],
                 std: tuple[float, ...]) -> torch.Tensor:
    """uint8 [B, H, W, 3] -> float32 [B, 3, size, size], antialiased resize, (x / 255 - mean) / std."""
    images = np.asarray(images)
    if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
        raise ValueError(f"images must be uint8 [B, H, W, 3], got {images.dtype} {list(images.shape)}")
    x = torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2).float() / 255.0  # [B, 3, H, W]
    if x.shape[-2:] != (size, size):
        x = F.interpolate(x, size=(size, size), mode="bilinear", antialias=True, align_corners=False)
    m = torch.tensor(mean, dtype=torch.float32)[None, :, None, None]
    s = torch.tensor(std, dtype=torch.float32)[None, :, None, None]
    return (x - m) / s


def cnn_input(images: np.ndarray, size: int) -> torch.Tensor:
    """uint8 [B, H, W, 3] -> the CNN's input, float32 [B, 3, size, size] in [-1, 1]."""
    return image_tensor(images, size, (0.5, 0.5, 0.5), (0.5, 0.5, 0.5))


def random_shift(x: torch.Tensor, shift: int, generator: torch.Generator) -> torch.Tensor:
    """Replicate-pad x [B, C, H, W] by ``shift`` px and crop each image back at a random offset."""
    if shift == 0:
        return x
    B, _, H, W = x.shape
    padded = F.pad(x, (shift, shift, shift, shift), mode="replicate")  # [B, C, H + 2s, W + 2s]
    offsets = torch.randint(0, 2 * shift + 1, (B, 2), generator=generator)  # [B, (dy, dx)]
    return torch.stack([padded[i, :, dy : dy + H, dx : dx + W] for i, (dy,
                                                                       dx) in enumerate(offsets.tolist())])


class SpatialSoftmax(nn.Module):
    """Expected (x, y) in [-1, 1] of each channel's softmax over the map: [B, C, h, w] -> [B, 2C]."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        B, C, h, w = x.shape
        p = torch.softmax(x.reshape(B, C, h * w), dim=-1).reshape(B, C, h, w)
        ys = torch.linspace(-1.0, 1.0, h, dtype=x.dtype)
        xs = torch.linspace(-1.0, 1.0, w, dtype=x.dtype)
        ex = (p.sum(2) * xs).sum(-1)  # [B, C]
        ey = (p.sum(3) * ys).sum(-1)  # [B, C]
        return torch.cat([ex, ey], dim=-1)


class ConvEncoder(nn.Module):
    """Conv blocks (3 x 3, GroupNorm, SiLU; stride 2 but the last) -> [keypoints, mean] -> feature.

    x [B, 3, S, S] in [-1, 1] -> [B, feature_dim].
    """

    def __init__(self, config: CNNEncoderConfig) -> None:
        super().__init__()
        blocks, c_in = [], 3
        for i, c in enumerate(config.channels):
            stride = 1 if i == len(config.channels) - 1 else 2
            blocks += [nn.Conv2d(c_in, c, 3, stride=stride, padding=1),
                       nn.GroupNorm(math.gcd(config.groups, c), c), nn.SiLU()]
            c_in = c
        self.blocks = nn.Sequential(*blocks)
        self.keypoints = SpatialSoftmax()
        self.proj = nn.Linear(3 * c_in, config.feature_dim)
        self.norm = nn.LayerNorm(config.feature_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.blocks(x)  # [B, C, h, w]
        pooled = torch.cat([self.keypoints(h), h.mean(dim=(2, 3))], dim=-1)  # [B, 3C]
        return self.norm(self.proj(pooled))  # [B, feature_dim]


def _dino_help(path: str) -> str:
    return (
        "save a transformers DINO checkpoint there on a machine with internet, e.g. "
        "`Dinov2Model.from_pretrained('facebook/dinov2-small').save_pretrained(PATH)`, "
        "copy the folder over and set dino_path=PATH"
        + (f" (got {path!r})" if path else "")
    )


def load_dino(path: str | Path) -> nn.Module:
    """The frozen DINO backbone from a local folder; ``LangcompoError`` saying how to provide it.

    Any transformers DINO vision model works (DINOv2, DINOv2 with registers, DINOv3 ViT): the folder
    needs ``config.json`` and ``model.safetensors`` (or ``pytorch_model.bin``). Nothing is downloaded.
    """
    from transformers import AutoModel  # heavy import, only for dino_film

    path = str(path)
    folder = Path(path)
    if not path:
        raise LangcompoError(f"dino_film needs DINO weights in a local folder (dino_path is empty): "
                             f"{_dino_help(path)}")
    has_weights = any((folder / name).is_file() for name in ("model.safetensors", "pytorch_model.bin",
                                                             "model.safetensors.index.json"))
    if not folder.is_dir() or not (folder / "config.json").is_file() or not has_weights:
        raise LangcompoError(f"no DINO weights at {folder} (needs config.json and model.safetensors): "
                             f"{_dino_help(path)}")
    try:
        model = AutoModel.from_pretrained(folder, local_files_only=True)
    except (OSError, ValueError) as exc:
        raise LangcompoError(f"cannot load DINO weights from {folder}: {exc}; {_dino_help(path)}") from exc
    model.eval().requires_grad_(False)
    return model


def dino_dim(model: nn.Module) -> int:
    """Size of the DINO feature: CLS token and mean patch token, 2 x hidden size."""
    return 2 * int(model.config.hidden_size)


@torch.no_grad()
def dino_features(model: nn.Module, images: np.ndarray, size: int, batch: int) -> torch.Tensor:
    """uint8 [B, H, W, 3] -> [CLS, mean patch token] of the last layer, float32 [B, 2 x hidden]."""
    # CLS (+ registers) precede the patches
    skip = 1 + int(getattr(model.config, "num_register_tokens", 0) or 0)
    out = []
    for start in range(0, len(images), batch):
        x = image_tensor(images[start : start + batch], size, IMAGENET_MEAN, IMAGENET_STD)  # [b, 3, S, S]
        tokens = model(pixel_values=x).last_hidden_state  # [b, 1 + R + P, hidden]
        out.append(torch.cat([tokens[:, 0], tokens[:, skip:].mean(dim=1)], dim=-1))
    return torch.cat(out).float()
