"""An anchored scene model through the whole pipeline at CI size: its states [z_i, a_i] reach the
relabel file, the motion model and a generation, the anchors being the box centres of coarse masks."""

import numpy as np
import pytest
import torch
from tiny_run import TINY

from langcompo.data.dataset import load_dataset
from langcompo.pipeline import PipelineConfig, Run, demo_oracle, train
from langcompo.pipeline.perception import perceive, training_masks
from langcompo.scene.data import box_centres, resize_masks
from langcompo.sim.collect import collect

pytestmark = [pytest.mark.sim, pytest.mark.slow]
PROMPTS = ["ball", "box"]


@pytest.fixture(scope="module")
def anchored(tmp_path_factory):
    torch.set_num_threads(1)
    tmp = tmp_path_factory.mktemp("anchored")
    data = tmp / "bib.h5"
    collect("ball_in_box", 3, "train", 0, data)
    config = TINY.with_overrides({"scene_model": {"anchored": True}})
    return data, train("ball_in_box", data, tmp / "run", config)


def test_states_reach_relabeling_and_the_motion_model(anchored):
    data, run = anchored
    assert isinstance(run.config, PipelineConfig) and run.scene.config.anchored
    d_z, size = run.scene.config.latent_dim, tuple(run.scene.config.image_size)
    assert run.latents.z.shape[0] == 3 and run.latents.z.shape[2:] == (2, d_z + 2)
    assert run.motion.latent_dim == d_z + 2 and all(c.shape[1] == d_z for c in run.corners)
    again = Run.load(run.folder)  # the anchor buffers are saved with the scene model
    assert torch.equal(again.scene.train_anchors, run.scene.train_anchors)
    np.testing.assert_allclose(run.latents.z[:, :, :, d_z:],
                               np.broadcast_to(run.scene.train_anchors.numpy()[:, None],
                                               run.latents.z[:, :, :, d_z:].shape))
    demo = load_dataset(data).demos[0]
    coarse = training_masks(perceive(demo.image, PROMPTS, "segmenter", demo_oracle(demo, PROMPTS)).masks)
    np.testing.assert_allclose(run.scene.train_anchors[0].numpy(), box_centres(resize_masks(coarse, size)))


def test_generation_searches_with_the_perceived_anchors(anchored):
    data, run = anchored
    demo = load_dataset(data).demos[1]
    result = run.generate(demo.image, PROMPTS, demo_oracle(demo, PROMPTS))
    d_z, size = run.scene.config.latent_dim, tuple(run.scene.config.image_size)
    assert result.latents.shape[1:] == (2, d_z + 2) and result.trajectory.mu.shape == (run.spec.T, 7)
    expected = box_centres(resize_masks(training_masks(result.perceived.masks), size))  # [N, 2]
    np.testing.assert_allclose(result.latents[0, :, d_z:], expected)
    # a training image: the search's anchors are those the model was trained with
    np.testing.assert_allclose(expected, run.scene.train_anchors[1].numpy())
