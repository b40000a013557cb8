"""Resizing to the working resolution and the synthetic generator's guarantees."""

import numpy as np
import pytest

from langcompo.errors import LangcompoError
from langcompo.scene.data import mask_boxes, prepare, resize_image, resize_masks
from langcompo.scene.synthetic import SyntheticSceneConfig, make_scenes


def test_resize_image_is_area_average():
    image = np.zeros((4, 4, 3), np.float32)
    image[:2, :2] = 1.0
    out = resize_image(image, (2, 2))
    assert out.shape == (2, 2, 3)
    np.testing.assert_allclose(out[..., 0], [[1, 0], [0, 0]], atol=1e-6)


def test_resize_masks_keeps_any_pixel():
    masks = np.zeros((1, 128, 128), bool)
    masks[0, 5, 77] = True
    out = resize_masks(masks, (64, 64))
    assert out.sum() == 1 and out[0, 2, 38]


def test_mask_boxes_and_empty_mask():
    masks = np.zeros((1, 8, 8), bool)
    masks[0, 2:4, 4:8] = True
    np.testing.assert_allclose(mask_boxes(masks)[0], [0.0, -0.5, 1.0, 0.0])
    with pytest.raises(LangcompoError):
        mask_boxes(np.zeros((1, 8, 8), bool))


def test_prepare_resizes_sim_sized_inputs():
    scenes = make_scenes(
        SyntheticSceneConfig(
            size=128,
            disc_radius=12,
            disc_x=(24, 104),
            disc_y=(32, 32),
            square_x=(28, 100),
            square_y=(72, 100),
            square_side=(18, 30),
        ),
        3,
        "train",
        seed=0,
    )
    data = prepare(scenes.inputs, (64, 64))
    assert data.images.shape == (3, 3, 64, 64) and data.masks.shape == (3, 2, 64, 64)
    assert np.all(data.half.numpy() > 0)


def test_training_grid_covers_the_range_corners_and_masks_cover_objects():
    config = SyntheticSceneConfig()
    scenes = make_scenes(config, 20, "train", seed=3)
    sq = scenes.positions[:, 1]
    for corner in [(14, 36), (50, 36), (14, 50), (50, 50)]:
        assert np.min(np.abs(sq - corner).sum(axis=1)) < 1e-4
    disc_x = scenes.positions[:, 0, 0]
    assert disc_x.min() == 12 and disc_x.max() == 52
    assert np.all(scenes.inputs.masks >= scenes.true_masks)  # coarse boxes contain the objects
    assert scenes.sides.min() == 9 and scenes.sides.max() == 15
    again = make_scenes(config, 20, "train", seed=3)
    assert np.array_equal(again.inputs.images, scenes.inputs.images)
    test = make_scenes(config, 50, "test", seed=4).positions[:, 1]
    assert np.all((test >= [14, 36]) & (test <= [50, 50]))
