"""Multi-view scene models (SceneModelConfig.num_views): per view its own experts and background,
one latent per object shared by every view, anchors [a_0 .. a_(V-1), f_0 .. f_(V-1)], and a search
that scores every view.

The second view of each synthetic scene is the scene seen mirrored and upside down (the image rotated
by 180 degrees): every object sits elsewhere in it, so a model whose second view ignored the shared
latents, or read the first view's anchors, would misplace its masks there. At CI size (8 scenes,
32 x 32, a few hundred steps: about 20 s on 1 thread).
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
    search,
    train_scene_model,
)
from langcompo.scene.data import box_centres, mask_features, prepare
from langcompo.scene.search import SceneView, relabel
from langcompo.scene.synthetic import SyntheticSceneConfig, make_scenes
from langcompo.scene.train import training_psnr
from langcompo.types import SceneInputs, mask_iou

TWO_VIEWS = SceneModelConfig(image_size=(32, 32), object_width=32, background_width=32, deform_width=32,
                             anchored=True, anchor_extent=True, num_views=2)
# test_anchored.py's stages with twice its batches: each view gets the points a single view does
TRAIN = SceneTrainConfig(
    background=StageConfig(steps=150, batch_size=2048),
    objects=StageConfig(steps=200, batch_size=1024),
    joint=StageConfig(steps=60, batch_size=2048),
)
SEARCH = SearchConfig(num_samples=16, refine_steps=5, max_corners=4)


def turned(a: np.ndarray) -> np.ndarray:
    """The image (or masks) [..., H, W(, C)] rotated by 180 degrees in the image plane."""
    return a[..., ::-1, ::-1, :] if a.shape[-1] == 3 else a[..., ::-1, ::-1]


def two_view_inputs(inputs: SceneInputs, config: SceneModelConfig) -> SceneInputs:
    """View 0 as given, view 1 the scenes turned by 180 degrees, each with its masks' features."""
    images1, masks1 = np.ascontiguousarray(turned(inputs.images)), np.ascontiguousarray(turned(inputs.masks))
    return SceneInputs(inputs.images, inputs.masks, mask_features(inputs.masks, config),
                       views=(SceneInputs(images1, masks1, mask_features(masks1, config)),))


@pytest.fixture(scope="module")
def scenes():
    return make_scenes(SyntheticSceneConfig(), 8, "train", seed=0)


@pytest.fixture(scope="module")
def inputs(scenes):
    return two_view_inputs(scenes.inputs, TWO_VIEWS)


@pytest.fixture(scope="module")
def model(inputs):
    torch.set_num_threads(1)
    return train_scene_model(inputs, TWO_VIEWS, TRAIN, seed=0)


@pytest.fixture(scope="module")
def corners(model, inputs):
    return find_corner_sets(model, inputs, SEARCH, seed=0)


def iou(pred: np.ndarray, true: np.ndarray) -> np.ndarray:
    """IoU [N] of soft masks (> 0.5) [N, H, W] against bool ones."""
    return np.array([mask_iou(p > 0.5, t) for p, t in zip(pred, true)])


def centroids(masks: np.ndarray) -> np.ndarray:
    """Centroids [N, 2] (x, y) in pixels of bool masks [N, H, W]."""
    ys, xs = np.mgrid[: masks.shape[1], : masks.shape[2]]
    area = masks.sum(axis=(1, 2))
    return np.stack([(masks * xs).sum(axis=(1, 2)) / area, (masks * ys).sum(axis=(1, 2)) / area], axis=1)


def test_views_config_and_inputs_are_checked():
    assert "num_views" not in SceneModelConfig().to_dict()  # single-view configs serialise as before
    assert TWO_VIEWS.anchor_dim == 2 * (2 + 1) and TWO_VIEWS.state_dim == 8 + 6
    with pytest.raises(ValueError, match="num_views"):
        SceneModelConfig(coord_dim=3, out_channels=1, output="occupancy", num_views=2)
    scenes = make_scenes(SyntheticSceneConfig(), 2, "train", seed=0).inputs
    with pytest.raises(ValueError, match="view 1"):
        SceneInputs(scenes.images, scenes.masks, views=(SceneInputs(scenes.images[:1], scenes.masks[:1]),))
    with pytest.raises(LangcompoError, match="2 view"):  # a two-view model trained on one view
        train_scene_model(scenes, SceneModelConfig(image_size=(32, 32), num_views=2), TRAIN, seed=0)


def test_each_view_has_its_fields_and_the_views_share_one_latent_table(model, tmp_path):
    names = model.state_dict().keys()
    assert "latents" in names and "experts.0.field.head.weight" in names  # view 0 keeps its names
    assert "views.0.experts.1.field.head.weight" in names and "views.0.background.head.weight" in names
    assert model.latents.shape == (8, 2, 8)  # one latent per object per scene, not per view
    model.save(tmp_path / "m")
    loaded = SceneModel.load(tmp_path / "m")
    assert loaded.num_views == 2
    for key, value in model.state_dict().items():
        assert torch.equal(loaded.state_dict()[key], value), key


def test_training_reconstructs_both_views_from_the_shared_latents(model, inputs):
    data = prepare(inputs, (32, 32))
    # anchors: both views' box centres, then both views' extents
    expected = torch.cat([data.centres, data.views[0].centres, data.features, data.views[0].features], -1)
    assert torch.allclose(model.train_anchors, expected)
    assert training_psnr(model, data).mean() > 22.0
    states = model.training_states().detach()
    for v, view in enumerate([data, data.views[0]]):
        for k in range(3):
            _, masks = model.render(states[k], (32, 32), view=v)
            assert np.all(iou(masks.numpy(), view.masks[k].numpy()) > 0.3), (v, k)


def test_search_scores_every_view_and_anchors_each(model, inputs, corners, scenes):
    k = 0
    image, masks = inputs.images[k], inputs.masks[k]
    other = SceneView(inputs.views[0].images[k], inputs.views[0].masks[k], inputs.views[0].features[k])
    result = search(model, image, corners, SEARCH, masks, seed=0, features=inputs.features[k], views=[other])
    assert result.latents.shape[1:] == (2, 14)
    centres0 = box_centres(prepare(inputs, (32, 32)).masks[k].numpy())
    centres1 = box_centres(prepare(inputs, (32, 32)).views[0].masks[k].numpy())
    np.testing.assert_allclose(result.latents[0, :, 8:10], centres0, atol=1e-6)
    np.testing.assert_allclose(result.latents[0, :, 10:12], centres1, atol=1e-6)
    np.testing.assert_allclose(result.latents[0, :, 12:13], inputs.features[k], atol=1e-6)
    np.testing.assert_allclose(result.latents[0, :, 13:14], inputs.views[0].features[k], atol=1e-6)
    assert len(result.views) == 1 and result.views[0][1].shape == (2, 64, 64)
    true0, true1 = scenes.true_masks[k], turned(scenes.true_masks[k])
    for pred, true, elsewhere in ((result.masks, true0, true1), (result.views[0][1], true1, true0)):
        # single-view anchored search at this size: IoU 0.59 / 0.76; one latent for both views: 0.35-0.78
        assert np.all(iou(pred, true) > 0.3)
        # each view's masks sit where that view shows the objects (at most 8.2 px of 64 off here), not
        # where the other view does
        off = np.linalg.norm(centroids(pred > 0.5) - centroids(true), axis=1)
        wrong = np.linalg.norm(centroids(pred > 0.5) - centroids(elsewhere), axis=1)
        assert np.all(off < 10.0) and np.all(off < wrong - 5.0), (off, wrong)
    with pytest.raises(LangcompoError, match="trained on 2 view"):  # one image for a two-view model
        search(model, image, corners, SEARCH, masks, seed=0, features=inputs.features[k])


def test_relabeling_searches_both_views(model, inputs, corners):
    latents = relabel(model, inputs, corners, dataclasses.replace(SEARCH, relabel_candidates=2), seed=0)
    assert latents.z.shape == (8, 2, 2, 14)
    np.testing.assert_allclose(latents.z[..., 8:], np.broadcast_to(model.train_anchors.numpy()[:, None],
                                                                   latents.z[..., 8:].shape))
