"""Training: deterministic for a seed, checkpointed, resumable after an interruption, saved and loaded."""

import json

import numpy as np
import pytest
import torch

import langcompo.scene.train as train_module
from langcompo.errors import CheckpointError
from langcompo.scene import SceneModel, SceneModelConfig, SceneTrainConfig, StageConfig, train_scene_model
from langcompo.scene.synthetic import SyntheticSceneConfig, make_scenes
from langcompo.scene.train import sample_bilinear, sample_nearest

TINY_MODEL = SceneModelConfig(image_size=(32, 32), object_width=16, background_width=16, deform_width=16)
TINY_TRAIN = SceneTrainConfig(
    background=StageConfig(steps=6, lr=2e-3, batch_size=128),
    objects=StageConfig(steps=6, lr=2e-3, batch_size=128),
    joint=StageConfig(steps=6, lr=1e-3, batch_size=128),
    checkpoint_every=4,
)


@pytest.fixture(scope="module")
def tiny_inputs():
    return make_scenes(SyntheticSceneConfig(), 4, "train", seed=0).inputs


def _state(model):
    return {k: v.clone() for k, v in model.state_dict().items()}


def test_same_seed_same_weights_other_seed_differs(tiny_inputs):
    a = _state(train_scene_model(tiny_inputs, TINY_MODEL, TINY_TRAIN, seed=1))
    b = _state(train_scene_model(tiny_inputs, TINY_MODEL, TINY_TRAIN, seed=1))
    c = _state(train_scene_model(tiny_inputs, TINY_MODEL, TINY_TRAIN, seed=2))
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not torch.equal(a["latents"], c["latents"])


def test_interrupted_run_resumes_to_the_same_model(tiny_inputs, tmp_path, monkeypatch):
    reference = _state(train_scene_model(tiny_inputs, TINY_MODEL, TINY_TRAIN, tmp_path / "full", seed=3))
    saves = {"n": 0}
    original = train_module._save_state

    def save_then_die(*args, **kwargs):
        original(*args, **kwargs)
        saves["n"] += 1
        if saves["n"] == 3:  # mid-way through the object stage (steps 4, 6 | 4 ...)
            raise KeyboardInterrupt

    monkeypatch.setattr(train_module, "_save_state", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        train_scene_model(tiny_inputs, TINY_MODEL, TINY_TRAIN, tmp_path / "cut", seed=3)
    assert (tmp_path / "cut" / "train_state").is_dir() and not (tmp_path / "cut" / "training.json").exists()
    monkeypatch.setattr(train_module, "_save_state", original)
    resumed = _state(train_scene_model(tiny_inputs, TINY_MODEL, TINY_TRAIN, tmp_path / "cut", seed=3))
    assert all(torch.equal(reference[k], resumed[k]) for k in reference)
    assert not (tmp_path / "cut" / "train_state").exists()


def test_finished_run_is_loaded_and_mismatch_is_refused(tiny_inputs, tmp_path):
    model = train_scene_model(tiny_inputs, TINY_MODEL, TINY_TRAIN, tmp_path, seed=0)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert set(metrics["seconds"]) == {"background", "objects", "joint"} and len(metrics["train_psnr"]) == 4
    again = train_scene_model(tiny_inputs, TINY_MODEL, TINY_TRAIN, tmp_path, seed=0)
    assert torch.equal(again.latents, model.latents)
    with pytest.raises(CheckpointError):
        train_scene_model(tiny_inputs, TINY_MODEL, TINY_TRAIN, tmp_path, seed=1)
    loaded = SceneModel.load(tmp_path)
    z = model.latents[0].detach()
    assert torch.equal(loaded.render(z, (20, 24))[0], model.render(z, (20, 24))[0])
    assert loaded.render(z, (20, 24))[1].shape == (2, 20, 24)


def test_load_reports_a_wrong_folder(tmp_path):
    with pytest.raises(CheckpointError):
        SceneModel.load(tmp_path / "nothing")


def test_samplers_hit_pixel_centres():
    images = torch.arange(2 * 3 * 4 * 5, dtype=torch.float32).reshape(2, 3, 4, 5)
    k = torch.tensor([1, 0])
    pts = torch.tensor(
        [[(2 * 2 + 1) / 5 - 1, (2 * 1 + 1) / 4 - 1], [-1 + 1 / 5, -1 + 1 / 4]]
    )  # pixel (r1,c2), (0,0)
    out = sample_bilinear(images, k, pts)
    np.testing.assert_allclose(
        out.numpy(), [images[1, :, 1, 2].numpy(), images[0, :, 0, 0].numpy()], atol=1e-5
    )
    masks = torch.zeros(2, 1, 4, 5, dtype=torch.bool)
    masks[1, 0, 1, 2] = True
    assert sample_nearest(masks, k, pts)[:, 0].tolist() == [True, False]
