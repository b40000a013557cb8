"""The 3-D spatial MoE (occupancy fields over xyz): shapes, sampling, training, masks and search."""

import numpy as np
import pytest
import torch
from scipy import ndimage

from langcompo.scene import (
    SceneModelConfig,
    SceneTrainConfig,
    SearchConfig,
    StageConfig,
    find_corner_sets,
    relabel,
    train_scene_model,
)
from langcompo.scene.model import coordinate_grid
from langcompo.scene.targets import PointTarget, volume_target
from langcompo.scene.train import sample_nearest, sample_trilinear
from langcompo.scene.volume import (
    OCCUPANCY_MODEL,
    VolumeInputs,
    occupancy_mesh,
    prepare_volume,
    render_volume,
    search_volume,
    surface_band,
    volume_grid,
    write_mesh_figure,
)
from langcompo.types import mask_iou

SHAPE = (24, 20, 12)


def two_boxes(ax: int, by: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A floor, box a (6 voxels, x at ``ax``) and box b (4 voxels, y at ``by``): occupancy, coarse masks,
    true masks."""
    occ = np.zeros(SHAPE, bool)
    occ[:, :, :2] = True
    a = np.zeros(SHAPE, bool)
    a[ax : ax + 6, 3:9, 2:8] = True
    b = np.zeros(SHAPE, bool)
    b[19:23, by : by + 4, 2:6] = True
    occ |= a | b
    true = np.stack([a, b])
    return occ, np.stack([ndimage.binary_dilation(m) for m in true]), true


TRAIN = [(3, 3), (11, 3), (3, 13), (11, 13)]


@pytest.fixture(scope="module")
def trained():
    torch.set_num_threads(1)
    occ, masks, true = zip(*[two_boxes(*c) for c in TRAIN])
    inputs = VolumeInputs(np.stack(occ), np.stack(masks))
    config = SceneTrainConfig(
        background=StageConfig(steps=150, batch_size=1024),
        objects=StageConfig(steps=250, batch_size=1024),
        joint=StageConfig(steps=150, lr=1e-3, batch_size=1024),
        surface_fraction=0.5,
    )
    model = train_scene_model(inputs, OCCUPANCY_MODEL, config, seed=0)
    return model, inputs, np.stack(true)


def test_volume_grid_matches_the_internal_layout_and_sampling():
    grid = volume_grid(SHAPE)  # [X Y Z, 3], row-major over [X, Y, Z]
    assert grid.shape == (np.prod(SHAPE), 3) and float(grid.abs().max()) < 1
    occ, masks, _ = two_boxes(3, 3)
    data = prepare_volume(VolumeInputs(occ[None], masks[None]))
    assert data.images.shape == (1, 1, *SHAPE[::-1]) and data.masks.shape == (1, 2, *SHAPE[::-1])
    assert data.centres.shape == (1, 2, 3) and data.surface is not None
    # The internal [Z, Y, X] grid holds the same coordinates as volume_grid, voxel for voxel.
    internal = coordinate_grid(SHAPE[::-1]).reshape(*SHAPE[::-1], 3).permute(2, 1, 0, 3).reshape(-1, 3)
    torch.testing.assert_close(internal, grid)
    k = torch.zeros(len(grid), dtype=torch.long)
    values = sample_trilinear(data.images, k, grid)[:, 0].numpy()  # at voxel centres: exact
    np.testing.assert_allclose(values, occ.reshape(-1).astype(np.float32), atol=1e-5)
    np.testing.assert_array_equal(sample_nearest(data.masks, k, grid).numpy().T, masks.reshape(2, -1))
    # Box centres (x, y, z) in model coordinates: box a spans x voxels 2..9 of 24 after dilation.
    np.testing.assert_allclose(data.centres[0, 0, 0].item(), ((2 + 10) / 2) * 2 / SHAPE[0] - 1, atol=1e-6)


def test_surface_band_and_mesh():
    occ, _, _ = two_boxes(3, 3)
    band = surface_band(occ, 1)
    # the floor top, both sides
    assert not band[:, :, 0].any() and band[:, :, 1].mean() > 0.8 and band[:, :, 2].any()
    verts, faces = occupancy_mesh(occ.astype(np.float32), np.zeros(3), 0.01)
    assert len(faces) > 0 and verts.min() >= -0.011 and verts[:, 2].max() <= 0.08


def test_compact_configs_keep_the_2d_json():
    assert "output" not in SceneModelConfig().to_dict()
    assert "surface_fraction" not in SceneTrainConfig().to_dict()
    assert "surface_points" not in SearchConfig().to_dict()
    assert OCCUPANCY_MODEL.to_dict()["output"] == "occupancy"
    assert SceneModelConfig.from_dict(OCCUPANCY_MODEL.to_dict()) == OCCUPANCY_MODEL
    with pytest.raises(ValueError, match="out_channels"):
        SceneModelConfig(coord_dim=3, output="occupancy")


def test_point_stride_scores_and_refines_on_a_subset_and_takes_the_final_errors_on_all(trained):
    """A volume's samples are scored (and refined) on every point_stride-th point, which are a random
    subset of the target's points; the final errors (stride 1) on all of them; old configs read 1."""
    model, _, _ = trained
    occ, _, _ = two_boxes(7, 8)
    config = SearchConfig(surface_points=900, free_points=300, point_stride=3)
    target = volume_target(occ, config, seed=0)
    assert target.every == 3 and len(target.points) == 1200
    z = model.latents[:1].detach()  # [1, N, d_z]
    every = target.scorer(model, 1, {}).errors(model, 0, z[:, 0], 0.0)
    subset = target.scorer(model, 2, {}).errors(model, 0, z[:, 0], 0.0)
    alone = PointTarget(target.points[::3], target.values[::3]).scorer(model, 1, {}).errors(
        model, 0, z[:, 0], 0.0)
    torch.testing.assert_close(subset, alone)
    assert not torch.equal(every, subset)
    assert SearchConfig.from_dict({k: v for k, v in config.to_dict().items() if k != "point_stride"}
                                  ).point_stride == 1
    with pytest.raises(ValueError, match="point_stride"):
        SearchConfig(point_stride=0)


def test_training_reconstructs_occupancy_and_separates_the_objects(trained):
    model, inputs, true = trained
    for k in range(len(TRAIN)):
        values, masks = render_volume(model, model.latents[k].detach().numpy(), SHAPE)
        assert values.shape == SHAPE and masks.shape == (2, *SHAPE)
        chance = inputs.occupancy[k].mean()
        assert mask_iou(values > 0.5, inputs.occupancy[k]) > 0.9 > chance + 0.3
        for i in range(2):
            own = (masks[i] > 0.5)[true[k, i]].mean()  # object i's voxels explained by expert i
            other = (masks[i] > 0.5)[true[k, 1 - i]].mean()  # the other object's voxels
            assert own > 0.7 and other < 0.1, (k, i, own, other)


def test_search_moves_the_latent_towards_a_shifted_object(trained, tmp_path):
    model, inputs, _ = trained
    config = SearchConfig(num_samples=32, refine_steps=10, surface_points=2048, free_points=512)
    corners = find_corner_sets(model, inputs, config)
    assert [c.shape[1] for c in corners] == [8, 8]
    xs = []
    for ax in (5, 9):  # box a between the training positions 3 and 11
        occ, _, true = two_boxes(ax, 8)
        result = search_volume(model, occ, corners, config)
        assert mask_iou(result.reconstruction > 0.5, occ) > 0.85
        a = (result.masks[0] > 0.5) & (result.reconstruction > 0.5) & ~true[1]
        a[:, :, :2] = False  # above the floor
        xs.append(np.argwhere(a)[:, 0].mean())
    assert xs[1] - xs[0] > 2.0, xs  # the object moved 4 voxels; its reconstruction follows
    latents = relabel(model, inputs, corners, config)
    assert latents.z.shape == (4, config.max_candidates, 2, 8)
    occ, _, _ = two_boxes(7, 8)
    path = write_mesh_figure(tmp_path / "m.png",
                             [("t", occupancy_mesh(occ.astype(np.float32), np.zeros(3), 0.01),
                                                    occupancy_mesh(result.reconstruction,
                                                                   np.zeros(3), 0.01))])
    assert path.stat().st_size > 1000
