"""The spatial mixture-of-experts scene model, Eq. (1)-(2) of Sec. IV-A.

    I^(x | {z_i}) = sum_i M_i(x_i) F_i(x_i) + M_bg F_bg(x),   x_i = x - Delta_i(x | z_i)
    M_i(x_i) = exp(l_i(x_i)) / (exp(l_bg) + sum_j exp(l_j(x_j)))

Each object expert is one coordinate MLP giving the appearance F_i and the logit l_i of the
deformed coordinate, plus a FiLM-conditioned deformation field Delta_i (fields.py). The background
logit l_bg is a constant buffer, not trained. Per-demonstration latents z_i^(k) are an
auto-decoder table learned with the networks.

Anchored object frames (``SceneModelConfig.anchored``, off by default): expert i evaluates at
x - a_i + abar_i, where a_i [D] is the box centre of slot i's coarse mask in the image at hand (a
volume's: of its coarse 3-D box) and abar_i its mean over the training scenes, so z_i only encodes
the residual displacement and the shape. An object's *state* is then [z_i, a_i] (d_z + D
numbers, :attr:`SceneModel.state_dim`): every method taking latents takes states, the search
returns them, and the motion model reads them, so the object's position reaches it through a_i.
With mask features the anchor is [a_i, f_i], f_i numbers of the object's perceived mask that no
expert reads (:func:`langcompo.scene.data.mask_features`): its extent (``anchor_extent``, log sqrt of its area
share), which carries the object's depth to the motion model, and its shape moments
(``anchor_shape``), which carry its turn. Without anchoring the state is z_i.

More than one view (``SceneModelConfig.num_views`` V, a task's scene cameras): each view v has its
own experts and background, Eq. (1) per view,

    I^_v(x | {z_i}) = sum_i M_iv(x_iv) F_iv(x_iv) + M_bg,v F_bg,v(x),

and every view's expert i reads the same z_i: an object keeps one latent per scene. An anchored
multi-view model's anchor is [a_i0 .. a_i(V-1), f_i0 .. f_i(V-1)] (the box centres per view, then
the mask features per view), and expert (i, v) evaluates at x - a_iv + abar_iv. View 0's experts
and background keep a single-view model's parameter names.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from langcompo.errors import LangcompoError
from langcompo.io import load_checkpoint, save_checkpoint, write_json
from langcompo.scene.config import SceneModelConfig
from langcompo.scene.fields import CoordinateMLP, FiLMDeformation, LipschitzLinear

CHECKPOINT_KIND = "scene_model"


def pixel_grid(height: int, width: int) -> torch.Tensor:
    """Pixel-centre coordinates [H * W, 2] as (x, y) in [-1, 1], x right, y down, row-major."""
    ys = (torch.arange(height, dtype=torch.float32) * 2 + 1) / height - 1
    xs = (torch.arange(width, dtype=torch.float32) * 2 + 1) / width - 1
    gy, gx = torch.meshgrid(ys, xs, indexing="ij")
    return torch.stack([gx, gy], dim=-1).reshape(-1, 2)


def coordinate_grid(shape: tuple[int, ...]) -> torch.Tensor:
    """Cell-centre coordinates [prod(shape), D] in [-1, 1], row-major over ``shape``.

    Coordinate d runs along the d-th axis from the end, as :func:`pixel_grid` (x along W): for a
    volume stored [Z, Y, X] the coordinates are (x, y, z).
    """
    axes = [(torch.arange(n, dtype=torch.float32) * 2 + 1) / n - 1 for n in shape]
    mesh = torch.meshgrid(*axes, indexing="ij")
    return torch.stack(mesh[::-1], dim=-1).reshape(-1, len(shape))


class ObjectExpert(nn.Module):
    """Expert i: Delta_i(x | z_i) and (F_i, l_i)(x_i) on the deformed coordinate."""

    def __init__(self, config: SceneModelConfig, generator: torch.Generator | None) -> None:
        super().__init__()
        c = config
        self.deformation = FiLMDeformation(
            c.coord_dim, c.latent_dim, c.deform_width, c.deform_depth, c.deform_frequencies, generator
        )
        self.field = CoordinateMLP(
            c.coord_dim, c.out_channels + 1, c.object_width, c.object_depth, c.object_frequencies, generator
        )

    def forward(self, x: torch.Tensor, z: torch.Tensor, rows: torch.Tensor | None = None
                ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """x [..., P, D], z [..., d_z] -> colour [..., P, C] in (0, 1), logit [..., P], offset [..., P, D].
        ``rows``: z is a table, see :meth:`FiLMDeformation.forward`."""
        offset = self.deformation(x, z, rows)  # [..., P, D]
        out = self.field(x - offset)  # [..., P, C + 1]
        return torch.sigmoid(out[..., :-1]), out[..., -1], offset


class ViewFields(nn.Module):
    """The experts and background field of one further view (views 1 .. V-1) of a multi-view model."""

    def __init__(self, config: SceneModelConfig, num_objects: int, generator: torch.Generator | None) -> None:
        super().__init__()
        self.experts = nn.ModuleList(ObjectExpert(config, generator) for _ in range(num_objects))
        self.background = background_field(config, generator)


def background_field(config: SceneModelConfig, generator: torch.Generator | None) -> CoordinateMLP:
    """F_bg: the background colour field of one view."""
    return CoordinateMLP(config.coord_dim, config.out_channels, config.background_width,
                         config.background_depth, config.background_frequencies, generator)


class SceneModel(nn.Module):
    """N object experts and a background field per view, and a [K, N, d_z] latent table (auto-decoder)
    shared by the views."""

    def __init__(
        self,
        config: SceneModelConfig,
        num_objects: int,
        num_demos: int,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        self.config, self.num_objects, self.num_demos = config, num_objects, num_demos
        self._frozen = False  # inside a frozen() block
        self.experts = nn.ModuleList(ObjectExpert(config, generator) for _ in range(num_objects))
        self.background = background_field(config, generator)
        # views 1 .. V-1; registered only for a multi-view model, so single-view checkpoints keep their names
        self.views = (nn.ModuleList(ViewFields(config, num_objects, generator)
                                    for _ in range(config.num_views - 1)) if config.num_views > 1 else None)
        z0 = (
            torch.randn(num_demos, num_objects, config.latent_dim, generator=generator)
            * config.latent_init_std
        )
        self.latents = nn.Parameter(z0)  # [K, N, d_z]
        self.register_buffer("background_logit", torch.tensor(float(config.background_logit)))
        # Mean coarse-mask area per slot in the training images: the search handles larger first.
        self.register_buffer("object_area", torch.zeros(num_objects))
        if config.anchored:  # registered only then, so unanchored checkpoints keep their tensors
            # [K, N, anchor_dim] box centres (and mask features) of the training masks, every view: the
            # anchors of the latent table; and the box centres' mean [N, V D]
            self.register_buffer("train_anchors", torch.zeros(num_demos, num_objects, config.anchor_dim))
            self.register_buffer("anchor_mean", torch.zeros(num_objects, config.num_views * config.coord_dim))

    @property
    def num_views(self) -> int:
        """The scene cameras this model reconstructs."""
        return self.config.num_views

    def view_fields(self, view: int) -> nn.Module:
        """The module holding ``view``'s ``experts`` and ``background``: the model itself for view 0."""
        return self if view == 0 else self.views[view - 1]

    def view_experts(self, view: int) -> nn.ModuleList:
        """The N object experts of ``view``."""
        return self.view_fields(view).experts

    def view_parameters(self, part: str) -> list[nn.Parameter]:
        """Every view's parameters of ``part``: "experts" or "background"."""
        return [p for v in range(self.num_views) for p in getattr(self.view_fields(v), part).parameters()]

    @property
    def state_dim(self) -> int:
        """Numbers per object state: d_z, plus the anchor's for an anchored model."""
        return self.config.state_dim

    def state(self, z: torch.Tensor, anchors: torch.Tensor | None) -> torch.Tensor:
        """Latents z [..., d_z] and anchors [..., anchor_dim] (broadcast) -> states [..., state_dim].

        An unanchored model ignores ``anchors``; an anchored one needs them.
        """
        if not self.config.anchored:
            return z
        if anchors is None:
            raise LangcompoError("an anchored scene model needs the objects' masks (their box centres anchor "
                                 "each expert's frame)")
        return torch.cat([z, anchors.expand(*z.shape[:-1], anchors.shape[-1])], dim=-1)

    @contextmanager
    def frozen(self) -> Iterator[None]:
        """The block with no parameter recording gradients, restoring each one's flag after: the search
        differentiates the composition with respect to latents only, and autograd then skips every
        layer's weight gradient (half the backward's products). The Lipschitz layers' normalised weights
        are computed once for the block."""
        if self._frozen:  # inside an enclosing block, which the threads of one relabeling share
            yield
            return
        self._frozen = True
        flags = [(p, p.requires_grad) for p in self.parameters()]
        lipschitz = [m for m in self.modules() if isinstance(m, LipschitzLinear)]
        for p, _ in flags:
            p.requires_grad_(False)
        for layer in lipschitz:
            layer.freeze(True)
        try:
            yield
        finally:
            for layer in lipschitz:
                layer.freeze(False)
            for p, flag in flags:
                p.requires_grad_(flag)
            self._frozen = False

    def training_states(self) -> torch.Tensor:
        """States [K, N, state_dim] of the training images: the latent table (with its anchors)."""
        return self.state(self.latents, self.train_anchors if self.config.anchored else None)

    def expert(
        self, i: int, x: torch.Tensor, state: torch.Tensor, view: int = 0, rows: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Expert i of ``view`` at x [..., P, D] for states [..., state_dim]: colour, logit, offset as
        ObjectExpert. ``rows`` [B]: ``state`` is a table [R, state_dim] and x [B, P, D] reads its row
        ``rows[b]`` (training's points of a few images: the latents' modulation once per image).

        An anchored expert works in its object's frame: it evaluates at x - a_iv + abar_iv.
        """
        d_z, d = self.config.latent_dim, self.config.coord_dim
        expert = self.view_experts(view)[i]
        if not self.config.anchored:
            return expert(x, state, rows)
        if state.shape[-1] != self.state_dim:
            raise ValueError(f"an anchored model's states are [..., {self.state_dim}], got "
                             f"{tuple(state.shape)}")
        at = d_z + view * d
        shift = state[..., at : at + d] - self.anchor_mean[i, view * d : (view + 1) * d]  # [..., D]
        if rows is not None:
            shift = shift[rows]  # [B, D]
        return expert(x - shift[..., None, :], state[..., :d_z], rows)

    def background_colour(self, x: torch.Tensor, view: int = 0) -> torch.Tensor:
        """F_bg(x) of ``view``: [..., P, D] -> [..., P, C]."""
        return torch.sigmoid(self.view_fields(view).background(x))

    def compose(
        self, x: torch.Tensor, z: torch.Tensor, objects: list[int] | None = None, view: int = 0,
        rows: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Eq. (1) in ``view``: x [B, P, D], states z [B, N, state_dim] -> image [B, P, C], masks [B, P, n]
        of ``objects``. ``rows`` [B]: z is a table [R, N, state_dim] and x[b] reads its row ``rows[b]``.

        ``objects`` (default all) selects which experts take part; the others are left out of the
        softmax, as in the sequential search where later objects are not yet placed.
        """
        objects = list(range(self.num_objects)) if objects is None else objects
        colours, logits = [], []
        for i in objects:
            colour, logit, _ = self.expert(i, x, z[:, i], view, rows)
            colours.append(colour)
            logits.append(logit)
        colours.append(self.background_colour(x, view))
        logits.append(self.background_logit.expand_as(x[..., 0]))
        weights = torch.softmax(torch.stack(logits, dim=-1), dim=-1)  # [B, P, n + 1], Eq. (2)
        image = (weights[..., None] * torch.stack(colours, dim=-2)).sum(dim=-2)  # [B, P, C]
        return image, weights[..., :-1]

    @torch.no_grad()
    def render(
        self, z: torch.Tensor, size: tuple[int, int], view: int = 0
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """States z [N, state_dim] -> image [H, W, C], masks [N, H, W] of ``view`` at any ``size`` (the
        field is continuous)."""
        h, w = size
        image, masks = self.compose(pixel_grid(h, w)[None], z[None], view=view)
        return image[0].reshape(h, w, -1), masks[0].T.reshape(-1, h, w)

    @torch.no_grad()
    def query(self, x: torch.Tensor, z: torch.Tensor, chunk: int = 16384) -> tuple[torch.Tensor,
                                                                                   torch.Tensor]:
        """Eq. (1) at points x [P, D] for states z [N, state_dim], in chunks: values [P, C], masks [P, N]
        (a volume model's, which has one view)."""
        values, masks = [], []
        for start in range(0, x.shape[0], chunk):
            v, m = self.compose(x[None, start : start + chunk], z[None])
            values.append(v[0])
            masks.append(m[0])
        return torch.cat(values), torch.cat(masks)

    def save(self, folder: str | Path, metrics: dict[str, Any] | None = None) -> None:
        """Write ``config.json`` + ``weights.safetensors`` (+ ``metrics.json``) to ``folder``."""
        meta = {"num_objects": self.num_objects, "num_demos": self.num_demos}
        save_checkpoint(
            folder, CHECKPOINT_KIND, SceneModelConfig.VERSION, self.config.to_dict(), self.state_dict(), meta
        )
        if metrics is not None:
            write_json(Path(folder) / "metrics.json", metrics)

    @classmethod
    def load(cls, folder: str | Path) -> SceneModel:
        """Read a folder written by :meth:`save`; raises ``CheckpointError`` naming what is wrong."""
        config_dict, state, meta = load_checkpoint(folder, CHECKPOINT_KIND, SceneModelConfig.VERSION)
        model = cls(SceneModelConfig.from_dict(config_dict), int(meta["num_objects"]), int(meta["num_demos"]))
        model.load_state_dict(state)
        return model.eval()


def build_scene_model(config: SceneModelConfig, num_objects: int, num_demos: int, seed: int) -> SceneModel:
    """A freshly initialised model, deterministic for ``seed``."""
    return SceneModel(config, num_objects, num_demos, torch.Generator().manual_seed(seed))


def render(model: SceneModel, z: np.ndarray, size: tuple[int, int], view: int = 0) -> tuple[np.ndarray,
                                                                                            np.ndarray]:
    """Render states z [N, state_dim] in ``view`` -> (image float32 [H, W, C] in [0, 1], masks float32
    [N, H, W])."""
    image, masks = model.render(torch.as_tensor(z, dtype=torch.float32), size, view)
    return image.numpy(), masks.numpy()
