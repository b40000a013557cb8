"""grounded-sam: the whole Grounding DINO -> SAM chain offline on tiny random local models."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from langcompo.errors import LangcompoError
from langcompo.segment import build_segmenter
from langcompo.segment.grounded_sam import (
    DEFAULT_DETECTOR,
    DEFAULT_SAM,
    GroundedSamConfig,
    GroundedSamSegmenter,
    resolve_model_dir,
)

IMAGE = np.random.default_rng(0).integers(0, 255, (96, 120, 3), dtype=np.uint8)


@pytest.fixture(autouse=True)
def offline(monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("TRANSFORMERS_OFFLINE", "1")


def test_defaults_pin_langsam_thresholds_and_model_ids():
    cfg = GroundedSamConfig()
    assert (cfg.box_threshold, cfg.text_threshold) == (0.3, 0.25)
    assert (cfg.detector, cfg.sam) == ("IDEA-Research/grounding-dino-tiny", "facebook/sam-vit-base")


def test_detector_text_is_lower_case_with_period():
    assert GroundedSamSegmenter.detector_text("  Red  Ball ") == "red ball."
    assert GroundedSamSegmenter.detector_text("box.") == "box."


def test_chain_runs_and_masks_are_the_union_of_box_masks(tiny_grounded_sam):
    detector, sam = tiny_grounded_sam
    seg = GroundedSamSegmenter(GroundedSamConfig(detector=str(detector), sam=str(sam), box_threshold=0.0,
                                                 text_threshold=0.0))
    prompts = ["ball", "red box"]
    detections = seg.detect(IMAGE, prompts)
    assert len(detections) == 2 and all(len(boxes) > 0 for boxes, _ in detections)
    for boxes, scores in detections:
        assert boxes.shape[1] == 4 and scores.shape == (len(boxes),)
        assert (boxes[:, 2] >= boxes[:, 0]).all() and (boxes[:, 3] >= boxes[:, 1]).all()
    result = seg.segment(IMAGE, prompts)
    assert result.masks.shape == (2, 96, 120) and result.masks.dtype == np.bool_
    for i, (boxes, _) in enumerate(detections):
        expected = seg.masks_from_boxes(IMAGE, boxes).any(axis=0)
        np.testing.assert_array_equal(result.masks[i], expected)
    np.testing.assert_array_equal(result.found, result.masks.any(axis=(1, 2)))


def test_nothing_passes_a_threshold_of_one(tiny_grounded_sam):
    detector, sam = tiny_grounded_sam
    seg = build_segmenter("grounded-sam", detector=str(detector), sam=str(sam), box_threshold=1.0)
    result = seg.segment(IMAGE, ["ball", "cup"])
    assert not result.found.any() and not result.masks.any()
    assert result.missing(["ball", "cup"]) == ["ball", "cup"]


def _populate_cache(hub: Path, repo_id: str, source: Path, commit: str = "0123456789abcdef") -> None:
    """The layout huggingface_hub writes: models--org--name/{refs/main, snapshots/<commit>/...}."""
    repo = hub / f"models--{repo_id.replace('/', '--')}"
    shutil.copytree(source, repo / "snapshots" / commit)
    (repo / "refs").mkdir(parents=True)
    (repo / "refs" / "main").write_text(commit)


def test_loads_default_ids_from_a_simulated_local_hf_cache(tiny_grounded_sam, tmp_path, monkeypatch):
    detector, sam = tiny_grounded_sam
    _populate_cache(tmp_path / "hf" / "hub", DEFAULT_DETECTOR, detector)
    _populate_cache(tmp_path / "hf" / "hub", DEFAULT_SAM, sam)
    monkeypatch.delenv("HF_HUB_CACHE", raising=False)
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))
    assert resolve_model_dir(DEFAULT_DETECTOR).name == "0123456789abcdef"
    seg = build_segmenter("grounded-sam", box_threshold=0.0, text_threshold=0.0)
    assert seg.segment(IMAGE, ["ball"]).masks.shape == (1, 96, 120)


def test_absent_weights_say_how_to_provide_them(tmp_path, monkeypatch):
    monkeypatch.delenv("HF_HUB_CACHE", raising=False)
    monkeypatch.setenv("HF_HOME", str(tmp_path / "empty"))
    with pytest.raises(LangcompoError) as info:
        build_segmenter("grounded-sam")
    message = str(info.value)
    assert "\n" not in message
    assert DEFAULT_DETECTOR in message and "--detector-path" in message
    assert "huggingface-cli download" in message


def test_a_folder_without_config_is_rejected(tmp_path):
    with pytest.raises(LangcompoError, match="config.json"):
        resolve_model_dir(str(tmp_path))


def test_segment_command_writes_outputs_with_grounded_sam(tiny_grounded_sam, tmp_path):
    from langcompo.segment import segment_to_dir
    from langcompo.segment.colorize import write_png

    detector, sam = tiny_grounded_sam
    write_png(tmp_path / "scene.png", IMAGE)
    result, paths = segment_to_dir(tmp_path / "scene.png", ["ball", "box"], tmp_path / "out",
                                   backend="grounded-sam",
                                   allow_missing=True, detector=str(detector), sam=str(sam),
                                   box_threshold=0.0,
                                   text_threshold=0.0)
    assert result.masks.shape == (2, 96, 120)
    assert {p.name for p in paths.values()} == {"colorized.png", "overlay.png", "mask_0_ball.png",
                                                "mask_1_box.png"}
    assert all(p.is_file() for p in paths.values())
