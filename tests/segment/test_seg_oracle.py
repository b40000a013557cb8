"""The oracle backend, the result object and the builder's errors."""

from __future__ import annotations

import numpy as np
import pytest

from langcompo.errors import LangcompoError
from langcompo.segment import PromptNotFoundError, SegmentationResult, Segmenter, build_segmenter


def _scene():
    seg = np.zeros((10, 12), np.int32)
    seg[1:4, 1:4] = 7
    seg[5:9, 6:11] = 9
    seg[0, 11] = 11
    ids = {"ball": [7], "box": [9], "both": [7, 9], "cup": [], "hidden": [42]}
    return np.zeros((10, 12, 3), np.uint8), seg, ids


def test_oracle_masks_are_the_named_actors():
    image, seg, ids = _scene()
    oracle = build_segmenter("oracle", segmentation=seg, resolve=lambda p: ids[p])
    assert isinstance(oracle, Segmenter)
    result = oracle.segment(image, ["ball", "box", "both", "cup", "hidden"])
    np.testing.assert_array_equal(result.masks[0], seg == 7)
    np.testing.assert_array_equal(result.masks[2], (seg == 7) | (seg == 9))
    assert result.found.tolist() == [True, True, True, False, False]
    assert result.missing(["ball", "box", "both", "cup", "hidden"]) == ["cup", "hidden"]


def test_require_found_names_every_missing_prompt_on_one_line():
    image, seg, ids = _scene()
    result = build_segmenter("oracle", segmentation=seg, resolve=lambda p: ids[p]).segment(image,
                                                                                           ["ball", "cup"])
    with pytest.raises(PromptNotFoundError) as info:
        result.require_found(["ball", "cup"])
    assert "'cup'" in str(info.value) and "'ball'" not in str(info.value) and "\n" not in str(info.value)
    assert isinstance(info.value, LangcompoError)


def test_oracle_rejects_a_mismatched_image():
    _, seg, ids = _scene()
    oracle = build_segmenter("oracle", segmentation=seg, resolve=lambda p: ids[p])
    with pytest.raises(LangcompoError, match="differ"):
        oracle.segment(np.zeros((5, 5, 3), np.uint8), ["ball"])


def test_builder_errors_are_one_line_langcompo_errors(tmp_path):
    with pytest.raises(LangcompoError, match="unknown segmenter"):
        build_segmenter("clip")
    with pytest.raises(LangcompoError, match="ground-truth segmentation"):
        build_segmenter("oracle")
    with pytest.raises(LangcompoError, match="no embedded segmenter weights"):
        build_segmenter("embedded", weights=tmp_path)
    with pytest.raises(LangcompoError, match="unexpected keyword"):
        build_segmenter("embedded", wieghts=tmp_path)


def test_result_validates_shapes():
    with pytest.raises(ValueError):
        SegmentationResult(np.zeros((2, 4, 4), bool), np.zeros(3, np.float32), np.zeros(2, bool))
    with pytest.raises(ValueError):
        SegmentationResult(np.zeros((2, 4, 4), np.uint8), np.zeros(2, np.float32), np.zeros(2, bool))


def test_segment_command_with_the_oracle(tmp_path):
    from langcompo.segment import segment_to_dir
    from langcompo.segment.colorize import read_mask_png

    image, seg, ids = _scene()
    _, paths = segment_to_dir(image, ["ball", "box"], tmp_path, backend="oracle", segmentation=seg,
                                   resolve=lambda p: ids[p])
    np.testing.assert_array_equal(read_mask_png(paths["mask_0"]), seg == 7)
    with pytest.raises(PromptNotFoundError, match="'cup'"):
        segment_to_dir(image, ["ball", "cup"], tmp_path / "x", backend="oracle", segmentation=seg,
                       resolve=lambda p: ids[p])
    with pytest.raises(LangcompoError, match="at least one"):
        segment_to_dir(image, [], tmp_path / "y", backend="oracle", segmentation=seg,
                       resolve=lambda p: ids[p])
