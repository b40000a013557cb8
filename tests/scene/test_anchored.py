"""Anchored object frames (SceneModelConfig.anchored): each expert works in a frame anchored at its
object's coarse-mask box centre, and an object's state is [z_i, a_i].

At CI size (8 synthetic scenes, 32 x 32, a few hundred steps, about 10 s on 1 thread).
"""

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
    psnr,
    relabel,
    search,
    train_scene_model,
)
from langcompo.scene.data import box_centres, mask_boxes, prepare
from langcompo.scene.model import pixel_grid
from langcompo.scene.synthetic import SyntheticSceneConfig, make_scenes
from langcompo.scene.train import training_psnr
from langcompo.types import mask_iou

ANCHORED = SceneModelConfig(image_size=(32, 32), object_width=32, background_width=32, deform_width=32,
                            anchored=True)
TRAIN = SceneTrainConfig(
    background=StageConfig(steps=150, batch_size=1024),
    objects=StageConfig(steps=200, batch_size=512),
    joint=StageConfig(steps=60, batch_size=1024),
)
SEARCH = SearchConfig(num_samples=16, refine_steps=5, max_corners=4)


@pytest.fixture(scope="module")
def scenes():
    return make_scenes(SyntheticSceneConfig(), 8, "train", seed=0)


@pytest.fixture(scope="module")
def anchored(scenes):
    torch.set_num_threads(1)
    return train_scene_model(scenes.inputs, ANCHORED, TRAIN, seed=0)


@pytest.fixture(scope="module")
def corners(anchored, scenes):
    return find_corner_sets(anchored, scenes.inputs, SEARCH, seed=0)


def test_default_config_keeps_its_json_and_volumes_anchor_at_box_centres_alone():
    assert "anchored" not in SceneModelConfig().to_dict()  # unanchored configs serialise as before
    assert SceneModelConfig.from_dict(ANCHORED.to_dict()).anchored
    volume = SceneModelConfig(coord_dim=3, out_channels=1, output="occupancy", anchored=True)
    assert volume.anchor_dim == 3 and volume.state_dim == volume.latent_dim + 3  # [z_i, a_i], a_i in xyz
    with pytest.raises(ValueError, match="image mask features"):
        SceneModelConfig(coord_dim=3, out_channels=1, output="occupancy", anchored=True, anchor_extent=True)
    with pytest.raises(ValueError, match="anchored needs an image model"):
        SceneModelConfig(coord_dim=3, out_channels=3, output="rgb", anchored=True)


def test_only_an_anchored_model_carries_anchor_buffers(anchored, tmp_path):
    plain = SceneModel(SceneModelConfig(), 2, 3)
    assert plain.state_dim == 8 and not any("anchor" in k for k in plain.state_dict())
    anchored.save(tmp_path / "m")
    loaded = SceneModel.load(tmp_path / "m")
    assert loaded.state_dim == 10
    assert torch.equal(loaded.train_anchors, anchored.train_anchors)
    assert torch.equal(loaded.anchor_mean, anchored.anchor_mean)


def test_anchored_model_trains_and_searches_a_training_image(anchored, scenes, corners):
    data = prepare(scenes.inputs, (32, 32))
    assert torch.equal(anchored.train_anchors, data.centres)  # the training images' box centres
    assert torch.allclose(anchored.anchor_mean, data.centres.mean(dim=0))
    assert training_psnr(anchored, data).mean() > 24.0
    assert [c.shape[1] for c in corners] == [8, 8]  # corner sets span z_i only
    image, masks = scenes.inputs.images[0], scenes.inputs.masks[0]
    result = search(anchored, image, corners, SEARCH, masks, seed=0)
    assert result.latents.shape[1:] == (2, 10) and result.masks.shape == (2, 64, 64)
    expected = box_centres(prepare(scenes.inputs, (32, 32)).masks[0].numpy())
    anchors = result.latents[:, :, 8:]  # [L, N, 2]
    np.testing.assert_allclose(anchors, np.broadcast_to(expected, anchors.shape))
    assert psnr(result.errors[0]) > 24.0
    true = scenes.true_masks[0]
    iou = np.array([mask_iou(m > 0.5, t) for m, t in zip(result.masks, true)])
    assert np.all(iou > 0.5), iou  # the unanchored model at this size: 0.56 and 0.12 on the worst scenes


def test_relabeled_states_carry_the_training_anchors(anchored, scenes, corners):
    latents = relabel(anchored, scenes.inputs, corners, SEARCH, seed=0)
    assert latents.z.shape == (8, 2, 2, 10)
    anchors = anchored.train_anchors.numpy()[:, None]  # [K, 1, N, 2]
    np.testing.assert_allclose(latents.z[..., 8:], np.broadcast_to(anchors, latents.z[..., 8:].shape))


def test_anchored_search_needs_every_mask(anchored, scenes, corners):
    image, masks = scenes.inputs.images[0], scenes.inputs.masks[0]
    with pytest.raises(LangcompoError, match="anchored"):
        search(anchored, image, corners, SEARCH, seed=0)
    empty = masks.copy()
    empty[1] = False
    with pytest.raises(LangcompoError, match="anchored"):
        search(anchored, image, corners, SEARCH, empty, seed=0)


def test_moving_the_anchor_moves_the_mask_by_as_much(anchored, scenes):
    """The expert is translation-equivariant in its anchor: moving a_i by d (whole pixels) moves its
    mask field by d, and the centroid of its mask (> 0.5, within the object's grown box) by d."""
    h = w = 32
    grid = pixel_grid(h, w)  # [H W, 2]
    shift = (4, -3)  # pixels right and down (4 right, 3 up)
    d = torch.tensor([shift[0] * 2 / w, shift[1] * 2 / h])
    boxes = mask_boxes(prepare(scenes.inputs, (h, w)).masks[0].numpy())  # [N, 4]
    for i in range(anchored.num_objects):
        state = anchored.training_states()[0].detach().clone()  # [N, 10]
        moved = state.clone()
        moved[i, 8:] += d
        fields = []
        for s in (state, moved):
            with torch.no_grad():
                _, masks = anchored.compose(grid[None], s[None], objects=[i])  # [1, H W, 1]
            fields.append(masks[0, :, 0].reshape(h, w))
        before, after = fields
        # after[y, x] == before[y - dy, x - dx] = before[y + 3, x - 4] wherever both are on the grid
        np.testing.assert_allclose(after[:-3, 4:].numpy(), before[3:, :-4].numpy(), atol=1e-4)
        centroids = []
        for field, offset in ((before, torch.zeros(2)), (after, d)):
            centre, half = (boxes[i, :2] + boxes[i, 2:]) / 2, (boxes[i, 2:] - boxes[i, :2]) / 2
            near = ((grid - torch.from_numpy(centre) - offset).abs() <= torch.from_numpy(half) * 1.5).all(1)
            inside = (field.reshape(-1) > 0.5) & near  # [H W]
            assert inside.sum() >= 4
            centroids.append(grid[inside].mean(0))
        np.testing.assert_allclose((centroids[1] - centroids[0]).numpy(), d.numpy(), atol=1e-3)
