"""pick_to_bowl's training defaults at CI size: anchored states whose anchors hold each mask's box
centre, extent and shape moments, and a motion model that reads the anchors alone, so the pick
object's mask features (which tell its category's grasp height) move the trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from langcompo.scene.data import mask_extents, mask_shapes
from langcompo.sim.dataset import load_dataset
from tests.tiny_run import tiny_run


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return tiny_run(tmp_path_factory.mktemp("pick_to_bowl"), "pick_to_bowl", demos=3)


def test_pick_to_bowl_reads_each_masks_centre_extent_and_shape(run):
    config, d_z = run.scene.config, run.scene.config.latent_dim
    assert config.anchored and config.anchor_extent and config.anchor_shape
    assert run.motion.config.read_from == (d_z,)
    assert run.config.motion.input_noise == 0.5 and run.config.motion.noise_from == (d_z + 3,)
    states = run.latents.z[:, 0]  # [K, N, d_z + 7]
    assert states.shape[1:] == (2, d_z + 7)
    dataset = load_dataset(run.header["dataset"], task="pick_to_bowl")
    true = np.stack([d.true_masks() for d in dataset.demos[: len(states)]])  # [K, N, H, W]
    np.testing.assert_allclose(states[..., d_z + 2], mask_extents(true), atol=1e-6)
    np.testing.assert_allclose(states[..., d_z + 3 :], mask_shapes(true), atol=1e-6)
    base = run.motion.generate(states[0]).mu  # [T, 7]

    def moved(slot: int, numbers: slice) -> float:
        shifted = states[0].copy()
        shifted[slot, numbers] += 0.5
        return float(np.abs(run.motion.generate(shifted).mu - base).max())

    assert moved(0, slice(0, d_z)) == 0.0  # the latents do not move it
    assert moved(0, slice(d_z + 2, d_z + 3)) > 1e-4  # the pick object's extent does
    assert moved(0, slice(d_z + 3, None)) > 1e-4  # and its shape moments
