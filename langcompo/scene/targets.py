"""What Algorithm 1 compares a composition with: search targets and their scorers.

An image is searched on a pixel grid (:class:`ImageTarget`, scored blurred and strided); a volume
on sparse points near its occupied surfaces (:class:`PointTarget`, scored unblurred). Both give a
scorer for a stride (:meth:`SearchTarget.scorer`) and the error of full compositions
(:meth:`SearchTarget.composition_errors`); the search (:mod:`langcompo.scene.search`) and the
volume path (:mod:`langcompo.scene.volume`) use nothing else of them. Latents here are object states
(:attr:`SceneModel.state_dim`); a target also holds the anchors [N, anchor_dim] an anchored model's
states take for its image (the box centres of the objects' coarse masks, and their mask features
with ``anchor_extent`` / ``anchor_shape``), None for an unanchored model. A scene seen by several
cameras is a :class:`ViewsTarget`: one :class:`ImageTarget` per view, and its errors are their mean,
so the search scores every view with the one latent per object.

A target may also hold a *window* per object [N, 2, D] (``SearchConfig.window_margin``): the box
of the object's mask (an image's) or slot box (a volume's) grown on every side. Its scorers evaluate
object i's expert only at the points inside its window and take the composition without object i
everywhere else, so the work per candidate follows the object's size, not the scene's. The errors
still cover every point (an image's blur included); they differ from the unwindowed ones only by
what the object's expert adds outside its window.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np
import torch
import torch.nn.functional as F
from scipy import ndimage

from langcompo.errors import LangcompoError
from langcompo.scene.config import SearchConfig
from langcompo.scene.data import box_extents, mask_boxes, prepare
from langcompo.scene.model import SceneModel, pixel_grid
from langcompo.types import SceneInputs

if TYPE_CHECKING:
    from langcompo.scene.volume import VolumeInputs


class Scorer(Protocol):
    """Errors of compositions with object ``i`` at candidate latents added to a fixed context."""

    def errors(self, model: SceneModel, i: int, z: torch.Tensor, sigma: float) -> torch.Tensor: ...


class SearchTarget(Protocol):
    """A search target: a scorer per stride and the error of full compositions."""

    anchors: torch.Tensor | None

    def scorer(self, model: SceneModel, stride: int, placed: dict[int, torch.Tensor]) -> Scorer: ...

    def composition_errors(self, model: SceneModel, z: torch.Tensor) -> torch.Tensor: ...


@functools.lru_cache(maxsize=512)  # the annealed sigmas of a search repeat for every object and image
def _blur_matrix(n: int, sigma: float) -> torch.Tensor:
    """[n, n] matrix of a 1-D Gaussian blur with reflected borders (as ``F.pad(mode="reflect")``);
    shared between calls, never written to."""
    radius = min(int(np.ceil(3 * sigma)), n - 1)
    t = np.arange(-radius, radius + 1)
    kernel = np.exp(-0.5 * (t / sigma) ** 2)
    kernel /= kernel.sum()
    matrix = np.zeros((n, n))
    for row in range(n):
        for offset, weight in zip(t, kernel):
            col = row + offset
            col = -col if col < 0 else (2 * (n - 1) - col if col > n - 1 else col)  # reflect
            matrix[row, col] += weight
    return torch.as_tensor(matrix, dtype=torch.float32)


def gaussian_blur(images: torch.Tensor, sigma: float) -> torch.Tensor:
    """Separable Gaussian blur of [B, C, H, W] with reflected borders; identity for sigma < 0.3.

    Two matrix products, B_H X B_W^T, with the banded blur matrices of each axis: on the search's
    32x32 grids several times faster than a grouped convolution."""
    if sigma < 0.3:
        return images
    h, w = images.shape[-2:]
    return _blur_matrix(h, float(sigma)) @ images @ _blur_matrix(w, float(sigma)).T


def window_index(x: torch.Tensor, window: torch.Tensor) -> torch.Tensor | None:
    """Indices [G'] of the points x [G, D] inside ``window`` [2, D] (its lowest and highest corner); None
    where every point is (or none is: a window between grid points does not drop its object)."""
    inside = ((x >= window[0]) & (x <= window[1])).all(dim=1)
    index = torch.nonzero(inside).squeeze(1)
    return None if index.numel() in (0, x.shape[0]) else index


@dataclass
class Composition:
    """The composition at fixed coordinates x [G, D] without the object being searched (its
    *context*): the background and the already-placed objects, summed once as Eq. (2)'s softmax
    terms, ctx_max [G] (their largest logit M), ctx_denominator [G] (sum_j e^(l_j - M)) and
    ctx_numerator [G, C] (sum_j e^(l_j - M) c_j). :meth:`values` adds object i at P candidate latents.
    Shared by the pixel-grid and the point scorers.
    """

    x: torch.Tensor
    view: int
    ctx_max: torch.Tensor
    ctx_denominator: torch.Tensor
    ctx_numerator: torch.Tensor

    @classmethod
    def of(cls, model: SceneModel, x: torch.Tensor, placed: dict[int, torch.Tensor], view: int = 0,
           windows: torch.Tensor | None = None, background: torch.Tensor | None = None) -> Composition:
        """The context at x [G, D] of ``placed`` (object -> state [state_dim]) in ``view``; with
        ``windows`` [N, 2, D] each placed object is evaluated inside its window only (logit -inf outside).
        ``background`` [G, C]: F_bg at x if computed before."""
        g = x.shape[0]
        with torch.no_grad():
            logits = [model.background_logit.expand(g)]
            colours = [model.background_colour(x, view) if background is None else background]
            for j, z in placed.items():
                index = None if windows is None else window_index(x, windows[j])
                colour, logit, _ = model.expert(j, x if index is None else x[index], z, view)
                if index is not None:
                    logit = torch.full((g,), -torch.inf).index_copy(0, index, logit)
                    colour = torch.zeros(g, colour.shape[-1]).index_copy(0, index, colour)
                logits.append(logit)
                colours.append(colour)
        ctx_logits = torch.stack(logits, dim=-1)  # [G, n + 1]
        top = ctx_logits.max(dim=-1).values  # [G]
        weights = torch.exp(ctx_logits - top[:, None])  # [G, n + 1]
        numerator = (weights[..., None] * torch.stack(colours, dim=-2)).sum(dim=-2)  # [G, C]
        return cls(x, view, top, weights.sum(dim=-1), numerator)

    def values(self, model: SceneModel, i: int, z: torch.Tensor) -> torch.Tensor:
        """Composition with object i at each of the states z [P, state_dim] added: values [P, G, C]."""
        # x [1, G, D] broadcast over the P states: the deformation's Fourier features and first layer
        # are computed once for the grid, not once per state
        colour, logit, _ = model.expert(i, self.x[None], z, self.view)  # [P, G, C], [P, G]
        # Eq. (2)'s softmax over the context and object i, the context's part summed once:
        # (sum_j e^(l_j - M) c_j + e^(l_i - M) c_i) / (sum_j e^(l_j - M) + e^(l_i - M)), M = max(m, l_i)
        top = torch.maximum(self.ctx_max, logit)  # [P, G]
        scale, own = torch.exp(self.ctx_max - top), torch.exp(logit - top)  # [P, G]
        numerator = scale[..., None] * self.ctx_numerator + own[..., None] * colour  # [P, G, C]
        return numerator / (scale * self.ctx_denominator + own)[..., None]

    def context(self) -> torch.Tensor:
        """The composition without the searched object, [G, C]."""
        return self.ctx_numerator / self.ctx_denominator[:, None]

    def restricted(self, index: torch.Tensor) -> Composition:
        """The same context at the points ``index`` [G'] of x only."""
        return Composition(self.x[index], self.view, self.ctx_max[index], self.ctx_denominator[index],
                           self.ctx_numerator[index])


def windowed(model: SceneModel, config: SearchConfig) -> bool:
    """Whether ``config`` windows the search of ``model``'s objects: ``window_margin`` is set, which an
    anchored model alone takes (its anchors pin each object at its mask; an unanchored object's latent
    could move it out of its window, where the windowed error would not see it)."""
    if config.window_margin is None:
        return False
    if not model.config.anchored:
        raise LangcompoError("search windows (window_margin) need an anchored scene model")
    return True


def grown_windows(lo: np.ndarray, hi: np.ndarray, margin: float, cell: float) -> torch.Tensor:
    """Search windows [N, 2, D]: the boxes from ``lo`` to ``hi`` [N, D] (model coordinates) grown on every
    side by ``margin`` times each box's largest side, and by at least ``cell`` (a grid cell)."""
    lo, hi = np.asarray(lo, np.float32), np.asarray(hi, np.float32)
    grow = np.maximum(margin * (hi - lo).max(axis=1, keepdims=True), cell)  # [N, 1]
    return torch.from_numpy(np.stack([lo - grow, hi + grow], axis=1))


def object_windows(masks: np.ndarray, config: SearchConfig) -> torch.Tensor:
    """Each object's search window [N, 2, 2] in an image ((x, y) corners in [-1, 1]): its mask's box
    (masks bool [N, H, W]) grown by :func:`grown_windows` with ``config.window_margin`` (at least one
    pixel). The blur needs no margin: it acts on the whole composed image. An empty mask's window is
    the whole image."""
    h, w = masks.shape[-2:]
    boxes = np.tile(np.array([-1.0, -1.0, 1.0, 1.0], np.float32), (len(masks), 1))
    for n, m in enumerate(masks):
        if m.any():
            boxes[n] = mask_boxes(m[None])[0]
    return grown_windows(boxes[:, :2], boxes[:, 2:], float(config.window_margin), 2.0 / min(h, w))


class WindowedScorer:
    """What the grid and the point scorers share: the composition context at points x [G, D], and object
    i's values at P states, evaluated inside its window only when there are ``windows`` [N, 2, D] (the
    placed objects in the context too)."""

    def __init__(self, model: SceneModel, x: torch.Tensor, placed: dict[int, torch.Tensor], view: int,
                 windows: torch.Tensor | None, background: torch.Tensor | None) -> None:
        self.composition = Composition.of(model, x, placed, view, windows, background)
        self.windows = windows
        self._inside: dict[int, tuple[torch.Tensor, Composition, torch.Tensor] | None] = {}

    def window(self, i: int) -> tuple[torch.Tensor, Composition, torch.Tensor] | None:
        """Object i's window on the points: the indices inside it [G'], the context there and everywhere
        [G, C]; None where it covers every point (or there are no windows)."""
        if self.windows is None:
            return None
        if i not in self._inside:
            index = window_index(self.composition.x, self.windows[i])
            self._inside[i] = None if index is None else (index, self.composition.restricted(index),
                                                          self.composition.context())
        return self._inside[i]

    def values(self, model: SceneModel, i: int, z: torch.Tensor) -> torch.Tensor:
        """Composition with object i at each of the states z [P, state_dim] added: values [P, G, C]."""
        window = self.window(i)
        if window is None:
            return self.composition.values(model, i, z)
        index, inside, context = window
        return context.expand(z.shape[0], -1, -1).index_copy(1, index, inside.values(model, i, z))


class GridScorer(WindowedScorer):
    """One pixel grid (full or strided) with the target image and the cached composition context."""

    def __init__(self, model: SceneModel, target: torch.Tensor, stride: int, placed: dict[int, torch.Tensor],
                 view: int = 0, windows: torch.Tensor | None = None, background: torch.Tensor | None = None
                 ) -> None:
        _, h, w = target.shape
        self.h, self.w = h // stride, w // stride
        super().__init__(model, pixel_grid(self.h, self.w), placed, view, windows, background)
        self.target = target[None] if stride == 1 else F.adaptive_avg_pool2d(target[None], (self.h, self.w))

    def render(self, model: SceneModel, i: int, z: torch.Tensor) -> torch.Tensor:
        """Composition with object i at each of the states z [P, state_dim] added: images [P, C, h, w]."""
        return self.values(model, i, z).transpose(1, 2).reshape(z.shape[0], -1, self.h, self.w)

    def errors(self, model: SceneModel, i: int, z: torch.Tensor, sigma: float) -> torch.Tensor:
        """MSE [P] between the blurred target and the blurred compositions (sigma in grid pixels)."""
        diff = gaussian_blur(self.render(model, i, z), sigma) - gaussian_blur(self.target, sigma)
        return (diff**2).mean(dim=(1, 2, 3))


class PointScorer(WindowedScorer):
    """The :class:`GridScorer` interface on a :class:`PointTarget`: the composition at its points."""

    def __init__(self, model: SceneModel, target: PointTarget, placed: dict[int, torch.Tensor],
                 background: torch.Tensor | None = None) -> None:
        super().__init__(model, target.points, placed, 0, target.windows, background)
        self.target = target.values  # [G, C]

    def errors(self, model: SceneModel, i: int, z: torch.Tensor, sigma: float) -> torch.Tensor:
        """MSE [P] at the points (``sigma`` is ignored: points are not blurred)."""
        return ((self.values(model, i, z) - self.target) ** 2).mean(dim=(1, 2))


def windowed_composition_errors(model: SceneModel, x: torch.Tensor, values: torch.Tensor, z: torch.Tensor,
                                view: int, windows: torch.Tensor, background: torch.Tensor) -> torch.Tensor:
    """MSE [L] against ``values`` [G, C] at x [G, D] of the full compositions at states z [L, N, state_dim],
    each object inside its window [N, 2, D] only."""
    contexts = [Composition.of(model, x, dict(enumerate(states)), view, windows, background).context()
                for states in z]  # L x [G, C]
    return torch.stack([((context - values) ** 2).mean() for context in contexts])


class BackgroundCache:
    """F_bg at a target's points, computed once per model and key (a grid's stride): the one part of
    the composition that no object's state changes. A target is searched with a model whose weights
    do not change meanwhile."""

    def __init__(self) -> None:
        self._cached: dict[int, tuple[SceneModel, torch.Tensor]] = {}

    def get(self, model: SceneModel, key: int, x: torch.Tensor, view: int = 0) -> torch.Tensor:
        """F_bg [G, C] of ``model`` at x [G, D] in ``view``, for the points ``key`` names."""
        cached = self._cached.get(key)
        if cached is None or cached[0] is not model:
            with torch.no_grad():
                cached = (model, model.background_colour(x, view))
            self._cached[key] = cached
        return cached[1]


@dataclass
class ImageTarget:
    """An image of ``view`` at the model's working resolution: float [C, H, W] in [0, 1], its anchors
    [N, anchor_dim] and its objects' search windows [N, 2, 2] (:func:`object_windows`; None: the whole
    image for every object)."""

    image: torch.Tensor
    anchors: torch.Tensor | None = None
    view: int = 0
    windows: torch.Tensor | None = None
    _backgrounds: BackgroundCache = field(default_factory=BackgroundCache, repr=False, compare=False)

    def background(self, model: SceneModel, stride: int) -> torch.Tensor:
        """F_bg [G, C] of ``model`` on this image's grid at ``stride`` (:class:`BackgroundCache`)."""
        _, h, w = self.image.shape
        return self._backgrounds.get(model, stride, pixel_grid(h // stride, w // stride), self.view)

    def scorer(self, model: SceneModel, stride: int, placed: dict[int, torch.Tensor]) -> GridScorer:
        return GridScorer(model, self.image, stride, placed, self.view, self.windows,
                          self.background(model, stride))

    def composition_errors(self, model: SceneModel, z: torch.Tensor) -> torch.Tensor:
        """MSE [L] of the full composition at states z [L, N, state_dim] against the image (with
        windows, each object inside its window only)."""
        c, h, w = self.image.shape
        if self.windows is not None:
            return windowed_composition_errors(model, pixel_grid(h, w), self.image.reshape(c, -1).T, z,
                                               self.view, self.windows, self.background(model, 1))
        with torch.no_grad():
            grid = pixel_grid(h, w).expand(z.shape[0], -1, -1)
            image, _ = model.compose(grid, z, view=self.view)  # [L, G, C]
        return ((image - self.image.reshape(c, -1).T) ** 2).mean(dim=(1, 2))


class ViewsScorer:
    """The mean error over the scorers of a scene's views."""

    def __init__(self, scorers: list[GridScorer]) -> None:
        self.scorers = scorers

    def errors(self, model: SceneModel, i: int, z: torch.Tensor, sigma: float) -> torch.Tensor:
        """MSE [P], the mean over the views of each view's :meth:`GridScorer.errors`."""
        return torch.stack([s.errors(model, i, z, sigma) for s in self.scorers]).mean(dim=0)


@dataclass
class ViewsTarget:
    """One scene seen by V cameras: an :class:`ImageTarget` per view, all with the scene's anchors
    (every view's box centres and features). Its errors are the views' mean."""

    views: list[ImageTarget]

    @property
    def anchors(self) -> torch.Tensor | None:
        return self.views[0].anchors

    def scorer(self, model: SceneModel, stride: int, placed: dict[int, torch.Tensor]) -> ViewsScorer:
        return ViewsScorer([t.scorer(model, stride, placed) for t in self.views])

    def composition_errors(self, model: SceneModel, z: torch.Tensor) -> torch.Tensor:
        """MSE [L], the mean over the views of each view's composition error."""
        return torch.stack([t.composition_errors(model, z) for t in self.views]).mean(dim=0)


def scene_target(images: list[torch.Tensor], anchors: torch.Tensor | None,
                 windows: list[torch.Tensor | None] | None = None) -> ImageTarget | ViewsTarget:
    """The search target of one scene from its views' images [C, H, W] (view 0 first) and, optionally,
    each view's object windows [N, 2, 2]: an :class:`ImageTarget` for one view, a :class:`ViewsTarget`
    for several."""
    windows = windows or [None] * len(images)
    if len(images) == 1:
        return ImageTarget(images[0], anchors, 0, windows[0])
    return ViewsTarget([ImageTarget(image, anchors, v, windows[v]) for v, image in enumerate(images)])


@dataclass
class PointTarget:
    """A target given at sparse points: coordinates [G, D] in [-1, 1] and values [G, C]; anchors
    [N, D] for an anchored volume model (its objects' box centres), else None; its objects' search
    windows [N, 2, D] (:func:`volume_windows`; None: every point for every object); ``every``: where the
    image search strides (scoring and refinement), the scorer takes every ``every``-th point
    (``SearchConfig.point_stride``), a random subset, as the points are drawn in random order."""

    points: torch.Tensor
    values: torch.Tensor
    anchors: torch.Tensor | None = None
    windows: torch.Tensor | None = None
    every: int = 1
    _backgrounds: BackgroundCache = field(default_factory=BackgroundCache, repr=False, compare=False)

    def scorer(self, model: SceneModel, stride: int, placed: dict[int, torch.Tensor]) -> PointScorer:
        """The scorer at the points: every point for ``stride`` 1 (the final errors), else every
        ``every``-th."""
        step = 1 if stride == 1 else self.every
        points = self.points[::step]
        target = PointTarget(points, self.values[::step], self.anchors, self.windows) if step > 1 else self
        return PointScorer(model, target, placed, self._backgrounds.get(model, step, points))

    def composition_errors(self, model: SceneModel, z: torch.Tensor) -> torch.Tensor:
        """MSE [L] of the full composition at states z [L, N, state_dim] at the points (with windows,
        each object inside its window only)."""
        if self.windows is not None:
            return windowed_composition_errors(model, self.points, self.values, z, 0, self.windows,
                                               self._backgrounds.get(model, 0, self.points))
        with torch.no_grad():
            values, _ = model.compose(self.points.expand(z.shape[0], -1, -1), z)  # [L, G, C]
        return ((values - self.values) ** 2).mean(dim=(1, 2))


def volume_grid(shape: tuple[int, int, int]) -> torch.Tensor:
    """Voxel-centre coordinates [X * Y * Z, 3] (x, y, z) in [-1, 1], row-major over [X, Y, Z]."""
    axes = [(torch.arange(n, dtype=torch.float32) * 2 + 1) / n - 1 for n in shape]
    return torch.stack(torch.meshgrid(*axes, indexing="ij"), dim=-1).reshape(-1, 3)


def surface_band(occupancy: np.ndarray, band: int) -> np.ndarray:
    """bool [X, Y, Z]: voxels within ``band`` voxels of the occupied surface, on either side."""
    occupancy = np.asarray(occupancy, bool)
    grown = ndimage.binary_dilation(occupancy, iterations=band)
    shrunk = ndimage.binary_erosion(occupancy, iterations=band, border_value=1)
    return grown & ~shrunk


def volume_windows(masks: np.ndarray, margin: float) -> torch.Tensor:
    """Each object's search window [N, 2, 3] in a volume ((x, y, z) corners in [-1, 1]): its mask's box
    (masks bool [N, X, Y, Z]) grown by :func:`grown_windows`."""
    centres, half = box_extents(np.asarray(masks, bool)[None])  # [1, N, 3] each
    return grown_windows(centres[0] - half[0], centres[0] + half[0], margin, 2.0 / min(masks.shape[1:]))


def volume_target(occupancy: np.ndarray, config: SearchConfig, seed: int = 0,
                  anchors: torch.Tensor | None = None, masks: np.ndarray | None = None) -> PointTarget:
    """The sparse points Algorithm 1 scores a volume bool [X, Y, Z] on (deterministic for ``seed``).

    ``config.surface_points`` voxel centres within ``config.surface_band`` voxels of the occupied
    surfaces and ``config.free_points`` uniform ones, with their occupancy (0 or 1); ``anchors``
    [N, 3]: an anchored model's box centres.
    """
    occupancy = np.asarray(occupancy, bool)
    rng = np.random.default_rng(seed)
    band = np.flatnonzero(surface_band(occupancy, config.surface_band))
    if band.size == 0:
        band = np.arange(occupancy.size)
    picks = [rng.choice(band, min(config.surface_points, band.size), replace=False)]
    if config.free_points:
        picks.append(rng.choice(occupancy.size, min(config.free_points, occupancy.size), replace=False))
    idx = torch.from_numpy(np.concatenate(picks))
    grid = volume_grid(occupancy.shape)
    windows = None
    if config.window_margin is not None and masks is not None:  # the caller checked the model (windowed)
        windows = volume_windows(masks, config.window_margin)
    return PointTarget(grid[idx],
                       torch.from_numpy(occupancy.reshape(-1)[idx.numpy()].astype(np.float32))[:, None],
                       anchors, windows, config.point_stride)


def image_targets(model: SceneModel, inputs: SceneInputs, config: SearchConfig | None = None
                  ) -> tuple[list[ImageTarget | ViewsTarget], list[np.ndarray]]:
    """Per training scene its working-resolution target (:func:`scene_target`, every view; anchored:
    with the box centres of its masks; with ``config.window_margin``, each view's object windows from
    its masks) and the masks [N, H, W] of view 0 that order its objects."""
    if inputs.num_views != model.num_views:
        raise LangcompoError(f"this scene model sees {model.num_views} view(s), its inputs hold "
                             f"{inputs.num_views}")
    data = prepare(inputs, tuple(model.config.image_size))
    anchors = data.anchors(model.config) if model.config.anchored else [None] * data.num_demos
    every = [data, *data.views]

    def windows(j: int) -> list[torch.Tensor | None] | None:
        if config is None or not windowed(model, config):
            return None
        return [object_windows(d.masks[j].numpy(), config) for d in every]

    return ([scene_target([d.images[j] for d in every], anchors[j], windows(j))
             for j in range(data.num_demos)], [data.masks[j].numpy() for j in range(data.num_demos)])


def training_targets(
    model: SceneModel, inputs: SceneInputs | VolumeInputs, config: SearchConfig, seed: int
) -> tuple[list[SearchTarget], list[np.ndarray]]:
    """Per training instance the search target and the masks that order its objects.

    The model's output says what it was trained on: an occupancy model on volumes
    (:class:`~langcompo.scene.volume.VolumeInputs`), searched on a :class:`PointTarget` sampled
    near the occupied surfaces (deterministic for ``seed`` and the instance index); a colour model
    on images, searched on its working-resolution :class:`ImageTarget`. An anchored model's
    targets hold the anchors it was trained with, and windows from the masks when
    ``config.window_margin`` is set.
    """
    if model.config.output == "occupancy":
        anchors = model.train_anchors if model.config.anchored else [None] * len(inputs.occupancy)
        masks = inputs.masks if windowed(model, config) else [None] * len(inputs.occupancy)
        targets = [volume_target(occ, config, seed + j, anchors[j], masks[j])
                   for j, occ in enumerate(inputs.occupancy)]
        return targets, [np.asarray(m) for m in inputs.masks]
    return image_targets(model, inputs, config)
