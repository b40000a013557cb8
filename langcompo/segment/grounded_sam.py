"""The ``grounded-sam`` backend: Grounding DINO boxes from text, then SAM masks from the boxes.

This is the chain LangSAM runs (the paper's real-world Tasks 2-3 use LangSAM): the prompt, lower
case and ending in ".", goes to Grounding DINO; every box whose score passes ``box_threshold``
(0.3) and whose text tokens pass ``text_threshold`` (0.25) is handed to SAM as a box prompt; the
prompt's mask is the union of its boxes' masks. Models load through transformers from a local
folder or from the local Hugging Face cache, never from the network.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from langcompo.config import Config, check
from langcompo.errors import LangcompoError
from langcompo.segment.base import SegmentationResult, check_image

DEFAULT_DETECTOR = "IDEA-Research/grounding-dino-tiny"
DEFAULT_SAM = "facebook/sam-vit-base"


@dataclass
class GroundedSamConfig(Config):
    """Where the two models come from, and LangSAM's thresholds.

    ``detector``/``sam``: a folder written by ``save_pretrained``, or a Hugging Face model id looked
    up in the local cache (``cache_dir``, else ``$HF_HUB_CACHE``, else ``$HF_HOME/hub``).
    """

    detector: str = DEFAULT_DETECTOR  # Grounding DINO: a save_pretrained folder or a cached model id
    sam: str = DEFAULT_SAM  # SAM: a save_pretrained folder or a cached model id
    cache_dir: str | None = None  # the Hugging Face cache to look ids up in (None: the environment's)
    box_threshold: float = 0.3  # a detected box's score above which it is kept
    text_threshold: float = 0.25  # a box's text-token score above which its label is kept

    def validate(self) -> None:
        check(0.0 <= self.box_threshold <= 1.0, "box_threshold must be in [0, 1]")
        check(0.0 <= self.text_threshold <= 1.0, "text_threshold must be in [0, 1]")


def hub_cache_dir(cache_dir: str | None = None) -> Path:
    """The Hugging Face hub cache in effect now (read from the environment at call time)."""
    if cache_dir:
        return Path(cache_dir)
    if os.environ.get("HF_HUB_CACHE"):
        return Path(os.environ["HF_HUB_CACHE"])
    home = os.environ.get("HF_HOME") or os.path.join(os.path.expanduser("~"), ".cache", "huggingface")
    return Path(home) / "hub"


def resolve_model_dir(name: str, cache_dir: str | None = None, option: str = "--model-path") -> Path:
    """A local folder for ``name``: the folder itself, or its snapshot in the local HF cache.

    Raises a one-line :class:`LangcompoError` saying how to provide the weights; never downloads.
    """
    path = Path(name).expanduser()
    if path.is_dir():
        if not (path / "config.json").is_file():
            raise LangcompoError(f"{path} has no config.json: pass a folder written by save_pretrained")
        return path
    from huggingface_hub import try_to_load_from_cache

    cache = hub_cache_dir(cache_dir)
    found = try_to_load_from_cache(name, "config.json", cache_dir=str(cache))
    if isinstance(found, str):
        return Path(found).parent
    raise LangcompoError(
        f"grounded-sam: no local weights for {name!r} (not a folder, not in the Hugging Face cache {cache}); "
        f"pass {option} DIR (a save_pretrained folder) or pre-populate the cache, e.g. "
        f"`HF_HOME={cache.parent} huggingface-cli download {name}` on a machine with network access"
    )


class GroundedSamSegmenter:
    """The :class:`~langcompo.segment.base.Segmenter` of Grounding DINO + SAM (transformers 5.x)."""

    def __init__(self, config: GroundedSamConfig | None = None):
        from transformers import AutoModelForZeroShotObjectDetection, AutoProcessor, SamModel

        from langcompo.segment.text_encoder import quiet_transformers

        self.config = cfg = config or GroundedSamConfig()
        detector_dir = resolve_model_dir(cfg.detector, cfg.cache_dir, "--detector-path")
        sam_dir = resolve_model_dir(cfg.sam, cfg.cache_dir, "--sam-path")
        try:
            with quiet_transformers():
                self.detector_processor = AutoProcessor.from_pretrained(str(detector_dir),
                                                                        local_files_only=True)
                self.detector = AutoModelForZeroShotObjectDetection.from_pretrained(
                    str(detector_dir), local_files_only=True).eval()
                self.sam_processor = AutoProcessor.from_pretrained(str(sam_dir), local_files_only=True)
                self.sam = SamModel.from_pretrained(str(sam_dir), local_files_only=True).eval()
        except (OSError, ValueError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise LangcompoError(f"grounded-sam: cannot load models from {detector_dir} / {sam_dir}: "
                                 f"{first}") from exc

    @staticmethod
    def detector_text(prompt: str) -> str:
        """Grounding DINO's expected form: lower case, ending in a period ("red ball.")."""
        text = " ".join(prompt.strip().lower().split())
        return text if text.endswith(".") else text + "."

    @torch.no_grad()
    def detect(self, image: np.ndarray, prompts: list[str]) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per prompt: (boxes float [B_p, 4] xyxy pixels, scores [B_p]) passing both thresholds."""
        h, w = image.shape[:2]
        cfg = self.config
        inputs = self.detector_processor(images=[image] * len(prompts),
                                         text=[self.detector_text(p) for p in prompts],
                                         padding=True, return_tensors="pt")
        outputs = self.detector(**inputs)
        detections = self.detector_processor.post_process_grounded_object_detection(
            outputs, inputs["input_ids"], threshold=cfg.box_threshold, text_threshold=cfg.text_threshold,
            target_sizes=[(h, w)] * len(prompts),
        )
        return [(d["boxes"].float().numpy().reshape(-1, 4), d["scores"].float().numpy()) for d in detections]

    @torch.no_grad()
    def masks_from_boxes(self, image: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """bool [B, H, W]: SAM's single-mask output for each box prompt (one image embedding)."""
        inputs = self.sam_processor(images=image, input_boxes=[boxes.tolist()], return_tensors="pt")
        embeddings = self.sam.get_image_embeddings(inputs["pixel_values"])
        outputs = self.sam(image_embeddings=embeddings, input_boxes=inputs["input_boxes"],
                           multimask_output=False)
        masks = self.sam_processor.image_processor.post_process_masks(
            outputs.pred_masks, inputs["original_sizes"], inputs["reshaped_input_sizes"])
        return masks[0][:, 0].numpy().astype(bool)  # [B, H, W]

    def segment(self, image: np.ndarray, prompts: list[str]) -> SegmentationResult:
        check_image(image)
        h, w = image.shape[:2]
        masks = np.zeros((len(prompts), h, w), bool)
        scores = np.zeros(len(prompts), np.float32)
        if not prompts:
            return SegmentationResult(masks, scores, np.zeros(0, bool))
        detections = self.detect(image, prompts)
        owners = np.concatenate([np.full(len(b), i) for i, (b, _) in enumerate(detections)]).astype(int)
        if owners.size:
            box_masks = self.masks_from_boxes(image, np.concatenate([b for b, _ in detections]))
            for owner, mask in zip(owners, box_masks):
                masks[owner] |= mask
            for i, (_, s) in enumerate(detections):
                scores[i] = float(s.max()) if s.size else 0.0
        found = masks.any(axis=(1, 2))
        return SegmentationResult(masks=masks, scores=np.where(found, scores, 0.0).astype(np.float32),
                                  found=found)
