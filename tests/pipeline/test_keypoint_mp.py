"""Keypoint MP (the ``keypoints`` recipe): the temporal mixture of experts on the masks' box centres,
extents and shape moments, with no neural field: its scene model trains no step and no latent
number reaches the trajectory."""

import numpy as np

from langcompo.pipeline import train, with_recipe
from langcompo.sim.spec import load_task
from tests.tiny_run import TINY, tiny_run, trajectory_shift


def test_keypoint_mp_trains_no_field_and_reads_only_the_mask_features(tmp_path_factory):
    shared = tiny_run(tmp_path_factory.getbasetemp() / "tiny_ball_in_box")  # its data, shared
    spec = load_task("ball_in_box")
    config = with_recipe(TINY, spec, "keypoints")
    run = train("ball_in_box", shared.header["dataset"], tmp_path_factory.mktemp("kmp") / "run", config)
    stages = run.config.scene_train
    assert (stages.background.steps, stages.objects.steps, stages.joint.steps) == (0, 0, 0)
    d_z = run.scene.config.latent_dim
    state = run.latents.z[0, 0]  # [N, d_z + 7]
    assert state.shape == (len(spec.slots), d_z + 7)
    for slot in range(len(spec.slots)):
        assert trajectory_shift(run, state, slot, slice(0, d_z)) == 0.0  # the latents: not read
    assert max(trajectory_shift(run, state, s, slice(d_z, d_z + 2)) for s in range(2)) > 1e-4  # centres
    assert np.isfinite(run.motion.generate(state).mu).all()
