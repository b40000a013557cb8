"""Latent search (Algorithm 1), corner sets and latent relabeling (Sec. IV-C), inference (Sec. IV-F).

Algorithm 1 for object i of an image: sample P Dirichlet weight vectors over the corner set C^i,
score each convex combination by the reconstruction error of the *whole* image (a window around
the object fails: a misplaced object costs more than a missing one, so the search pushes it
out), refine the best L' by gradient descent, keep those with E < lambda * E_min, at most L.

Design choices, measured on the synthetic scenes (prototype notes 3, 4, 6 and bench/scene.py):
- Scoring and refinement compare Gaussian-blurred images (sigma ``blur_sigma`` px, annealed to 0
  during refinement): the basin of a sharp edge is only ~3 px wide.
- Scoring and refinement run on a ``stride``-subsampled pixel grid against the area-downsampled
  image (the blur makes that lossless enough); the final errors use the full working grid.
- Refinement moves the latents themselves (Algorithm 1, line 6): refining only the convex weights
  kept the square's held-out mask IoU at ~0.7 (the hull of a few corners does not hold every
  size and position exactly), refining the latents reached ~0.9. The reported convex weights are
  those of the nearest point of the corner hull to each refined latent.
- Objects are searched in sequence, larger first; each one found joins the composition (its
  logits and colours are cached) before the next is searched.
E is the mean squared error per pixel and channel; lambda thresholds E, not its square root.

Volumes (occupancy models, :mod:`langcompo.scene.volume`) are searched the same way on a
:class:`PointTarget`: sparse voxel centres near the target's occupied surfaces and in free space
with their occupancy, scored unblurred (E: MSE of the occupancy probability).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from langcompo.errors import LangcompoError
from langcompo.scene.config import SearchConfig
from langcompo.scene.data import prepare, resize_image, resize_masks
from langcompo.scene.model import SceneModel, pixel_grid
from langcompo.types import Latents, SceneInputs


@dataclass
class SearchResult:
    """Search on one image.

    latents [L, N, d_z] best-first; errors [L] (MSE of the full composition at the working
    resolution); weights: per object [L, C_i] convex weights over its corner set; reconstruction
    [H, W, C] and masks [N, H, W] of the best candidate at the input size; seconds [N] per object
    (slot order); order: the slots in the order they were searched.
    """

    latents: np.ndarray
    errors: np.ndarray
    weights: list[np.ndarray]
    reconstruction: np.ndarray
    masks: np.ndarray
    seconds: np.ndarray
    order: list[int]


@dataclass
class PointTarget:
    """A target given at sparse points: coordinates [G, D] in [-1, 1] and values [G, C]."""

    points: torch.Tensor
    values: torch.Tensor


def psnr(mse: np.ndarray | float) -> np.ndarray:
    """PSNR in dB of images in [0, 1] from their MSE."""
    return -10.0 * np.log10(np.maximum(np.asarray(mse, dtype=np.float64), 1e-10))


def gaussian_blur(images: torch.Tensor, sigma: float) -> torch.Tensor:
    """Separable Gaussian blur of [B, C, H, W] with reflected borders; identity for sigma < 0.3."""
    if sigma < 0.3:
        return images
    radius = min(int(np.ceil(3 * sigma)), images.shape[-1] - 1, images.shape[-2] - 1)
    t = torch.arange(-radius, radius + 1, dtype=torch.float32)
    kernel = torch.exp(-0.5 * (t / sigma) ** 2)
    kernel = kernel / kernel.sum()
    c = images.shape[1]
    out = F.pad(images, (radius, radius, 0, 0), mode="reflect")
    out = F.conv2d(out, kernel.view(1, 1, 1, -1).expand(c, 1, 1, -1), groups=c)
    out = F.pad(out, (0, 0, radius, radius), mode="reflect")
    return F.conv2d(out, kernel.view(1, 1, -1, 1).expand(c, 1, -1, 1), groups=c)


def project_simplex(v: torch.Tensor) -> torch.Tensor:
    """Euclidean projection of each row of v [B, C] onto the probability simplex (Duchi et al. 2008)."""
    u, _ = torch.sort(v, dim=1, descending=True)
    css = u.cumsum(dim=1) - 1
    idx = torch.arange(1, v.shape[1] + 1, dtype=v.dtype)
    rho = ((u - css / idx) > 0).sum(dim=1, keepdim=True)  # [B, 1]
    theta = css.gather(1, rho - 1) / rho
    return (v - theta).clamp_min(0)


def convex_weights(z: torch.Tensor, corners: torch.Tensor, steps: int = 200) -> torch.Tensor:
    """Convex weights [B, C] whose combination of ``corners`` [C, d_z] is nearest to each z [B, d_z].

    Projected gradient descent on ||alpha C - z||^2 with step 1 / ||C C^T||_2 (a convex problem).
    """
    gram = corners @ corners.T  # [C, C]
    step = 1.0 / float(torch.linalg.matrix_norm(gram, ord=2).clamp_min(1e-8))
    alpha = torch.full((z.shape[0], corners.shape[0]), 1.0 / corners.shape[0])
    zc = z @ corners.T  # [B, C]
    for _ in range(steps):
        alpha = project_simplex(alpha - step * (alpha @ gram - zc))
    return alpha


class _Context:
    """The composition at fixed coordinates x [G, D] without the object being searched.

    Background and already-placed objects are evaluated once; :meth:`values` adds object i at
    P candidate latents. Shared by the pixel-grid and the point scorers.
    """

    def __init__(self, model: SceneModel, x: torch.Tensor, placed: dict[int, torch.Tensor]):
        self.x = x  # [G, D]
        with torch.no_grad():
            logits = [model.background_logit.expand(x.shape[0])]
            colours = [model.background_colour(x)]
            for j, z in placed.items():
                colour, logit, _ = model.experts[j](x, z)
                logits.append(logit)
                colours.append(colour)
        self.ctx_logits = torch.stack(logits, dim=-1)  # [G, n + 1]
        self.ctx_colours = torch.stack(colours, dim=-2)  # [G, n + 1, C]

    def values(self, model: SceneModel, i: int, z: torch.Tensor) -> torch.Tensor:
        """Composition with object i at each of z [P, d_z] added: values [P, G, C]."""
        p = z.shape[0]
        colour, logit, _ = model.experts[i](self.x.expand(p, -1, -1), z)  # [P, G, C], [P, G]
        logits = torch.cat([self.ctx_logits.expand(p, -1, -1), logit[..., None]], dim=-1)  # [P, G, n + 2]
        colours = torch.cat([self.ctx_colours.expand(p, -1, -1, -1), colour[:, :, None]], dim=-2)
        return (torch.softmax(logits, dim=-1)[..., None] * colours).sum(dim=-2)


class _Points(_Context):
    """The :class:`_Grid` interface on a :class:`PointTarget`: the composition at its points."""

    def __init__(self, model: SceneModel, target: PointTarget, placed: dict[int, torch.Tensor]):
        super().__init__(model, target.points, placed)
        self.target = target.values  # [G, C]

    def render(self, model: SceneModel, i: int, z: torch.Tensor) -> torch.Tensor:
        """Composition with object i at each of z [P, d_z] added: values [P, G, C]."""
        return self.values(model, i, z)

    def errors(self, model: SceneModel, i: int, z: torch.Tensor, sigma: float) -> torch.Tensor:
        """MSE [P] at the points (``sigma`` is ignored: points are not blurred)."""
        return ((self.render(model, i, z) - self.target) ** 2).mean(dim=(1, 2))


def _scorer(model: SceneModel, target, stride: int, placed: dict[int, torch.Tensor]):
    """A _Grid on an image target [C, H, W], a _Points on a :class:`PointTarget` (stride unused)."""
    if isinstance(target, PointTarget):
        return _Points(model, target, placed)
    return _Grid(model, target, stride, placed)


def composition_errors(model: SceneModel, target, z: torch.Tensor) -> torch.Tensor:
    """MSE [L] of the full composition at latents z [L, N, d_z] against an image [C, H, W] or points."""
    with torch.no_grad():
        if isinstance(target, PointTarget):
            values, _ = model.compose(target.points.expand(z.shape[0], -1, -1), z)  # [L, G, C]
            return ((values - target.values) ** 2).mean(dim=(1, 2))
        c, h, w = target.shape
        image, _ = model.compose(pixel_grid(h, w).expand(z.shape[0], -1, -1), z)  # [L, G, C]
        return ((image - target.reshape(c, -1).T) ** 2).mean(dim=(1, 2))


class _Grid(_Context):
    """One pixel grid (full or strided) with the target image and the cached composition context."""

    def __init__(self, model: SceneModel, target: torch.Tensor, stride: int, placed: dict[int, torch.Tensor]):
        _, h, w = target.shape
        self.h, self.w = h // stride, w // stride
        super().__init__(model, pixel_grid(self.h, self.w), placed)
        self.target = target[None] if stride == 1 else F.adaptive_avg_pool2d(target[None], (self.h, self.w))

    def render(self, model: SceneModel, i: int, z: torch.Tensor) -> torch.Tensor:
        """Composition with object i at each of z [P, d_z] added: images [P, C, h, w]."""
        image = self.values(model, i, z)  # [P, G, C]
        return image.transpose(1, 2).reshape(z.shape[0], -1, self.h, self.w)

    def errors(self, model: SceneModel, i: int, z: torch.Tensor, sigma: float) -> torch.Tensor:
        """MSE [P] between the blurred target and the blurred compositions (sigma in grid pixels)."""
        diff = gaussian_blur(self.render(model, i, z), sigma) - gaussian_blur(self.target, sigma)
        return (diff**2).mean(dim=(1, 2, 3))


def latent_search(
    model: SceneModel,
    target: torch.Tensor,
    i: int,
    corners: np.ndarray,
    config: SearchConfig,
    rng: np.random.Generator,
    placed: dict[int, torch.Tensor] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Algorithm 1 for object ``i`` of ``target`` [C, H, W] (working resolution) or a :class:`PointTarget`.

    ``placed`` maps already-found objects to their latents [d_z]; they are part of the
    composition. Returns latents [L_i, d_z], weights [L_i, |C^i|], errors [L_i], best first.
    """
    placed = placed or {}
    cs = torch.as_tensor(corners, dtype=torch.float32)  # [C, d_z]
    # Lines 1-4: P Dirichlet weight vectors, scored on the blurred, strided full image.
    alphas = torch.as_tensor(
        rng.dirichlet(np.full(len(cs), config.concentration), config.num_samples), dtype=torch.float32
    )
    alphas = torch.cat([torch.eye(len(cs)), alphas])  # the corners themselves are candidates too
    score = _scorer(model, target, config.score_stride, placed)
    points = isinstance(target, PointTarget)
    with torch.no_grad():
        e = score.errors(model, i, alphas @ cs, config.blur_sigma / config.score_stride)
    # Line 5: top-L' preselection.
    top = torch.argsort(e)[: config.preselect]
    # Line 6: gradient refinement of the latents (or of their convex weights) while the blur anneals to 0.
    on_hull = config.refine_space == "weights"
    param = (alphas[top].clamp_min(1e-6).log() if on_hull else alphas[top] @ cs).requires_grad_(True)  # [L', |C|] or [L', d_z]
    latents = (lambda: torch.softmax(param, dim=1) @ cs) if on_hull else (lambda: param)  # noqa: E731
    if config.refine_steps > 0:
        refine = (
            score
            if points or config.refine_stride == config.score_stride
            else _Grid(model, target, config.refine_stride, placed)
        )
        opt = torch.optim.Adam([param], lr=config.refine_lr)
        for step in range(config.refine_steps):
            sigma = config.blur_sigma * (1 - step / config.refine_steps) / config.refine_stride
            loss = refine.errors(model, i, latents(), sigma).sum()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
    # Lines 7-8: sharp full-resolution errors, keep E < lambda * E_min, at most L.
    z = latents().detach()
    with torch.no_grad():
        final = (score if points else _Grid(model, target, 1, placed)).errors(model, i, z, 0.0)
    order = torch.argsort(final)
    keep = order[final[order] < config.threshold * final[order[0]]][: config.max_candidates]
    keep = order[:1] if keep.numel() == 0 else keep
    return z[keep].numpy(), convex_weights(z[keep], cs).numpy(), final[keep].numpy()


def _search_prepared(
    model: SceneModel,
    target: torch.Tensor,
    corners: list[np.ndarray],
    config: SearchConfig,
    order: list[int],
    rng,
):
    """Sequential search on a working-resolution target [C, H, W] or points; see :func:`search`."""
    placed: dict[int, torch.Tensor] = {}
    found: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    seconds = np.zeros(model.num_objects)
    for i in order:
        began = time.perf_counter()
        found[i] = latent_search(model, target, i, corners[i], config, rng, placed)
        placed[i] = torch.as_tensor(found[i][0][0])
        seconds[i] = time.perf_counter() - began
    # Combine per-object candidates into L joint candidates (cycling through each object's kept
    # ones, so every candidate is a valid alternative), then rank them by the full composition.
    count = max(len(found[i][0]) for i in order)
    pick = [[l % len(found[i][0]) for i in range(model.num_objects)] for l in range(count)]
    z = np.stack([[found[i][0][p[i]] for i in range(model.num_objects)] for p in pick]).astype(np.float32)
    errors = composition_errors(model, target, torch.as_tensor(z)).numpy()
    rank = np.argsort(errors, kind="stable")
    weights = [np.stack([found[i][1][pick[r][i]] for r in rank]) for i in range(model.num_objects)]
    return z[rank], errors[rank], weights, seconds


def _order(model: SceneModel, masks_hint: np.ndarray | None) -> list[int]:
    """Slots larger first: by the hint's mask areas if given, else by the mean training mask area."""
    area = (
        masks_hint.reshape(masks_hint.shape[0], -1).mean(axis=1)
        if masks_hint is not None
        else model.object_area.numpy()
    )
    return [int(i) for i in np.argsort(-np.asarray(area), kind="stable")]


def search(
    model: SceneModel,
    image: np.ndarray,
    corners: list[np.ndarray],
    config: SearchConfig | None = None,
    masks_hint: np.ndarray | None = None,
    seed: int = 0,
) -> SearchResult:
    """Latents of a new image [H, W, 3] in [0, 1] (Sec. IV-F): objects in sequence, larger first.

    ``masks_hint`` bool [N, H, W] (e.g. from the segmenter) only sets the order; scoring always
    uses the whole image. Deterministic for ``seed``.
    """
    config = config or SearchConfig()
    size = tuple(model.config.image_size)
    target = torch.from_numpy(resize_image(image, size)).permute(2, 0, 1).contiguous()  # [C, h, w]
    hint = resize_masks(masks_hint, size) if masks_hint is not None else None
    order = _order(model, hint)
    z, errors, weights, seconds = _search_prepared(
        model, target, corners, config, order, np.random.default_rng(seed)
    )
    recon, masks = model.render(torch.as_tensor(z[0]), image.shape[:2])
    return SearchResult(z, errors, weights, recon.numpy(), masks.numpy(), seconds, order)


def _training_targets(model: SceneModel, inputs, config: SearchConfig, seed: int) -> tuple[list, list[np.ndarray]]:
    """Per training instance the search target and the masks that order its objects.

    Images: the working-resolution image [C, H, W]. Volumes: a :class:`PointTarget` sampled near
    the occupied surfaces (deterministic for ``seed`` and the instance index).
    """
    if hasattr(inputs, "occupancy"):
        from langcompo.scene.volume import volume_target

        targets = [volume_target(occ, config, seed + j) for j, occ in enumerate(inputs.occupancy)]
        return targets, [np.asarray(m) for m in inputs.masks]
    data = prepare(inputs, tuple(model.config.image_size))
    return [data.images[j] for j in range(data.num_demos)], [data.masks[j].numpy() for j in range(data.num_demos)]


def _hull_samples(
    corners: np.ndarray, count: int, concentration: float, rng: np.random.Generator
) -> np.ndarray:
    """The corners and ``count`` Dirichlet convex combinations of them: [C + count, d_z]."""
    alphas = rng.dirichlet(np.full(len(corners), concentration), count)
    return np.concatenate([corners, alphas @ corners])


def find_corner_sets(
    model: SceneModel, inputs: SceneInputs, config: SearchConfig | None = None, seed: int = 0
) -> list[np.ndarray]:
    """Corner sets C^i [C_i, d_z] per object, grown as in Sec. IV-C.

    Start from the two most distant trained latents (then farthest-point up to ``min_corners``);
    search every training instance with Algorithm 1 (the other objects at their trained latents);
    while some instance is not reconstructed within ``corner_tolerance_db`` of its trained PSNR,
    add the failing trained latent farthest from the hull samples, up to ``max_corners``.
    """
    config = config or SearchConfig()
    if inputs.masks.shape[0] < 2:
        raise LangcompoError("corner sets need at least two training images")
    rng = np.random.default_rng(seed)
    latents = model.latents.detach()  # [K, N, d_z]
    targets, _ = _training_targets(model, inputs, config, seed)
    k = len(targets)
    trained = psnr(np.array([float(composition_errors(model, t, latents[j : j + 1])[0]) for j, t in enumerate(targets)]))
    result = []
    for i in range(model.num_objects):
        z = latents[:, i].numpy()  # [K, d_z]
        dist = np.linalg.norm(z[:, None] - z[None], axis=-1)
        chosen = list(np.unravel_index(np.argmax(dist), dist.shape))
        while len(chosen) < min(config.min_corners, k):
            chosen.append(int(np.argmax(dist[:, chosen].min(axis=1))))
        pending = [j for j in range(k) if j not in chosen]
        while pending and len(chosen) < min(config.max_corners, k):
            failing = []
            for j in pending:
                placed = {o: latents[j, o] for o in range(model.num_objects) if o != i}
                _, _, errors = latent_search(model, targets[j], i, z[chosen], config, rng, placed)
                if psnr(errors[0]) < trained[j] - config.corner_tolerance_db:
                    failing.append(j)
            if not failing:
                break
            hull = _hull_samples(z[chosen], config.num_samples, config.concentration, rng)
            gap = np.linalg.norm(z[failing][:, None] - hull[None], axis=-1).min(axis=1)
            chosen.append(failing[int(np.argmax(gap))])
            pending = [j for j in failing if j != chosen[-1]]
        result.append(z[chosen].copy())
    return result


def relabel(
    model: SceneModel,
    inputs: SceneInputs,
    corners: list[np.ndarray],
    config: SearchConfig | None = None,
    seed: int = 0,
) -> Latents:
    """Latent relabeling (Sec. IV-C): the search on every training image, K x L candidates.

    The search is ``config.for_relabel()`` (L = ``relabel_candidates``, else ``max_candidates``).
    Each image gets exactly L candidates [L, N, d_z]: where Algorithm 1 kept fewer, the kept ones
    repeat (cycled), so the motion model sees each valid alternative.
    """
    config = (config or SearchConfig()).for_relabel()
    rng = np.random.default_rng(seed)
    targets, masks = _training_targets(model, inputs, config, seed)
    zs, errs = [], []
    for j, target in enumerate(targets):
        order = _order(model, masks[j])
        z, errors, _, _ = _search_prepared(model, target, corners, config, order, rng)
        take = np.arange(config.max_candidates) % len(z)
        zs.append(z[take])
        errs.append(errors[take])
    return Latents(z=np.stack(zs).astype(np.float32), errors=np.stack(errs).astype(np.float32))
