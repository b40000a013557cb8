"""The issue's must-shows at full scale (default configs, 20 + 20 synthetic scenes): `make test-slow`."""

import time

import numpy as np
import pytest

from langcompo.scene import (
    SceneModelConfig,
    SceneTrainConfig,
    SearchConfig,
    find_corner_sets,
    psnr,
    relabel,
    search,
    train_scene_model,
)
from langcompo.scene.synthetic import SyntheticSceneConfig, make_scenes
from langcompo.types import mask_iou


@pytest.mark.slow
def test_default_model_meets_the_issue_targets():
    synth = SyntheticSceneConfig()
    train, test = make_scenes(synth, 20, "train", seed=0), make_scenes(synth, 20, "test", seed=1)
    model = train_scene_model(train.inputs, SceneModelConfig(), SceneTrainConfig(), seed=0)
    corners = find_corner_sets(model, train.inputs, SearchConfig(), seed=0)
    relabeled = psnr(relabel(model, train.inputs, corners, SearchConfig(), seed=0).errors[:, 0]).mean()
    ious, psnrs, cpu = [], [], []
    for k in range(20):
        began = time.process_time()
        r = search(model, test.inputs.images[k], corners, SearchConfig(), test.inputs.masks[k], seed=0)
        cpu.append(time.process_time() - began)
        pred, true = r.masks > 0.5, test.true_masks[k]
        ious.append([mask_iou(p, t) for p, t in zip(pred, true)])
        psnrs.append(psnr(r.errors[0]))
    assert relabeled > 33.0
    assert np.mean(psnrs) >= relabeled - 2.0
    assert np.all(np.mean(ious, axis=0) >= 0.8)
    assert np.mean(cpu) / 2 < 1.0  # CPU seconds per object, loose (the bench reports the number)
