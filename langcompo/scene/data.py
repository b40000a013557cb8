"""SceneInputs at the working resolution: resizing, and the coarse boxes the training samples from.

Inputs may come at any size (128 x 128 from the simulator, 64 x 64 from the synthetic scenes);
images are resized with area interpolation and masks with "any pixel" (a working pixel is inside
a mask if any input pixel under it is), so a coarse mask never loses a thin object.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
import torch

from langcompo.errors import LangcompoError
from langcompo.scene.config import SceneModelConfig
from langcompo.types import SceneInputs


def resize_image(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """float [H, W, C] -> float32 [h, w, C], area interpolation (exact when sizes match)."""
    h, w = size
    image = np.asarray(image, dtype=np.float32)
    if image.shape[:2] == (h, w):
        return image.copy()
    out = cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA)
    return out.reshape(h, w, -1)


def resize_masks(masks: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """bool [N, H, W] -> bool [N, h, w]: downsampling keeps a pixel if any input pixel under it is set."""
    h, w = size
    masks = np.asarray(masks, dtype=bool)
    if masks.shape[1:] == (h, w):
        return masks.copy()
    stack = masks.transpose(1, 2, 0).astype(np.float32)  # [H, W, N]
    interp = cv2.INTER_AREA if h <= masks.shape[1] and w <= masks.shape[2] else cv2.INTER_NEAREST
    out = cv2.resize(stack, (w, h), interpolation=interp).reshape(h, w, -1)
    return (out > 1e-6).transpose(2, 0, 1)


def mask_boxes(masks: np.ndarray) -> np.ndarray:
    """bool [..., H, W] -> float32 [..., 4] bounding boxes (x0, y0, x1, y1) in [-1, 1] pixel-edge
    coordinates."""
    h, w = masks.shape[-2:]
    flat = masks.reshape(-1, h, w)
    boxes = np.zeros((flat.shape[0], 4), np.float32)
    for n, m in enumerate(flat):
        rows, cols = np.flatnonzero(m.any(axis=1)), np.flatnonzero(m.any(axis=0))
        if rows.size == 0:
            raise LangcompoError("an object mask is empty: every slot must be marked in every training image")
        boxes[n] = [
            cols[0] * 2 / w - 1,
            rows[0] * 2 / h - 1,
            (cols[-1] + 1) * 2 / w - 1,
            (rows[-1] + 1) * 2 / h - 1,
        ]
    return boxes.reshape(*masks.shape[:-2], 4)


def box_centres(masks: np.ndarray) -> np.ndarray:
    """bool [..., H, W] -> float32 [..., 2]: the (x, y) centres of :func:`mask_boxes` in [-1, 1]."""
    boxes = mask_boxes(masks)
    return (boxes[..., :2] + boxes[..., 2:]) / 2


def box_extents(masks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounding boxes of masks bool [K, N, X, Y, Z]: centres, half-extents [K, N, 3] in (x, y, z) model
    coordinates."""
    k, n = masks.shape[:2]
    shape = np.asarray(masks.shape[2:], np.float32)
    lo, hi = np.zeros((k, n, 3), np.float32), np.zeros((k, n, 3), np.float32)
    for a in range(k):
        for b in range(n):
            for d in range(3):
                axes = tuple(e for e in range(3) if e != d)
                idx = np.flatnonzero(masks[a, b].any(axis=axes))
                lo[a, b, d] = idx[0] * 2 / shape[d] - 1
                hi[a, b, d] = (idx[-1] + 1) * 2 / shape[d] - 1
    return (lo + hi) / 2, (hi - lo) / 2


def mask_areas(masks: np.ndarray) -> np.ndarray:
    """bool [..., H, W] -> int [...]: each mask's pixel count; an empty mask is an error."""
    h, w = masks.shape[-2:]
    area = np.asarray(masks, dtype=bool).reshape(*masks.shape[:-2], h * w).sum(-1)
    if (area == 0).any():
        raise LangcompoError("an object mask is empty: every slot must be marked in every image")
    return area


def mask_extents(masks: np.ndarray) -> np.ndarray:
    """bool [..., H, W] -> float32 [...]: log sqrt of each mask's share of the image.

    An object of fixed size seen at depth d covers an area proportional to 1 / d^2, so the extent is
    -log d plus a constant: with the box centre it places a point in the air (PickCube's goal).
    Taken on the perceived masks as given (the input resolution, not coarsened), where a small
    object is most pixels: with the coarse box's own area the goal's position is read about three
    times worse (BENCHMARKS.md, Design evidence, "PickCube: extent, shape moments"). An empty mask is
    an error, as in :func:`mask_boxes`.
    """
    h, w = masks.shape[-2:]
    return (0.5 * np.log(mask_areas(masks) / (h * w))).astype(np.float32)


def mask_shapes(masks: np.ndarray) -> np.ndarray:
    """bool [..., H, W] -> float32 [..., 4]: a mask's second- and fourth-order angular moments.

    About the mask's centroid, with pixel offsets r e^{i phi} (x right, y down):
    (mu20 - mu02, 2 mu11) / (mu20 + mu02), the elongation e (cos 2 theta, sin 2 theta) of the mask's
    ellipse, and sum r^4 e^{4 i phi} / sum r^4, the four-fold harmonic whose phase turns four times
    as fast as the object (a square's corners). Both are invariant to the mask's position and size
    and turn with the object in the image, the fourth order also for four-fold symmetric objects
    whose second moments are round (a cube seen from above). On PickCube's 20 demonstrations a
    linear map from the cube's four numbers gives the demonstrated grasp's yaw (mod 90 degrees)
    within 6 degrees (leave-one-out). A mask of one pixel has no shape (zeros); an empty mask is an
    error.
    """
    masks = np.asarray(masks, dtype=bool)
    h, w = masks.shape[-2:]
    area = mask_areas(masks).reshape(-1).astype(np.float64)  # [M]
    flat = masks.reshape(-1, h, w).astype(np.float64)  # [M, H, W]
    ys, xs = np.mgrid[:h, :w].astype(np.float64)
    cx = (flat * xs).sum(axis=(1, 2)) / area  # [M]
    cy = (flat * ys).sum(axis=(1, 2)) / area
    offset = (xs[None] - cx[:, None, None]) + 1j * (ys[None] - cy[:, None, None])  # [M, H, W]
    r2 = np.abs(offset) ** 2
    second = (flat * offset**2).sum(axis=(1, 2))  # mu20 - mu02 + 2i mu11
    fourth = (flat * offset**4).sum(axis=(1, 2))  # sum r^4 e^{4 i phi}
    m2 = (flat * r2).sum(axis=(1, 2))
    m4 = (flat * r2**2).sum(axis=(1, 2))
    second = np.divide(second, m2, out=np.zeros_like(second), where=m2 > 0)
    fourth = np.divide(fourth, m4, out=np.zeros_like(fourth), where=m4 > 0)
    out = np.stack([second.real, second.imag, fourth.real, fourth.imag], axis=-1)  # [M, 4]
    return out.reshape(*masks.shape[:-2], 4).astype(np.float32)


def mask_features(masks: np.ndarray, config: SceneModelConfig) -> np.ndarray | None:
    """Perceived masks bool [..., H, W] -> the mask features [..., F] an anchored model's anchors hold
    (``config.feature_dim``: the extent, then the shape moments), or None for a model without any."""
    if config.feature_dim == 0:  # features need an anchored model (SceneModelConfig.validate)
        return None
    parts = []
    if config.anchor_extent:
        parts.append(mask_extents(masks)[..., None])
    if config.anchor_shape:
        parts.append(mask_shapes(masks))
    return np.concatenate(parts, axis=-1).astype(np.float32)


def compose_anchors(centres: list[torch.Tensor], features: list[torch.Tensor | np.ndarray | None],
                    config: SceneModelConfig) -> torch.Tensor:
    """Per view box centres [..., D] and mask features [..., F] -> an anchored model's anchors
    [..., V (D + F)]: [a_0 .. a_(V-1), f_0 .. f_(V-1)], the centres first, so the mask features of
    every view follow them.

    One entry per view of the model (``config.num_views``); each ``features`` entry must have the
    model's ``feature_dim`` numbers per object (None when it has none); otherwise a one-line
    :class:`LangcompoError` naming what the model's anchors hold."""
    if len(centres) != config.num_views or len(features) != config.num_views:
        raise LangcompoError(f"this scene model sees {config.num_views} view(s): it needs the objects' masks "
                             f"in each, got {len(centres)}")
    if config.feature_dim == 0:
        return torch.cat(centres, dim=-1)
    parts = []
    for centre, feature in zip(centres, features):
        want = (*centre.shape[:-1], config.feature_dim)
        given = None if feature is None else tuple(np.shape(feature))
        if given != want:
            held = " and ".join(n for n, on in (("extent", config.anchor_extent),
                                                 ("shape moments", config.anchor_shape)) if on)
            raise LangcompoError(f"this scene model's anchors hold each object's {held}: it needs mask "
                                 f"features {list(want)}, got {None if given is None else list(given)}")
        parts.append(torch.as_tensor(feature, dtype=torch.float32))
    return torch.cat([*centres, *parts], dim=-1)


@dataclass
class PreparedScenes:
    """Training tensors at the working resolution.

    images [K, C, H, W]; masks bool [K, N, H, W]; centres, half [K, N, 2]: coarse box centre and
    half-extent (x, y) in [-1, 1] coordinates; features [K, N, F]: the inputs' mask features
    (:func:`mask_features` of the perceived masks; None where the inputs give none). Volumes
    (:func:`langcompo.scene.volume.prepare_volume`) are stored [K, C, Z, Y, X] / [K, N, Z, Y, X]
    with (x, y, z) boxes, and ``surface`` holds the flat (k, voxel) indices of the voxels near
    occupied surfaces. views: the further views' PreparedScenes (views 1 .. V-1) of a multi-view
    input; these tensors are view 0.
    """

    images: torch.Tensor
    masks: torch.Tensor
    centres: torch.Tensor
    half: torch.Tensor
    surface: torch.Tensor | None = None
    features: torch.Tensor | None = None
    views: list[PreparedScenes] = field(default_factory=list)

    def view(self, v: int) -> PreparedScenes:
        """View ``v``'s tensors (view 0: these)."""
        return self if v == 0 else self.views[v - 1]

    def anchors(self, config: SceneModelConfig) -> torch.Tensor:
        """The anchors [K, N, V (2 + F)] of an anchored model's states: every view's box centres, then
        every view's mask features."""
        every = [self, *self.views]
        return compose_anchors([d.centres for d in every], [d.features for d in every], config)

    @property
    def num_demos(self) -> int:
        return int(self.images.shape[0])

    @property
    def num_objects(self) -> int:
        return int(self.masks.shape[1])


def prepare(inputs: SceneInputs, size: tuple[int, int]) -> PreparedScenes:
    """Resize ``inputs`` (every view) to ``size`` (H, W) and derive the coarse boxes."""
    prepared = _prepare_view(inputs, size)
    prepared.views = [_prepare_view(view, size) for view in inputs.views]
    return prepared


def _prepare_view(inputs: SceneInputs, size: tuple[int, int]) -> PreparedScenes:
    images = np.stack([resize_image(im, size) for im in inputs.images])  # [K, H, W, C]
    masks = np.stack([resize_masks(m, size) for m in inputs.masks])  # [K, N, H, W]
    boxes = torch.from_numpy(mask_boxes(masks))  # [K, N, 4]
    return PreparedScenes(
        # a [K, C, H, W] view of channel-last memory: training's bilinear lookups read pixels as rows
        # [K H W, C] of it without copying the stack at every step
        images=torch.from_numpy(images).permute(0, 3, 1, 2),
        masks=torch.from_numpy(masks),
        centres=(boxes[..., :2] + boxes[..., 2:]) / 2,
        half=(boxes[..., 2:] - boxes[..., :2]) / 2,
        features=None if inputs.features is None else torch.as_tensor(inputs.features, dtype=torch.float32),
    )
