"""Algorithm 1, corner sets, relabeling and sequential inference on a small trained model.

Must-shows (at test scale: 12 training scenes, short training): training PSNR, held-out mask
IoU >= 0.8 and PSNR near the relabeled training PSNR, monotone convex weights along a sweep.
"""

import os

import numpy as np
import pytest
import torch
from matplotlib.image import imread

from langcompo.errors import LangcompoError
from langcompo.scene import (
    SearchConfig,
    find_corner_sets,
    psnr,
    relabel,
    search,
    search_and_write_figure,
    training_psnr,
    write_scene_figure,
)
from langcompo.scene.data import prepare
from langcompo.scene.model import pixel_grid
from langcompo.scene.search import convex_weights
from langcompo.scene.synthetic import scenes_at
from langcompo.scene.targets import GridScorer, ImageTarget, PointTarget, gaussian_blur
from langcompo.types import SceneInputs, mask_iou


def test_convex_weights_reproduce_a_mix_and_project_an_outside_point():
    corners = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    alpha = torch.tensor([[0.2, 0.5, 0.3]])
    np.testing.assert_allclose(convex_weights(alpha @ corners, corners).numpy(), alpha.numpy(), atol=1e-5)
    # a point beyond the hull's edge from (1, 0) to (0, 1) maps to its nearest point on that edge
    outside = convex_weights(torch.tensor([[1.0, 1.0], [2.0, -1.0]]), corners).numpy()
    np.testing.assert_allclose(outside, [[0.0, 0.5, 0.5], [0.0, 1.0, 0.0]], atol=1e-5)
    assert np.all(outside >= 0) and np.allclose(outside.sum(axis=1), 1.0)


def test_convex_weights_solve_an_ill_conditioned_corner_set():
    """Twelve corners in 8-D, two of them nearly equal: the weights reach the nearest hull point, which a
    few hundred projected-gradient steps did not."""
    rng = np.random.default_rng(0)
    corners = rng.normal(size=(12, 8))
    corners[1] = corners[0] + 1e-3 * rng.normal(size=8)
    mix = rng.dirichlet(np.full(12, 0.5), 3)
    z = torch.as_tensor(mix @ corners, dtype=torch.float32)
    alphas = convex_weights(z, torch.as_tensor(corners, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(alphas @ corners, mix @ corners, atol=1e-3)


def test_blur_keeps_mean_and_sigma_zero_is_identity():
    x = torch.rand(1, 3, 16, 16)
    assert torch.equal(gaussian_blur(x, 0.0), x)
    y = gaussian_blur(x, 2.0)
    assert y.shape == x.shape and y.std() < x.std()
    assert abs(float(y.mean() - x.mean())) < 0.02


def _conv_blur(images: torch.Tensor, sigma: float) -> torch.Tensor:
    """The separable blur written as reflect padding and grouped convolutions, to hold the matrix form to."""
    radius = int(np.ceil(3 * sigma))
    t = torch.arange(-radius, radius + 1, dtype=torch.float32)
    kernel = torch.exp(-0.5 * (t / sigma) ** 2)
    kernel = kernel / kernel.sum()
    c = images.shape[1]
    out = torch.nn.functional.pad(images, (radius, radius, 0, 0), mode="reflect")
    out = torch.nn.functional.conv2d(out, kernel.view(1, 1, 1, -1).expand(c, 1, 1, -1), groups=c)
    out = torch.nn.functional.pad(out, (0, 0, radius, radius), mode="reflect")
    return torch.nn.functional.conv2d(out, kernel.view(1, 1, -1, 1).expand(c, 1, -1, 1), groups=c)


@pytest.mark.parametrize("shape,sigma", [((2, 3, 32, 32), 1.0), ((1, 3, 16, 24), 2.3), ((3, 1, 12, 9), 0.7)])
def test_blur_matrices_equal_reflect_padded_convolution(shape, sigma):
    x = torch.rand(*shape, generator=torch.Generator().manual_seed(0))
    torch.testing.assert_close(gaussian_blur(x, sigma), _conv_blur(x, sigma), atol=1e-6, rtol=1e-5)


def test_scorer_composition_is_eq2_over_every_object(trained, scenes):
    """The scorer's cached context (background and placed objects summed once) plus object i at P
    states is Eq. (2)'s softmax over all of them, as SceneModel.compose computes it."""
    _, _, test = scenes
    image = prepare(test.inputs, (64, 64)).images[0]  # [C, H, W]
    z = trained.latents.detach()[:3]  # [3, N, d_z]: three training states as candidates
    scorer = GridScorer(trained, image, 2, {0: z[0, 0]})
    composed = scorer.composition.values(trained, 1, z[:, 1])  # [3, G, C]
    full = torch.stack([z[0, 0].expand(3, -1), z[:, 1]], dim=1)  # object 0 placed, object 1 searched
    expected, _ = trained.compose(scorer.composition.x.expand(3, -1, -1), full)
    torch.testing.assert_close(composed, expected, atol=1e-5, rtol=1e-4)


def test_windowed_scorer_is_eq2_with_each_object_inside_its_window(trained, scenes):
    """With windows, an object takes part in Eq. (2) inside its window only: the scorer's images equal
    that softmax computed from every expert on the whole grid; a window over the whole image changes
    nothing; and composition_errors agrees with the scorer on the same states."""
    _, _, test = scenes
    image = prepare(test.inputs, (64, 64)).images[0]  # [C, H, W]
    z = trained.latents.detach()[:3]  # [3, N, d_z]
    windows = torch.tensor([[[-0.9, -0.8], [0.1, 0.3]], [[-0.2, -0.5], [0.7, 0.9]]])  # [N, 2, D]
    scorer = GridScorer(trained, image, 2, {0: z[0, 0]}, windows=windows)
    x = scorer.composition.x  # [G, 2]
    inside = [((x >= w[0]) & (x <= w[1])).all(dim=1) for w in windows]
    assert 0 < int(inside[1].sum()) < len(x)
    with torch.no_grad():
        colours, logits = [], []
        for i, states in ((0, z[0, 0].expand(3, -1)), (1, z[:, 1])):
            colour, logit, _ = trained.expert(i, x.expand(3, -1, -1), states)
            colours.append(colour)
            logits.append(logit.masked_fill(~inside[i], -torch.inf))
        colours.append(trained.background_colour(x).expand(3, -1, -1))
        logits.append(trained.background_logit.expand(3, len(x)))
        weights = torch.softmax(torch.stack(logits, -1), -1)  # [3, G, 3]
        expected = (weights[..., None] * torch.stack(colours, -2)).sum(-2)  # [3, G, C]
        expected = expected.transpose(1, 2).reshape(3, 3, 32, 32)
        torch.testing.assert_close(scorer.render(trained, 1, z[:, 1]), expected, atol=1e-5, rtol=1e-4)
        every = torch.tensor([[[-1.0, -1.0], [1.0, 1.0]]] * 2)
        whole = GridScorer(trained, image, 2, {0: z[0, 0]}, windows=every).errors(trained, 1, z[:, 1], 1.0)
        plain = GridScorer(trained, image, 2, {0: z[0, 0]}).errors(trained, 1, z[:, 1], 1.0)
        torch.testing.assert_close(whole, plain)
        sharp = GridScorer(trained, image, 1, {0: z[0, 0]}, windows=windows).errors(trained, 1, z[:, 1], 0.0)
        joint = torch.stack([z[0, 0].expand(3, -1), z[:, 1]], dim=1)
        target = ImageTarget(image, windows=windows)
        torch.testing.assert_close(target.composition_errors(trained, joint), sharp, atol=1e-6, rtol=1e-4)
        # the point scorer (a volume's) on the same points windows the same way
        values = target.image.reshape(3, -1).T  # [G, C]
        points = PointTarget(pixel_grid(64, 64), values, windows=windows)
        torch.testing.assert_close(points.scorer(trained, 1, {0: z[0, 0]}).errors(trained, 1, z[:, 1], 0.0),
                                   sharp, atol=1e-6, rtol=1e-4)
        torch.testing.assert_close(points.composition_errors(trained, joint), sharp, atol=1e-6, rtol=1e-4)


def test_search_leaves_the_models_gradients_alone(trained, scenes, corners):
    """The refinement differentiates with respect to the latents only: no weight records a gradient,
    and each parameter's requires_grad is as before."""
    _, _, test = scenes
    flags = [p.requires_grad for p in trained.parameters()]
    grads = [None if p.grad is None else p.grad.clone() for p in trained.parameters()]
    search(trained, test.inputs.images[0], corners, SearchConfig(refine_steps=3), test.inputs.masks[0],
           seed=0)
    assert [p.requires_grad for p in trained.parameters()] == flags and any(flags)
    for p, before in zip(trained.parameters(), grads):
        assert (p.grad is None) if before is None else torch.equal(p.grad, before)


def test_training_reconstruction(trained, scenes):
    assert training_psnr(trained, prepare(scenes[1].inputs, (64, 64))).mean() > 30.0


def test_corner_sets_span_the_training_latents(trained, corners):
    assert len(corners) == 2
    for i, c in enumerate(corners):
        assert 3 <= len(c) <= 12 and c.shape[1] == 8
        z = trained.latents[:, i].detach().numpy()
        assert all(np.any(np.all(z == row, axis=1)) for row in c)  # corners are trained embeddings


def test_relabel_gives_k_by_l_candidates(trained, scenes, corners):
    train = scenes[1]
    latents = relabel(trained, train.inputs, corners, SearchConfig(), seed=0)
    assert latents.z.shape == (12, 2, 2, 8) and latents.errors.shape == (12, 2)
    assert np.all(latents.errors[:, 0] <= latents.errors[:, 1])
    assert psnr(latents.errors[:, 0]).mean() > 30.0


def test_corner_sets_and_relabeling_do_not_depend_on_the_threads(trained, scenes, corners, monkeypatch):
    """Each training image's search draws from its own generator, so one thread and one per core
    give the same corner sets and candidates; and the model leaves the threads unfrozen."""
    train = scenes[1]
    config = SearchConfig(num_samples=16, refine_steps=4, max_corners=5)
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    two = find_corner_sets(trained, train.inputs, config, seed=3)
    two_latents = relabel(trained, train.inputs, two, config, seed=3)
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    one = find_corner_sets(trained, train.inputs, config, seed=3)
    one_latents = relabel(trained, train.inputs, one, config, seed=3)
    assert all(np.array_equal(a, b) for a, b in zip(one, two))
    assert np.array_equal(one_latents.z, two_latents.z)
    assert np.array_equal(one_latents.errors, two_latents.errors)
    assert all(p.requires_grad for p in trained.parameters()) and not trained._frozen


def test_relabel_keeps_relabel_candidates_per_image(trained, scenes, corners):
    train = scenes[1]
    config = SearchConfig(relabel_candidates=4, relabel_threshold=3.0)
    latents = relabel(trained, train.inputs, corners, config, seed=0)
    assert latents.z.shape == (12, 4, 2, 8)
    assert np.all(np.diff(latents.errors, axis=1) >= 0)  # best first
    distinct = [len({row.tobytes() for row in latents.z[k]}) for k in range(12)]
    assert max(distinct) > 2  # more alternatives than inference's L = 2 survive the threshold


def test_held_out_search_masks_and_psnr(trained, scenes, corners):
    _, train, test = scenes
    relabeled = psnr(relabel(trained, train.inputs, corners, SearchConfig(), seed=0).errors[:, 0]).mean()
    ious, psnrs = [], []
    for k in range(len(test.inputs.images)):
        result = search(trained, test.inputs.images[k], corners, SearchConfig(), test.inputs.masks[k], seed=0)
        area = test.inputs.masks[k].sum(axis=(1, 2))
        assert result.order == list(np.argsort(-area, kind="stable"))  # larger boxes are searched first
        assert result.latents.shape[1:] == (2, 8) and result.masks.shape == (2, 64, 64)
        assert np.all(np.diff(result.errors) >= 0)
        pred, true = result.masks > 0.5, test.true_masks[k]
        ious.append([mask_iou(p, t) for p, t in zip(pred, true)])
        psnrs.append(psnr(result.errors[0]))
    assert np.all(np.mean(ious, axis=0) >= 0.8), np.mean(ious, axis=0)
    assert np.mean(psnrs) >= relabeled - 2.0, (np.mean(psnrs), relabeled)


def test_convex_weights_move_monotonically_along_a_sweep(trained, scenes, corners):
    """The disc slides along x; the weights' implied position sum_j alpha_j x(c_j) must follow it."""
    _, train, _ = scenes
    z = trained.latents[:, 0].detach().numpy()
    corner_x = np.array(
        [train.positions[np.flatnonzero(np.all(z == c, axis=1))[0], 0, 0] for c in corners[0]]
    )
    xs = np.linspace(18, 46, 6)
    sweep = scenes_at(
        scenes[0], np.stack([xs, np.full(6, 16.0)], 1), np.tile([[32.0, 43.0]], (6, 1)), np.full(6, 12.0)
    )
    implied = []
    for k in range(6):
        result = search(trained, sweep.inputs.images[k], corners, SearchConfig(), seed=0)
        implied.append(float(result.weights[0][0] @ corner_x))
    assert np.all(np.diff(implied) > 0), implied
    assert np.corrcoef(implied, xs)[0, 1] > 0.95


def test_scene_figure_is_written(trained, scenes, corners, tmp_path):
    test = scenes[2]
    result = search_and_write_figure(tmp_path / "fig.png", trained, test.inputs.images[0], corners, seed=0)
    assert result.reconstruction.shape == (64, 64, 3)
    png = imread(tmp_path / "fig.png")
    assert png.shape[1] > 3 * png.shape[0]  # input, reconstruction, two mask panels side by side
    write_scene_figure(tmp_path / "three.png", test.inputs.images[0], result.reconstruction, result.masks[:1])
    assert imread(tmp_path / "three.png").shape[1] < png.shape[1]  # one mask panel fewer


def test_corner_sets_need_two_images(trained, scenes):
    one = SceneInputs(scenes[1].inputs.images[:1], scenes[1].inputs.masks[:1])
    with pytest.raises(LangcompoError):
        find_corner_sets(trained, one)


def test_refining_the_weights_keeps_the_latent_in_the_hull_and_lowers_the_error(trained, scenes, corners):
    """refine_space="weights": the result is a convex mix of the corners (weights on the simplex,
    reproducing the latent exactly), and refinement improves on the sampled candidates alone."""
    _, _, test = scenes
    image, masks = test.inputs.images[0], test.inputs.masks[0]
    sampled = search(trained, image, corners, SearchConfig(refine_steps=0), masks, seed=0)
    on_hull = search(trained, image, corners, SearchConfig(refine_space="weights", refine_lr=0.05),
                     masks, seed=0)
    for i in range(2):
        w = on_hull.weights[i][0]
        assert np.all(w >= -1e-6) and abs(w.sum() - 1.0) < 1e-5
        # weights re-fitted by convex_weights
        np.testing.assert_allclose(w @ corners[i], on_hull.latents[0, i], atol=1e-3)
    assert on_hull.errors[0] < sampled.errors[0]
    with pytest.raises(ValueError, match="refine_space"):
        SearchConfig(refine_space="corners")
