"""What ``langcompo segment IMAGE --prompt ball --prompt box --out DIR`` does, as one function."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from langcompo.segment.base import SegmentationResult
from langcompo.segment.builder import build_segmenter
from langcompo.segment.colorize import read_image, write_segmentation_outputs


def segment_to_dir(
    image: str | Path | np.ndarray,
    prompts: list[str],
    out_dir: str | Path,
    backend: str = "embedded",
    keep_background: bool = False,
    allow_missing: bool = False,
    **options: Any,
) -> tuple[SegmentationResult, dict[str, Path]]:
    """Segment ``image`` (a path or uint8 [H, W, 3]) and write colorized.png, masks and overlay.png.

    Prompt i gets slot colour i. Unless ``allow_missing``, a prompt that matches nothing raises
    :class:`~langcompo.segment.base.PromptNotFoundError` (one line naming it) and nothing is
    written. ``options`` go to :func:`build_segmenter` (e.g. ``weights=``, ``detector=``).
    """
    if not prompts:
        from langcompo.errors import LangcompoError

        raise LangcompoError("give at least one --prompt")
    rgb = read_image(image) if not isinstance(image, np.ndarray) else image
    result = build_segmenter(backend, **options).segment(rgb, prompts)
    if not allow_missing:
        result.require_found(prompts)
    return result, write_segmentation_outputs(out_dir, rgb, result, prompts, keep_background=keep_background)
