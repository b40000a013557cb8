"""A trained baseline as the evaluation harness uses it: image in, Trajectory out, save / load.

The checkpoint folder is the repo's usual one (``config.json`` with kind ``baseline_<method>``,
``weights.safetensors``, ``metrics.json``); the kind names the method, so
:meth:`BaselinePolicy.load` rebuilds any of them. DINO-FiLM's frozen backbone is not in the
weights: its config holds ``dino_path`` and loading re-reads the backbone from there.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from langcompo import io
from langcompo.errors import CheckpointError
from langcompo.evaluate.baselines.base import BaselineNet, torch_threads
from langcompo.evaluate.baselines.config import BaselineConfig
from langcompo.evaluate.baselines.registry import BASELINES, build_net, config_class
from langcompo.types import Trajectory

KIND_PREFIX = "baseline_"


def checkpoint_kind(method: str) -> str:
    return KIND_PREFIX + method


class BaselinePolicy:
    """A trained baseline: uint8 images -> :class:`~langcompo.types.Trajectory` in world units."""

    def __init__(self, net: BaselineNet, metrics: dict | None = None) -> None:
        self.net = net.eval()
        self.metrics = dict(metrics or {})

    @property
    def name(self) -> str:
        return self.config.METHOD

    @property
    def config(self) -> BaselineConfig:
        return self.net.config

    @property
    def num_steps(self) -> int:
        return self.net.num_steps

    @torch.no_grad()
    def generate_batch(self, images: np.ndarray, seed: int = 0) -> list[Trajectory]:
        """uint8 images [B, H, W, 3] -> one trajectory each; ``seed`` drives sampling (diffusion only).

        Runs on ``config.num_threads`` torch threads (restored afterwards), as training does.
        """
        generator = torch.Generator().manual_seed(seed)
        with torch_threads(self.config.num_threads):
            mu, sigma = self.net.predict(self.net.prepare(images), generator)  # normalised [B, T, D]
        mu, sigma = self.net.denormalize(mu, sigma)
        t = self.net.t.numpy().astype(np.float64)
        quat0 = self.net.quat0.numpy().astype(np.float64)
        return [
            Trajectory(t=t.copy(), mu=m.astype(np.float64), sigma=s.astype(np.float64),
                       gating=np.ones((len(t), 1)), quat0=quat0.copy())
            for m, s in zip(mu.numpy(), sigma.numpy())
        ]

    def generate(self, image: np.ndarray, seed: int = 0) -> Trajectory:
        """One uint8 image [H, W, 3] -> its trajectory distribution (mu, sigma [T, 7]; gating ones [T, 1])."""
        image = np.asarray(image)
        if image.ndim != 3:
            raise ValueError(f"image must be uint8 [H, W, 3], got {list(image.shape)}")
        return self.generate_batch(image[None], seed)[0]

    def save(self, folder: str | Path) -> None:
        """Checkpoint folder: ``config.json`` + ``weights.safetensors`` (+ ``metrics.json``)."""
        folder = Path(folder)
        meta = {"num_steps": self.num_steps}
        io.save_checkpoint(folder, checkpoint_kind(self.name), self.config.VERSION, self.config.to_dict(),
                           self.net.state_dict(), meta)
        if self.metrics:
            io.write_json(folder / "metrics.json", self.metrics)

    @classmethod
    def load(cls, folder: str | Path) -> BaselinePolicy:
        """Load any baseline saved by :meth:`save`; :class:`CheckpointError` naming what is wrong."""
        folder = Path(folder)
        config_file = folder / "config.json"
        if not config_file.is_file():
            raise CheckpointError(f"no baseline checkpoint at {folder} (missing config.json)")
        try:
            kind = io.read_json(config_file).get("kind")
        except (json.JSONDecodeError, AttributeError) as exc:
            raise CheckpointError(f"unreadable {config_file}: {exc}") from exc
        method = kind[len(KIND_PREFIX) :] if isinstance(kind, str) and kind.startswith(KIND_PREFIX) else None
        if method not in BASELINES:
            expected = ", ".join(repr(checkpoint_kind(m)) for m in BASELINES)
            raise CheckpointError(f"{folder} holds a {kind!r} checkpoint, expected a baseline ({expected})")
        config_cls = config_class(method)
        config_dict, state, meta = io.load_checkpoint(folder, kind, config_cls.VERSION)
        try:
            config = config_cls.from_dict(config_dict)
            net = build_net(config, int(meta["num_steps"]))
            net.load_state_dict(state)
        except (KeyError, ValueError, RuntimeError) as exc:
            raise CheckpointError(f"{method} checkpoint {folder} does not match this model: {exc}") from exc
        metrics_file = folder / "metrics.json"
        metrics = io.read_json(metrics_file) if metrics_file.is_file() else {}
        return cls(net, metrics)
