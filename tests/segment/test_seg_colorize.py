"""Colorized images and the files `langcompo segment` writes."""

from __future__ import annotations

import cv2
import numpy as np

from langcompo.segment import (
    PALETTE,
    SegmentationResult,
    colorize,
    overlay,
    overlay_view,
    slot_colors,
    write_segmentation_outputs,
)
from langcompo.segment.colorize import BACKGROUND, read_image, read_mask_png


def _masks() -> np.ndarray:
    masks = np.zeros((2, 20, 30), bool)
    masks[0, 2:8, 3:9] = True
    masks[1, 10:18, 12:25] = True
    return masks


def test_palette_is_fixed_per_slot():
    assert PALETTE[0] == (230, 25, 75) and PALETTE[1] == (60, 180, 75) and len(PALETTE) == 8
    np.testing.assert_array_equal(slot_colors(10)[8], PALETTE[0])


def test_colorize_fills_masks_on_a_plain_background():
    image = np.random.default_rng(0).integers(0, 255, (20, 30, 3), dtype=np.uint8)
    masks = _masks()
    out = colorize(image, masks)
    np.testing.assert_array_equal(out[masks[0]], np.tile(PALETTE[0], (masks[0].sum(), 1)))
    np.testing.assert_array_equal(out[masks[1]], np.tile(PALETTE[1], (masks[1].sum(), 1)))
    rest = ~masks.any(0)
    assert (out[rest] == BACKGROUND).all()
    kept = colorize(image, masks, keep_background=True)
    np.testing.assert_array_equal(kept[rest], image[rest])
    np.testing.assert_array_equal(kept[masks[1]], out[masks[1]])


def test_colorize_later_slot_wins_overlaps_and_custom_colours():
    masks = np.ones((2, 4, 4), bool)
    out = colorize(np.zeros((4, 4, 3), np.uint8), masks, np.array([[1, 2, 3], [4, 5, 6]], np.uint8))
    assert (out == [4, 5, 6]).all()


def test_overlay_tints_only_masked_pixels():
    image = np.full((20, 30, 3), 100, np.uint8)
    out = overlay(image, _masks())
    assert (out[~_masks().any(0)] == 100).all()
    assert (out[5, 5] != 100).any()


def test_written_outputs_round_trip(tmp_path):
    image = np.random.default_rng(1).integers(0, 255, (20, 30, 3), dtype=np.uint8)
    masks = _masks()
    result = SegmentationResult(masks, np.array([0.9, 0.8], np.float32), np.array([True, True]))
    paths = write_segmentation_outputs(tmp_path, image, result, ["ball", "red box"])
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["colorized.png", "mask_0_ball.png", "mask_1_red_box.png", "overlay.png"]
    np.testing.assert_array_equal(read_mask_png(paths["mask_1"]), masks[1])
    np.testing.assert_array_equal(read_image(paths["colorized"]), colorize(image, masks))
    view = read_image(paths["overlay"])
    assert view.shape == (20 * 18, 30 * 18, 3) and max(view.shape) >= 512  # 512 px on the long side at least
    # the masks are drawn over the scaled-up image: a masked pixel is tinted, one far from any mask is
    # the image's
    ys, xs = np.nonzero(masks[0])
    y, x = int(ys.mean()), int(xs.mean())
    scaled = cv2.resize(image, (540, 360), interpolation=cv2.INTER_CUBIC)
    assert (view[y * 18 + 9, x * 18 + 9].astype(int) - scaled[y * 18 + 9, x * 18 + 9]).any()


def test_overlay_view_keeps_unmasked_pixels_and_labels_masks():
    image = np.full((16, 16, 3), 100, np.uint8)
    masks = np.zeros((1, 16, 16), bool)
    masks[0, 4:12, 4:12] = True
    plain = overlay_view(image, masks)
    labelled = overlay_view(image, masks, ["ball"])
    assert plain.shape == (512, 512, 3) and (plain[:100, :100] == 100).all()
    assert (labelled != plain).any() and (labelled[:100, :100] == 100).all()
