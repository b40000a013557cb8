"""A small scene model trained once per test session on synthetic scenes (about 30 s on 1 thread)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from langcompo.scene import (
    SceneModelConfig,
    SceneTrainConfig,
    SearchConfig,
    StageConfig,
    find_corner_sets,
    train_scene_model,
)
from langcompo.scene.synthetic import SyntheticSceneConfig, make_scenes

SMALL_TRAIN = SceneTrainConfig(
    background=StageConfig(steps=400, lr=2e-3, batch_size=2048),
    objects=StageConfig(steps=400, lr=2e-3, batch_size=1024),
    joint=StageConfig(steps=150, lr=1e-3, batch_size=2048),
)


@pytest.fixture(autouse=True, scope="session")
def _one_thread():
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def scenes():
    config = SyntheticSceneConfig()
    return config, make_scenes(config, 12, "train", seed=0), make_scenes(config, 6, "test", seed=1)


@pytest.fixture(scope="session")
def trained(scenes):
    _, train, _ = scenes
    return train_scene_model(train.inputs, SceneModelConfig(), SMALL_TRAIN, seed=0)


@pytest.fixture(scope="session")
def corners(trained, scenes) -> list[np.ndarray]:
    return find_corner_sets(trained, scenes[1].inputs, SearchConfig(), seed=0)
