"""Camouflage augmentation: an object recoloured like the background around it, shading and labels kept
consistent."""

import numpy as np

from langcompo.segment.augment import camouflage, nearest_colour
from langcompo.segment.base import SegmentationSample

COLOURS = {"red": (200, 40, 40), "blue": (40, 70, 200), "brown": (158, 115, 72), "orange": (235, 130, 30)}


def _scene() -> SegmentationSample:
    """A wood-brown background with a red square (two shades: a lit top and a darker side) and a blue one."""
    image = np.full((32, 32, 3), (170, 110, 70), np.uint8)
    masks = np.zeros((2, 32, 32), bool)
    masks[0, 4:10, 4:10] = True
    masks[1, 20:26, 20:26] = True
    image[4:8, 4:10] = (210, 50, 40)
    image[8:10, 4:10] = (120, 30, 25)
    image[masks[1]] = (40, 70, 200)
    return SegmentationSample(image, masks, ["cube", "cube"], ["red", "blue"], ["a", "b"])


def test_no_chance_changes_nothing_and_draws_nothing():
    sample, rng = _scene(), np.random.default_rng(0)
    assert camouflage(sample, rng, 0.0, COLOURS) is sample
    assert rng.random() == np.random.default_rng(0).random()  # the stream is untouched


def test_an_object_takes_its_surroundings_colour_and_keeps_its_shading():
    sample = _scene()
    out = camouflage(sample, np.random.default_rng(1), 1.0, COLOURS)
    outside = ~sample.masks.any(axis=0)
    assert np.array_equal(out.image[outside], sample.image[outside])
    assert np.array_equal(out.masks, sample.masks)
    background = np.array([170, 110, 70], float)
    for k in range(2):
        mean = out.image[sample.masks[k]].astype(float).mean(axis=0)
        assert np.abs(mean / background - 1).max() < 0.35  # the table's colour, within the jitter
    top, side = out.image[4:8, 4:10].astype(float).mean(), out.image[8:10, 4:10].astype(float).mean()
    assert top > 1.3 * side  # the lit face stays brighter than the shaded one
    # the shading averages to 1 over the object, so its mean is the colour taken and named
    assert out.colours == [nearest_colour(out.image[m].astype(np.float32).mean(axis=0), COLOURS)
                           for m in sample.masks]
    assert set(out.colours) <= {"brown", "orange"}
    assert sample.colours == ["red", "blue"]  # the input sample is not modified


def test_an_object_with_no_background_around_it_is_left_alone():
    image = np.full((8, 8, 3), 200, np.uint8)
    masks = np.ones((1, 8, 8), bool)
    sample = SegmentationSample(image, masks, ["paper"], ["white"], ["p"])
    assert camouflage(sample, np.random.default_rng(0), 1.0, COLOURS) is sample


def test_nearest_colour():
    assert nearest_colour(np.array([165, 112, 70]), COLOURS) == "brown"
    assert nearest_colour(np.array([230, 60, 50]), COLOURS) == "red"


def test_training_takes_the_chance_in_range_and_keeps_its_json_form_without_it():
    import pytest

    from langcompo.segment.train import TrainConfig

    assert "camouflage_prob" not in TrainConfig().to_dict()  # resumable states of older runs match
    assert TrainConfig(camouflage_prob=0.25).to_dict()["camouflage_prob"] == 0.25
    with pytest.raises(ValueError, match="camouflage_prob"):
        TrainConfig(camouflage_prob=1.5)
