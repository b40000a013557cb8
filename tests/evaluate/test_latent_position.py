"""bench.latent_position's measures: leave-one-out R^2 and the mask's image descriptors."""

import numpy as np

from bench.latent_position import image_descriptors, loo_error_cm, loo_r2, quadratic


def test_loo_r2_is_one_for_a_linear_code_and_low_for_a_scrambled_one():
    rng = np.random.default_rng(0)
    z = rng.normal(size=(20, 3))
    position = z @ np.array([[2.0, 0.0], [0.5, -1.0], [0.0, 3.0]]) + 1.0  # [K, 2], linear in z
    assert np.allclose(loo_r2(z, position), 1.0)
    scrambled = position[rng.permutation(20)]
    assert max(loo_r2(z, scrambled)) < 0.5
    assert loo_r2(z[:7], position[:7]) is None  # fewer than 2 (F + 1) points: each fit interpolates


def test_quadratic_features_fit_a_quadratic_map():
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, size=(30, 2))
    y = (x[:, :1] * x[:, 1:] + x[:, :1] ** 2)  # [K, 1]
    assert quadratic(x).shape == (30, 2 + 3)
    assert loo_r2(quadratic(x), y)[0] > 0.999 and loo_r2(x, y)[0] < 0.5


def test_image_descriptors_are_centroid_and_sqrt_area():
    seg = np.zeros((10, 12), np.int32)
    seg[2:6, 3:7] = 5  # a 4 x 4 square: centroid (4.5, 3.5), sqrt(area) 4
    assert np.allclose(image_descriptors(seg, 5), [4.5, 3.5, 4.0])
    assert np.isnan(image_descriptors(seg, 9)).all()


def test_loo_error_is_zero_for_an_exact_map_and_grows_with_noise():
    rng = np.random.default_rng(2)
    x = rng.uniform(-1, 1, size=(20, 3))
    world = x @ rng.normal(size=(3, 3)) * 0.1  # metres, linear in the features
    assert loo_error_cm(x, world) < 1e-6
    noisy = world + rng.normal(scale=0.01, size=world.shape)  # 1 cm per axis
    assert 0.5 < loo_error_cm(x, noisy) < 5.0
