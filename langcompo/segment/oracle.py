"""The ``oracle`` backend: ground-truth segmentation for the actors a prompt names.

For evaluation and ablations (e.g. the scene model with perfect masks). The caller supplies the
per-pixel actor-id map of the image (ManiSkill's segmentation) and a resolver from a prompt to the
actor ids it means; the mask of a prompt is the union of those actors' pixels. A prompt that
resolves to no id, or whose actors are not visible, is not found.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

from langcompo.errors import LangcompoError
from langcompo.segment.base import SegmentationResult, check_image

Resolver = Callable[[str], Iterable[int]]


class OracleSegmenter:
    """Masks from a ground-truth id map: ``segmentation`` int [H, W], ``resolve(prompt) -> ids``."""

    def __init__(self, segmentation: np.ndarray, resolve: Resolver):
        if segmentation.ndim != 2 or not np.issubdtype(segmentation.dtype, np.integer):
            raise LangcompoError(f"oracle needs an integer segmentation map [H, W], got {segmentation.dtype} "
                                 f"{segmentation.shape}")
        self.segmentation = segmentation
        self.resolve = resolve

    def segment(self, image: np.ndarray, prompts: list[str]) -> SegmentationResult:
        check_image(image)
        if image.shape[:2] != self.segmentation.shape:
            raise LangcompoError(f"image {image.shape[:2]} and segmentation {self.segmentation.shape} "
                                 f"differ in size")
        h, w = self.segmentation.shape
        masks = np.zeros((len(prompts), h, w), bool)
        for i, prompt in enumerate(prompts):
            ids = np.fromiter((int(x) for x in self.resolve(prompt)), dtype=np.int64)
            if ids.size:
                masks[i] = np.isin(self.segmentation, ids)
        found = masks.any(axis=(1, 2))
        return SegmentationResult(masks=masks, scores=found.astype(np.float32), found=found)
