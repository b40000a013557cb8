"""Anchors with mask features (SceneModelConfig.anchor_extent, anchor_shape): an object's state is
[z_i, a_i, f_i], f_i numbers of its perceived mask that no expert reads: its extent (log sqrt of its
share of the image) and its four shape moments.

At CI size (8 synthetic scenes, 32 x 32, a few hundred steps, about 10 s per model on 1 thread).
"""

import dataclasses

import numpy as np
import pytest
import torch

from langcompo.errors import LangcompoError
from langcompo.scene import (
    SceneModel,
    SceneModelConfig,
    SceneTrainConfig,
    SearchConfig,
    StageConfig,
    find_corner_sets,
    relabel,
    search,
    train_scene_model,
)
from langcompo.scene.data import box_centres, mask_extents, mask_features, mask_shapes, prepare
from langcompo.scene.synthetic import SyntheticSceneConfig, make_scenes
from langcompo.types import SceneInputs

ANCHORED = SceneModelConfig(image_size=(32, 32), object_width=32, background_width=32, deform_width=32,
                            anchored=True)
EXTENT = dataclasses.replace(ANCHORED, anchor_extent=True)
FEATURES = dataclasses.replace(EXTENT, anchor_shape=True)  # states [z_i (8), a_i (2), e_i (1), shape (4)]
TRAIN = SceneTrainConfig(
    background=StageConfig(steps=100, batch_size=1024),
    objects=StageConfig(steps=120, batch_size=512),
    joint=StageConfig(steps=40, batch_size=1024),
)
SEARCH = SearchConfig(num_samples=16, refine_steps=5, max_corners=4)


@pytest.fixture(scope="module")
def scenes():
    """The synthetic scenes with their coarse masks, and the fine masks' features [K, N, 5]."""
    made = make_scenes(SyntheticSceneConfig(), 8, "train", seed=0)
    return made, SceneInputs(made.inputs.images, made.inputs.masks, mask_features(made.true_masks, FEATURES))


@pytest.fixture(scope="module")
def models(scenes):
    torch.set_num_threads(1)
    made, inputs = scenes
    return (train_scene_model(made.inputs, ANCHORED, TRAIN, seed=0),
            train_scene_model(inputs, FEATURES, TRAIN, seed=0))


def test_mask_extents_are_log_sqrt_of_the_area_share():
    masks = np.zeros((2, 16, 16), bool)
    masks[0, 2:6, 3:7] = True  # 16 of 256 pixels
    masks[1] = True
    np.testing.assert_allclose(mask_extents(masks), [np.log(0.25), 0.0], atol=1e-6)
    # the same object at twice the resolution has the same extent
    np.testing.assert_allclose(mask_extents(masks.repeat(2, 1).repeat(2, 2)), mask_extents(masks), atol=1e-6)
    masks[1] = False
    with pytest.raises(LangcompoError, match="empty"):
        mask_extents(masks)


def test_mask_shapes_turn_with_the_object_and_ignore_its_place_and_size():
    bar = np.zeros((32, 32), bool)
    bar[14:18, 4:28] = True  # a horizontal bar: elongated along x
    square = np.zeros((32, 32), bool)
    square[8:24, 8:24] = True
    diamond = np.abs(np.mgrid[:33, :33] - 16).sum(0) <= 11  # the square turned by 45 degrees
    shapes = mask_shapes(np.stack([bar, bar.T, square, diamond[:32, :32]]))  # [4, 4]
    assert shapes[0, 0] > 0.9 and shapes[1, 0] < -0.9  # along x: cos 2 theta = 1; along y: -1
    np.testing.assert_allclose(shapes[:2, 1], 0.0, atol=1e-6)
    np.testing.assert_allclose(shapes[2:, :2], 0.0, atol=0.02)  # a square's second moments are round
    assert shapes[2, 2] < -0.2 and shapes[3, 2] > 0.2  # its corners at 45 degrees, then at 0 and 90
    # a quarter turn flips the second order (2 x 90 degrees) and keeps the fourth (4 x 90 degrees)
    np.testing.assert_allclose(mask_shapes(np.rot90(bar)), shapes[0] * [-1, -1, 1, 1], atol=1e-6)
    # a square turned by 30 degrees (x right, y down) turns the fourth-order phase by 120
    turn = np.radians(30.0)
    xy = np.mgrid[:64, :64][::-1] - 32.0  # [2 (x, y), H, W]
    unturn = np.array([[np.cos(turn), np.sin(turn)], [-np.sin(turn), np.cos(turn)]])
    turned = np.abs(np.einsum("ij,jhw->ihw", unturn, xy)).max(0) <= 14  # [H, W]
    upright = np.abs(xy).max(0) <= 14
    phase = np.angle(complex(*mask_shapes(turned)[2:])) - np.angle(complex(*mask_shapes(upright)[2:]))
    assert abs(np.angle(np.exp(1j * (phase - 4 * turn)))) < 0.05
    np.testing.assert_allclose(mask_shapes(np.roll(bar, (5, 3), (0, 1))), shapes[0], atol=1e-6)  # place
    np.testing.assert_allclose(mask_shapes(square.repeat(2, 0).repeat(2, 1)), shapes[2], atol=0.02)  # size
    one = np.zeros((8, 8), bool)
    one[3, 3] = True
    np.testing.assert_array_equal(mask_shapes(one), 0.0)  # one pixel: no shape
    with pytest.raises(LangcompoError, match="empty"):
        mask_shapes(np.zeros((8, 8), bool))


def test_mask_features_are_the_extent_then_the_shape():
    masks = np.zeros((3, 2, 16, 16), bool)  # [K, N, H, W]
    masks[:, 0, 2:6, 3:9] = True
    masks[:, 1, 8:14, 8:10] = True
    features = mask_features(masks, FEATURES)
    assert features.shape == (3, 2, 5) and features.dtype == np.float32
    np.testing.assert_allclose(features[..., 0], mask_extents(masks))
    np.testing.assert_allclose(features[..., 1:], mask_shapes(masks))
    np.testing.assert_allclose(mask_features(masks, EXTENT), mask_extents(masks)[..., None])
    assert mask_features(masks, ANCHORED) is None and mask_features(masks, SceneModelConfig()) is None


def test_mask_features_are_anchored_options_absent_from_older_configs():
    for older in (ANCHORED, EXTENT):  # earlier anchored configs keep their JSON form
        assert "anchor_shape" not in older.to_dict()
    assert "anchor_extent" not in ANCHORED.to_dict()
    assert SceneModelConfig.from_dict(FEATURES.to_dict()) == FEATURES
    assert [c.state_dim for c in (SceneModelConfig(), ANCHORED, EXTENT, FEATURES)] == [8, 10, 11, 15]
    for option in ("anchor_extent", "anchor_shape"):
        with pytest.raises(ValueError, match=f"{option} needs anchored"):
            SceneModelConfig(**{option: True})
    with pytest.raises(ValueError, match="features must be"):
        SceneInputs(np.zeros((2, 8, 8, 3), np.float32), np.ones((2, 3, 8, 8), bool), np.zeros((2, 3)))


def test_training_needs_the_mask_features(scenes):
    made, inputs = scenes
    with pytest.raises(LangcompoError,
                       match=r"extent and shape moments: it needs mask features \[8, 2, 5\], got None"):
        train_scene_model(made.inputs, FEATURES, TRAIN, seed=0)
    with pytest.raises(LangcompoError, match=r"got \[8, 2, 5\]"):  # an extent-only model given all five
        train_scene_model(inputs, EXTENT, TRAIN, seed=0)


def test_no_expert_reads_the_mask_features(models, scenes):
    """Trained from the same seed, the model with mask features is the anchored model: same latents,
    same networks; its training states add the features, and changed features render the same image."""
    plain, featured = models
    _, inputs = scenes
    for (name, a), (_, b) in zip(featured.named_parameters(), plain.named_parameters(), strict=True):
        torch.testing.assert_close(a, b, msg=name)
    states = featured.training_states().detach()  # [K, N, 15]
    assert states.shape == (8, 2, 15)
    torch.testing.assert_close(states[..., :10], plain.training_states().detach())
    torch.testing.assert_close(states[..., 10:], torch.from_numpy(inputs.features))
    moved = states[0].clone()
    moved[:, 10:] += 1.0
    for a, b in zip(featured.render(states[0], (32, 32)), featured.render(moved, (32, 32))):
        torch.testing.assert_close(a, b)


def test_search_and_relabeling_carry_the_given_mask_features(models, scenes):
    _, featured = models
    made, inputs = scenes
    corners = find_corner_sets(featured, inputs, SEARCH, seed=0)
    assert [c.shape[1] for c in corners] == [8, 8]  # corner sets span z_i only
    image, masks = made.inputs.images[0], made.inputs.masks[0]
    given = np.arange(10, dtype=np.float32).reshape(2, 5) / 10
    result = search(featured, image, corners, SEARCH, masks, seed=0, features=given)
    assert result.latents.shape[1:] == (2, 15)
    np.testing.assert_allclose(result.latents[:, :, 8:10],
                               np.broadcast_to(box_centres(prepare(made.inputs, (32, 32)).masks[0].numpy()),
                                               result.latents[:, :, 8:10].shape))
    np.testing.assert_allclose(result.latents[:, :, 10:], np.broadcast_to(given, (len(result.latents), 2, 5)))
    with pytest.raises(LangcompoError, match=r"mask features \[2, 5\], got None"):
        search(featured, image, corners, SEARCH, masks, seed=0)
    with pytest.raises(LangcompoError, match=r"mask features \[2, 5\], got \[2\]"):
        search(featured, image, corners, SEARCH, masks, seed=0, features=np.zeros(2))
    latents = relabel(featured, inputs, corners, SEARCH, seed=0)
    assert latents.z.shape == (8, 2, 2, 15)
    np.testing.assert_allclose(latents.z[..., 10:], np.broadcast_to(inputs.features[:, None], (8, 2, 2, 5)))


def test_a_saved_model_keeps_its_mask_features(models, tmp_path):
    _, featured = models
    featured.save(tmp_path / "m")
    loaded = SceneModel.load(tmp_path / "m")
    assert loaded.config == featured.config and loaded.state_dim == 15
    torch.testing.assert_close(loaded.train_anchors, featured.train_anchors)
