"""Anchors with the object's extent (SceneModelConfig.anchor_extent): an object's state is
[z_i, a_i, e_i], e_i = log sqrt of its perceived mask's share of the image, which no expert reads.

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
from langcompo.scene.data import box_centres, mask_extents, prepare
from langcompo.scene.synthetic import SyntheticSceneConfig, make_scenes
from langcompo.types import SceneInputs

ANCHORED = SceneModelConfig(image_size=(32, 32), object_width=32, background_width=32, deform_width=32,
                            anchored=True)
EXTENT = dataclasses.replace(ANCHORED, anchor_extent=True)
TRAIN = SceneTrainConfig(
    background=StageConfig(steps=100, batch_size=1024),
    objects=StageConfig(steps=120, batch_size=512),
    joint=StageConfig(steps=40, batch_size=1024),
)
SEARCH = SearchConfig(num_samples=16, refine_steps=5, max_corners=4)


@pytest.fixture(scope="module")
def scenes():
    """The synthetic scenes with their coarse masks, and the fine masks' extents [K, N]."""
    made = make_scenes(SyntheticSceneConfig(), 8, "train", seed=0)
    extents = mask_extents(made.true_masks)
    return made, SceneInputs(made.inputs.images, made.inputs.masks, extents)


@pytest.fixture(scope="module")
def models(scenes):
    torch.set_num_threads(1)
    made, inputs = scenes
    return (train_scene_model(made.inputs, ANCHORED, TRAIN, seed=0),
            train_scene_model(inputs, EXTENT, TRAIN, seed=0))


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


def test_the_extent_is_an_anchored_option_absent_from_older_configs():
    assert "anchor_extent" not in ANCHORED.to_dict()  # earlier anchored configs keep their JSON form
    assert SceneModelConfig.from_dict(EXTENT.to_dict()).anchor_extent
    assert (ANCHORED.state_dim, EXTENT.state_dim, SceneModelConfig().state_dim) == (10, 11, 8)
    with pytest.raises(ValueError, match="anchor_extent needs anchored"):
        SceneModelConfig(anchor_extent=True)
    with pytest.raises(ValueError, match="extents must be"):
        SceneInputs(np.zeros((2, 8, 8, 3), np.float32), np.ones((2, 3, 8, 8), bool), np.zeros((2, 2)))


def test_training_needs_the_extents(scenes):
    made, _ = scenes
    with pytest.raises(LangcompoError, match="extent"):
        train_scene_model(made.inputs, EXTENT, TRAIN, seed=0)


def test_no_expert_reads_the_extent(models, scenes):
    """Trained from the same seed, the model with extents is the anchored model: same latents, same
    networks; its training states add the extents, and a changed extent renders the same image."""
    plain, extent = models
    _, inputs = scenes
    for (name, a), (_, b) in zip(extent.named_parameters(), plain.named_parameters(), strict=True):
        torch.testing.assert_close(a, b, msg=name)
    states = extent.training_states().detach()  # [K, N, 11]
    assert states.shape == (8, 2, 11)
    torch.testing.assert_close(states[..., :10], plain.training_states().detach())
    torch.testing.assert_close(states[..., 10], torch.from_numpy(inputs.extents))
    moved = states[0].clone()
    moved[:, 10] += 1.0
    for a, b in zip(extent.render(states[0], (32, 32)), extent.render(moved, (32, 32))):
        torch.testing.assert_close(a, b)


def test_search_and_relabeling_carry_the_given_extents(models, scenes):
    _, extent = models
    made, inputs = scenes
    corners = find_corner_sets(extent, inputs, SEARCH, seed=0)
    assert [c.shape[1] for c in corners] == [8, 8]  # corner sets span z_i only
    image, masks = made.inputs.images[0], made.inputs.masks[0]
    given = np.array([-1.5, -2.0], np.float32)
    result = search(extent, image, corners, SEARCH, masks, seed=0, extents=given)
    assert result.latents.shape[1:] == (2, 11)
    np.testing.assert_allclose(result.latents[:, :, 8:10],
                               np.broadcast_to(box_centres(prepare(made.inputs, (32, 32)).masks[0].numpy()),
                                               result.latents[:, :, 8:10].shape))
    np.testing.assert_allclose(result.latents[:, :, 10], np.broadcast_to(given, (len(result.latents), 2)))
    with pytest.raises(LangcompoError, match="2 extents, got None"):
        search(extent, image, corners, SEARCH, masks, seed=0)
    with pytest.raises(LangcompoError, match=r"2 extents, got \[3\]"):
        search(extent, image, corners, SEARCH, masks, seed=0, extents=np.zeros(3))
    latents = relabel(extent, inputs, corners, SEARCH, seed=0)
    assert latents.z.shape == (8, 2, 2, 11)
    np.testing.assert_allclose(latents.z[..., 10], np.broadcast_to(inputs.extents[:, None], (8, 2, 2)))


def test_a_saved_model_keeps_its_extents(models, tmp_path):
    _, extent = models
    extent.save(tmp_path / "m")
    loaded = SceneModel.load(tmp_path / "m")
    assert loaded.config.anchor_extent and loaded.state_dim == 11
    torch.testing.assert_close(loaded.train_anchors, extent.train_anchors)
