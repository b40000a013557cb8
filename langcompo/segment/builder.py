"""``build_segmenter(name, **options)``: one entry point for every backend (segment-anything style)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from langcompo.errors import LangcompoError
from langcompo.resources import embedded_weights
from langcompo.segment.base import Segmenter

BACKENDS = ("embedded", "grounded-sam", "oracle")
# Where the shipped embedded weights live (trained on ManiSkill renders by `langcompo segmenter train`).
DEFAULT_EMBEDDED_WEIGHTS = embedded_weights()


def check_backend(name: str) -> str:
    """``name`` if it is a backend, or the folder of an embedded segmenter's weights (one a user
    extended with ``langcompo segmenter extend``); else a one-line error."""
    if name in BACKENDS or (Path(name) / "config.json").is_file():
        return name
    raise LangcompoError(f"unknown segmenter {name!r}; choose one of {', '.join(BACKENDS)}, or the folder "
                         "of an embedded segmenter's weights")


def _build_embedded(weights: str | Path | None = None) -> Segmenter:
    from langcompo.segment.embedded import load_embedded

    folder = Path(weights) if weights is not None else DEFAULT_EMBEDDED_WEIGHTS
    if not (folder / "config.json").is_file():
        raise LangcompoError(
            f"no embedded segmenter weights at {folder}: train them with `langcompo segmenter train` "
            "or pass the folder of a trained segmenter"
        )
    return load_embedded(folder)


def _build_grounded_sam(**options: Any) -> Segmenter:
    from langcompo.segment.grounded_sam import GroundedSamConfig, GroundedSamSegmenter

    return GroundedSamSegmenter(GroundedSamConfig(**options))


def _build_oracle(segmentation: Any = None, resolve: Any = None) -> Segmenter:
    from langcompo.segment.oracle import OracleSegmenter

    if segmentation is None or resolve is None:
        raise LangcompoError("the oracle segmenter needs the image's ground-truth segmentation and a prompt "
                             "resolver")
    return OracleSegmenter(segmentation, resolve)


def build_segmenter(name: str = "embedded", **options: Any) -> Segmenter:
    """Build a backend by name.

    - ``embedded``: ``weights`` (checkpoint folder; default the shipped weights); a folder's path as
      ``name`` is the embedded backend with the weights in it;
    - ``grounded-sam``: ``detector``, ``sam`` (folders or HF ids in the local cache), ``cache_dir``,
      ``box_threshold`` (0.3), ``text_threshold`` (0.25);
    - ``oracle``: ``segmentation`` (int [H, W] actor ids) and ``resolve`` (prompt -> actor ids).
    """
    builders = {"embedded": _build_embedded, "grounded-sam": _build_grounded_sam, "oracle": _build_oracle}
    if name not in builders:
        return _build_embedded(weights=check_backend(name), **options)
    try:
        return builders[name](**options)
    except TypeError as exc:
        raise LangcompoError(f"segmenter {name!r}: {exc}") from exc
