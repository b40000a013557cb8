"""Latent search (Algorithm 1), corner sets and latent relabeling (Sec. IV-C), inference (Sec. IV-F).

Algorithm 1 for object i of an image: sample P Dirichlet weight vectors over the corner set C^i,
score each convex combination by the reconstruction error of the *whole* image (a window around
the object fails: a misplaced object costs more than a missing one, so the search pushes it
out), refine the best L' by gradient descent, keep those with E < lambda * E_min, at most L.

Design choices (the synthetic scenes of bench/scene.py, BENCHMARKS.md "Scene model"):
- Scoring and refinement compare Gaussian-blurred images (sigma ``blur_sigma`` px, annealed to 0
  during refinement): the basin of a sharp edge is only ~3 px wide.
- Scoring and refinement run on a ``stride``-subsampled pixel grid against the area-downsampled
  image (the blur makes that lossless enough); the final errors use the full working grid.
- Refinement moves the latents themselves (Algorithm 1, line 6) in 2-D: the hull of a few corners
  does not hold every size and position exactly, and refining only the convex weights does worse
  there (``SearchConfig.refine_space``; the 3-D runs refine the weights: BENCHMARKS.md, Design
  evidence, "box_in_drawer"). The reported convex weights are those of the nearest point of the
  corner hull to each refined latent.
- Objects are searched in sequence, larger first; each one found joins the composition (its
  logits and colours are cached) before the next is searched.
E is the mean squared error per pixel and channel; lambda thresholds E, not its square root.

Volumes (occupancy models, :mod:`langcompo.scene.volume`) are searched the same way on a
:class:`~langcompo.scene.targets.PointTarget`: sparse voxel centres near the target's occupied
surfaces and in free space with their occupancy, scored unblurred (E: MSE of the occupancy
probability). The targets and their scorers are in :mod:`langcompo.scene.targets`.

An anchored model (``SceneModelConfig.anchored``) searches only z_i: the anchor a_i of each object is
the box centre of its mask in the searched image (the training masks in relabeling, the perceived
masks at inference), and the search returns states [z_i, a_i] (:attr:`SceneModel.state_dim`); with
mask features (``anchor_extent``, ``anchor_shape``) [z_i, a_i, f_i], the features given with the image
(the training inputs' in relabeling). An anchored volume's anchors are its objects' 3-D box
centres (the slot boxes of the searched scan). Where the motion model reads only those anchors,
:func:`trained_latents` stands in for relabeling: every candidate of an image would carry the same.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import partial
from typing import TypeVar

import numpy as np
import torch
from scipy.optimize import nnls

from langcompo.errors import LangcompoError
from langcompo.scene.config import SearchConfig
from langcompo.scene.data import box_centres, compose_anchors, resize_image, resize_masks
from langcompo.scene.model import SceneModel
from langcompo.scene.targets import (
    Scorer,
    SearchTarget,
    object_windows,
    scene_target,
    training_targets,
    windowed,
)
from langcompo.types import Latents, SceneInputs

Item = TypeVar("Item")
Out = TypeVar("Out")


@dataclass
class SearchResult:
    """Search on one image.

    latents [L, N, state_dim] best-first (states: [z_i, a_i] for an anchored model, else z_i);
    errors [L] (MSE of the full composition at the working resolution); weights: per object [L, C_i]
    convex weights over its corner set; reconstruction [H, W, C] and masks [N, H, W] of the best
    candidate at the input size (view 0); seconds [N] per object (slot order); order: the slots in
    the order they were searched; views: the further views' (reconstruction, masks) of the best
    candidate, views 1 .. V-1 of a multi-view model.
    """

    latents: np.ndarray
    errors: np.ndarray
    weights: list[np.ndarray]
    reconstruction: np.ndarray
    masks: np.ndarray
    seconds: np.ndarray
    order: list[int]
    views: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)


def psnr(mse: np.ndarray | float) -> np.ndarray:
    """PSNR in dB of images in [0, 1] from their MSE."""
    return -10.0 * np.log10(np.maximum(np.asarray(mse, dtype=np.float64), 1e-10))


def convex_weights(z: torch.Tensor, corners: torch.Tensor) -> torch.Tensor:
    """Convex weights [B, C] whose combination of ``corners`` [C, d_z] is nearest to each z [B, d_z].

    A non-negative least-squares solve (Lawson-Hanson, ``scipy.optimize.nnls``) of
    ``[C^T; w 1^T] alpha = [z; w]``: the heavily weighted row of ones holds the weights' sum at 1
    (to about 1 / w^2), then the weights are normalised. Exact up to that sum, where projected
    gradient descent on ill-conditioned corner sets stays far from the optimum after hundreds of steps.
    """
    cs = corners.double().numpy()  # [C, d_z]
    w = 1e3 * max(1.0, float(np.abs(cs).max()))
    system = np.vstack([cs.T, np.full((1, len(cs)), w)])  # [d_z + 1, C]
    alphas = np.stack([nnls(system, np.append(zb, w))[0] for zb in z.double().numpy()])  # [B, C]
    alphas /= np.maximum(alphas.sum(axis=1, keepdims=True), 1e-12)
    return torch.from_numpy(alphas.astype(np.float32))


def latent_search(
    model: SceneModel,
    target: SearchTarget,
    i: int,
    corners: np.ndarray,
    config: SearchConfig,
    rng: np.random.Generator,
    placed: dict[int, torch.Tensor] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Algorithm 1 for object ``i`` of ``target`` (an image at the working resolution or points).

    ``placed`` maps already-found objects to their states [state_dim]; they are part of the
    composition. Returns states [L_i, state_dim], weights [L_i, |C^i|], errors [L_i], best first.
    """
    placed = placed or {}
    cs = torch.as_tensor(corners, dtype=torch.float32)  # [C, d_z]
    anchor = None if target.anchors is None else target.anchors[i]  # [anchor_dim], fixed: z_i is searched

    def state(z: torch.Tensor) -> torch.Tensor:  # [P, d_z] -> [P, state_dim]
        return model.state(z, anchor)

    # Lines 1-4: P Dirichlet weight vectors, scored on the blurred, strided full image.
    alphas = torch.as_tensor(
        rng.dirichlet(np.full(len(cs), config.concentration), config.num_samples), dtype=torch.float32
    )
    alphas = torch.cat([torch.eye(len(cs)), alphas])  # the corners themselves are candidates too
    scorers: dict[int, Scorer] = {}

    def scorer(stride: int) -> Scorer:  # the composition context is evaluated once per stride
        if stride not in scorers:
            scorers[stride] = target.scorer(model, stride, placed)
        return scorers[stride]

    with model.frozen():
        with torch.no_grad():
            e = scorer(config.score_stride).errors(model, i, state(alphas @ cs),
                                                   config.blur_sigma / config.score_stride)
        # Line 5: top-L' preselection.
        top = torch.argsort(e)[: config.preselect]
        # Line 6: gradient refinement of the latents (or of their convex weights) while the blur anneals
        # to 0.
        on_hull = config.refine_space == "weights"
        # [L', |C|] or [L', d_z]
        param = (alphas[top].clamp_min(1e-6).log() if on_hull else alphas[top] @ cs).requires_grad_(True)
        latents = (lambda: torch.softmax(param, dim=1) @ cs) if on_hull else (lambda: param)  # noqa: E731
        if config.refine_steps > 0:
            opt = torch.optim.Adam([param], lr=config.refine_lr)
            for step in range(config.refine_steps):
                sigma = config.blur_sigma * (1 - step / config.refine_steps) / config.refine_stride
                loss = scorer(config.refine_stride).errors(model, i, state(latents()), sigma).sum()
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
        # Lines 7-8: sharp full-resolution errors, keep E < lambda * E_min, at most L.
        z = latents().detach()
        with torch.no_grad():
            final = scorer(1).errors(model, i, state(z), 0.0)
    order = torch.argsort(final)
    keep = order[final[order] < config.threshold * final[order[0]]][: config.max_candidates]
    keep = order[:1] if keep.numel() == 0 else keep
    return state(z[keep]).numpy(), convex_weights(z[keep], cs).numpy(), final[keep].numpy()


def search_target(
    model: SceneModel,
    target: SearchTarget,
    corners: list[np.ndarray],
    config: SearchConfig,
    order: list[int],
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], np.ndarray]:
    """Sequential search of every object of ``target`` in ``order``; see :func:`search`.

    Returns states [L, N, state_dim] and errors [L] best first, per object its convex weights [L, C_i]
    and the seconds [N] each object took.
    """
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
    errors = target.composition_errors(model, torch.as_tensor(z)).numpy()
    rank = np.argsort(errors, kind="stable")
    weights = [np.stack([found[i][1][pick[r][i]] for r in rank]) for i in range(model.num_objects)]
    return z[rank], errors[rank], weights, seconds


def search_order(model: SceneModel, masks_hint: np.ndarray | None) -> list[int]:
    """Slots larger first: by the hint's mask areas if given, else by the mean training mask area."""
    area = (
        masks_hint.reshape(masks_hint.shape[0], -1).mean(axis=1)
        if masks_hint is not None
        else model.object_area.numpy()
    )
    return [int(i) for i in np.argsort(-np.asarray(area), kind="stable")]


@dataclass
class SceneView:
    """A further view of the searched scene: image [H, W, 3] in [0, 1], masks_hint bool [N, H, W] and
    features [N, F] as :func:`search` takes them for view 0."""

    image: np.ndarray
    masks_hint: np.ndarray | None = None
    features: np.ndarray | None = None


def search(
    model: SceneModel,
    image: np.ndarray,
    corners: list[np.ndarray],
    config: SearchConfig | None = None,
    masks_hint: np.ndarray | None = None,
    seed: int = 0,
    features: np.ndarray | None = None,
    views: list[SceneView] | None = None,
) -> SearchResult:
    """Latents of a new image [H, W, 3] in [0, 1] (Sec. IV-F): objects in sequence, larger first,
    and the best candidate rendered at the input size (:func:`render_views`).

    ``masks_hint`` bool [N, H, W] (e.g. from the segmenter) sets the order and, for an anchored
    model (which requires it), the anchors: its box centres at the working resolution. ``features``
    [N, F] are the objects' mask features a model's anchors also hold (``anchor_extent``,
    ``anchor_shape``: as its training inputs', :func:`~langcompo.scene.data.mask_features` of the
    perceived masks). A multi-view model takes its further views in ``views`` (views 1 .. V-1) and
    scores every view. Scoring always uses the whole image; with ``config.window_margin`` (an anchored
    model), each object's expert is evaluated inside its hint's grown box only
    (:func:`~langcompo.scene.targets.object_windows`). Deterministic for ``seed``.
    """
    every = [SceneView(image, masks_hint, features), *(views or [])]
    found = search_latents(model, every, corners, config, seed)
    return render_views(model, found, [v.image.shape[:2] for v in every])


@dataclass
class Found:
    """What :func:`search_latents` finds: states [L, N, state_dim] and errors [L] best first, per object
    its convex weights [L, C_i], the seconds [N] each object took and the search order."""

    latents: np.ndarray
    errors: np.ndarray
    weights: list[np.ndarray]
    seconds: np.ndarray
    order: list[int]


def search_latents(
    model: SceneModel,
    views: list[SceneView],
    corners: list[np.ndarray],
    config: SearchConfig | None = None,
    seed: int = 0,
) -> Found:
    """The search of :func:`search` on a scene's views (view 0 first), without rendering."""
    config = config or SearchConfig()
    if len(views) != model.num_views:
        raise LangcompoError(f"this scene model was trained on {model.num_views} view(s) of a scene and is "
                             f"given {len(views)} image(s)")
    size = tuple(model.config.image_size)
    hints = [resize_masks(v.masks_hint, size) if v.masks_hint is not None else None for v in views]
    anchors = None
    if model.config.anchored:
        if any(h is None or not h.reshape(len(h), -1).any(axis=1).all() for h in hints):
            raise LangcompoError("an anchored scene model searches with every object's mask (masks_hint) in "
                                 "every view, and a slot's mask is missing or empty")
        anchors = compose_anchors([torch.from_numpy(box_centres(h)) for h in hints],
                                  [v.features for v in views], model.config)  # [N, V (2 + F)]
    windows = [object_windows(h, config) for h in hints] if windowed(model, config) else None
    # per view [C, h, w]
    images = [torch.from_numpy(resize_image(v.image, size)).permute(2, 0, 1).contiguous() for v in views]
    target = scene_target(images, anchors, windows)
    order = search_order(model, hints[0])
    z, errors, weights, seconds = search_target(model, target, corners, config, order,
                                                np.random.default_rng(seed))
    return Found(z, errors, weights, seconds, order)


def render_views(model: SceneModel, found: Found, sizes: list[tuple[int, int]]) -> SearchResult:
    """The search's result with its best candidate rendered in every view at ``sizes`` (view 0 first)."""
    renders = [model.render(torch.as_tensor(found.latents[0]), size, view) for view, size in enumerate(sizes)]
    recon, masks = renders[0]
    return SearchResult(found.latents, found.errors, found.weights, recon.numpy(), masks.numpy(),
                        found.seconds, found.order, [(r.numpy(), m.numpy()) for r, m in renders[1:]])


def _hull_samples(
    corners: np.ndarray, count: int, concentration: float, rng: np.random.Generator
) -> np.ndarray:
    """The corners and ``count`` Dirichlet convex combinations of them: [C + count, d_z]."""
    alphas = rng.dirichlet(np.full(len(corners), concentration), count)
    return np.concatenate([corners, alphas @ corners])


def trained_errors(model: SceneModel, targets: list[SearchTarget], states: torch.Tensor) -> np.ndarray:
    """The composition error [K] of each training target under its trained state, ``states``
    [K, N, state_dim]: what corner sets measure the search against, and what trained latents carry."""
    with torch.no_grad():
        return np.array([float(t.composition_errors(model, states[j : j + 1])[0])
                         for j, t in enumerate(targets)])


def each_image(fn: Callable[[Item], Out], items: Sequence[Item], model: SceneModel) -> list[Out]:
    """``[fn(x) for x in items]`` on one thread per core, each running torch on one thread, with
    ``model`` frozen (:meth:`SceneModel.frozen`) throughout. The training images' searches are
    independent and every one draws from its own generator, so the results do not depend on how many
    threads run them; torch releases the GIL inside its operations, and relabeling 20 images takes
    about half the time on this toolkit's 2-core reference host."""
    workers = min(len(items), os.cpu_count() or 1)
    threads = torch.get_num_threads()

    def one(item: Item) -> Out:
        torch.set_num_threads(1)  # in this thread: OpenMP's setting is per thread
        return fn(item)

    with model.frozen():
        if workers <= 1:
            return [fn(x) for x in items]
        try:
            with ThreadPoolExecutor(max_workers=workers) as pool:
                return list(pool.map(one, items))
        finally:
            torch.set_num_threads(threads)


def _misses_tolerance(model: SceneModel, target: SearchTarget, i: int, corners: np.ndarray,
                      config: SearchConfig, rng: np.random.Generator, placed: dict[int, torch.Tensor],
                      least_psnr: float) -> bool:
    """Whether Algorithm 1 for object ``i`` on ``corners`` reconstructs ``target`` below ``least_psnr``."""
    _, _, errors = latent_search(model, target, i, corners, config, rng, placed)
    return bool(psnr(errors[0]) < least_psnr)


def find_corner_sets(
    model: SceneModel, inputs: SceneInputs, config: SearchConfig | None = None, seed: int = 0
) -> list[np.ndarray]:
    """Corner sets C^i [C_i, d_z] per object, grown as in Sec. IV-C.

    Start from the two most distant trained latents (then farthest-point up to ``min_corners``);
    search every training instance with Algorithm 1 (the other objects at their trained latents);
    while some instance is not reconstructed within ``corner_tolerance_db`` of its trained PSNR,
    add the failing trained latent farthest from the hull samples, up to ``max_corners``. Each
    search draws from a generator of (``seed``, object, corner count, image), the hull samples from
    one of (``seed``, object, corner count): deterministic for ``seed``, whatever the threads
    (:func:`each_image`).
    """
    config = config or SearchConfig()
    if inputs.masks.shape[0] < 2:
        raise LangcompoError("corner sets need at least two training images")
    latents = model.latents.detach()  # [K, N, d_z]
    states = model.training_states().detach()  # [K, N, state_dim]
    targets, _ = training_targets(model, inputs, config, seed)
    k = len(targets)
    trained = psnr(trained_errors(model, targets, states))
    result = []
    for i in range(model.num_objects):
        z = latents[:, i].numpy()  # [K, d_z]
        dist = np.linalg.norm(z[:, None] - z[None], axis=-1)
        chosen = list(np.unravel_index(np.argmax(dist), dist.shape))
        while len(chosen) < min(config.min_corners, k):
            chosen.append(int(np.argmax(dist[:, chosen].min(axis=1))))
        pending = [j for j in range(k) if j not in chosen]
        while pending and len(chosen) < min(config.max_corners, k):
            searches = [partial(_misses_tolerance, model, targets[j], i, z[chosen], config,
                                np.random.default_rng((seed, i, len(chosen), j)),
                                {o: states[j, o] for o in range(model.num_objects) if o != i},
                                trained[j] - config.corner_tolerance_db) for j in pending]
            misses = each_image(lambda run: run(), searches, model)
            failing = [j for j, failed in zip(pending, misses) if failed]
            if not failing:
                break
            hull = _hull_samples(z[chosen], config.num_samples, config.concentration,
                                 np.random.default_rng((seed, i, len(chosen))))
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
    Each image gets exactly L candidates [L, N, state_dim]: where Algorithm 1 kept fewer, the kept
    ones repeat (cycled), so the motion model sees each valid alternative. An anchored model's states
    carry the box centres of the image's training masks (the anchors it was trained with). Image j's
    search draws from a generator of (``seed``, j) (:func:`each_image`).
    """
    config = (config or SearchConfig()).for_relabel()
    targets, masks = training_targets(model, inputs, config, seed)

    def one(j: int) -> tuple[np.ndarray, np.ndarray]:
        order = search_order(model, masks[j])
        z, errors, _, _ = search_target(model, targets[j], corners, config, order,
                                        np.random.default_rng((seed, j)))
        take = np.arange(config.max_candidates) % len(z)
        return z[take], errors[take]

    zs, errs = zip(*each_image(one, list(range(len(targets))), model))
    return Latents(z=np.stack(zs).astype(np.float32), errors=np.stack(errs).astype(np.float32))


def trained_latents(
    model: SceneModel, inputs: SceneInputs, config: SearchConfig | None = None, seed: int = 0
) -> Latents:
    """The relabeling's output without its search: each training image's trained state
    (:meth:`SceneModel.training_states`), repeated L times as :func:`relabel` shapes its candidates,
    with its own composition error.

    For a motion model that reads no latent number of any object (an anchored run's ``read_from``
    at d_z: it reads the anchors, the training masks' box centres and features, which every
    relabeled candidate of an image shares), the relabeled latents and these give the same motion
    inputs, and the search on every training image is skipped.
    """
    config = (config or SearchConfig()).for_relabel()
    targets, _ = training_targets(model, inputs, config, seed)
    states = model.training_states().detach()  # [K, N, state_dim]
    errors = trained_errors(model, targets, states)  # [K]
    z = np.repeat(states.numpy()[:, None], config.max_candidates, axis=1)  # [K, L, N, state_dim]
    return Latents(z=z.astype(np.float32),
                   errors=np.repeat(errors[:, None], config.max_candidates, axis=1).astype(np.float32))

