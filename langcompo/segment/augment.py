"""Training-time augmentation of segmentation samples: objects recoloured like their surroundings.

A task's objects can be nearly the colour of its table: ManiSkill's wood table renders salmon to
orange, and an orange-red cube on it differs from the wood only by its edges and shading. Renders of
a task's training instances rarely hold such an object, so an extension trained on them learns the
table's hue as background and then misses the unseen instance whose colour is near it.
:func:`camouflage` recolours an object to the median colour of the background just around it, keeping
its own shading (each pixel's brightness relative to the object's mean), so the network has to find
the object by its outline and shading, and names its colour anew (the nearest vocabulary colour), so
colour prompts stay right.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from langcompo.segment.base import SegmentationSample

RING_PX = 4  # the background ring around an object whose median colour it takes, pixels
MIN_RING_PX = 8  # an object with fewer free pixels around it is left as it is
BRIGHTNESS = (0.85, 1.15)  # the taken colour is scaled within this range ...
SHIFT = 12.0  # ... and shifted by at most this much per channel (0-255)


def nearest_colour(rgb: np.ndarray, colours: dict[str, tuple[int, int, int]]) -> str:
    """The vocabulary colour word nearest ``rgb`` [3] (0-255) in RGB."""
    names = list(colours)
    table = np.asarray([colours[n] for n in names], np.float32)  # [K, 3]
    return names[int(np.argmin(((table - rgb) ** 2).sum(axis=1)))]


def camouflage(sample: SegmentationSample, rng: np.random.Generator, prob: float,
               colours: dict[str, tuple[int, int, int]]) -> SegmentationSample:
    """``sample`` with each object, with probability ``prob``, recoloured to its surroundings' colour
    (shading kept, colour word renamed); the sample itself where no object changes."""
    if prob <= 0 or sample.masks.shape[0] == 0:
        return sample
    image = sample.image.astype(np.float32)  # [H, W, 3]
    names = list(sample.colours)
    occupied = sample.masks.any(axis=0)  # [H, W]
    kernel = np.ones((2 * RING_PX + 1, 2 * RING_PX + 1), np.uint8)
    changed = False
    for k, mask in enumerate(sample.masks):
        if not mask.any() or rng.random() >= prob:
            continue
        ring = cv2.dilate(mask.astype(np.uint8), kernel).astype(bool) & ~occupied
        if ring.sum() < MIN_RING_PX:
            continue
        colour = np.median(image[ring], axis=0) * rng.uniform(*BRIGHTNESS) + rng.uniform(-SHIFT, SHIFT, 3)
        own = image[mask]  # [n, 3]
        shade = own.mean(axis=1, keepdims=True) / max(float(own.mean()), 1.0)  # [n, 1]
        image[mask] = np.clip(shade * colour, 0.0, 255.0)
        names[k] = nearest_colour(np.clip(colour, 0.0, 255.0), colours)
        changed = True
    if not changed:
        return sample
    return replace(sample, image=np.round(image).astype(np.uint8), colours=names)
