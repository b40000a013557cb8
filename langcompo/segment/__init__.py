"""Text-grounded segmentation: RGB image + prompts -> one mask per prompt -> colorized image.

Backends behind one :class:`Segmenter` protocol, built by :func:`build_segmenter`:
``embedded`` (default; a FiLM U-Net conditioned on a frozen sentence encoder, fully offline),
``grounded-sam`` (Grounding DINO + SAM through transformers, local weights only) and ``oracle``
(ground-truth actor masks). :func:`colorize` and :func:`write_segmentation_outputs` turn masks into
the colorized images the scene model learns from (paper Sec. V, Tasks 2-3).

May import: the shared modules (``config``, ``errors``, ``io``, ``progress``, ``types``); only
``recipe`` (the training recipe on ManiSkill renders) imports ``sim``, inside its functions.
"""

from langcompo.segment.base import (
    PromptNotFoundError,
    SegmentationResult,
    SegmentationSample,
    Segmenter,
)
from langcompo.segment.builder import BACKENDS, DEFAULT_EMBEDDED_WEIGHTS, build_segmenter
from langcompo.segment.colorize import (
    PALETTE,
    colorize,
    overlay,
    overlay_view,
    read_image,
    slot_colors,
    write_segmentation_outputs,
)
from langcompo.segment.command import segment_to_dir
from langcompo.segment.vocabulary import Vocabulary, load_vocabulary

__all__ = [
    "BACKENDS",
    "DEFAULT_EMBEDDED_WEIGHTS",
    "PALETTE",
    "PromptNotFoundError",
    "SegmentationResult",
    "SegmentationSample",
    "Segmenter",
    "Vocabulary",
    "build_segmenter",
    "colorize",
    "load_vocabulary",
    "overlay",
    "overlay_view",
    "read_image",
    "segment_to_dir",
    "slot_colors",
    "write_segmentation_outputs",
]
