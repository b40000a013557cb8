"""pick_to_bowl's training defaults at CI size: anchored states whose anchors hold each mask's box
centre, extent and shape moments, and a motion model that reads the pick object's anchor and the
bowl's box centre alone, so the pick object's mask features (which tell its category's grasp
height) move the trajectory and the bowl's (which unseen bowls change) do not."""

from __future__ import annotations

import pytest

from tests.tiny_run import checked_feature_states, tiny_run, trajectory_shift


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return tiny_run(tmp_path_factory.mktemp("pick_to_bowl"), "pick_to_bowl", demos=3)


def test_pick_to_bowl_reads_each_masks_centre_extent_and_shape(run):
    config, d_z = run.scene.config, run.scene.config.latent_dim
    assert config.anchored and config.anchor_extent and config.anchor_shape
    assert run.motion.config.read_from == (d_z,) and run.motion.config.read_to == (d_z + 7, d_z + 2)
    assert run.config.motion.input_noise == 0.5 and run.config.motion.noise_from == (d_z + 3,)
    states = checked_feature_states(run)  # [K, N, d_z + 7]
    assert trajectory_shift(run, states[0], 0, slice(0, d_z)) == 0.0  # the latents do not move it
    assert trajectory_shift(run, states[0], 0, slice(d_z + 2, d_z + 3)) > 1e-4  # its extent does
    assert trajectory_shift(run, states[0], 0, slice(d_z + 3, None)) > 1e-4  # and its shape moments
    assert trajectory_shift(run, states[0], 1, slice(d_z, d_z + 2)) > 1e-4  # the bowl's box centre does
    assert trajectory_shift(run, states[0], 1, slice(d_z + 2, None)) == 0.0  # its extent and moments not
