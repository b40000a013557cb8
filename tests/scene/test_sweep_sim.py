"""On ManiSkill renders: the shipped model's convex weights follow the ball along a sweep."""

from pathlib import Path

import numpy as np
import pytest

from bench.data import ensure_dataset
from bench.scene_sweep_sim import sweep
from langcompo.pipeline import Run
from langcompo.sim.dataset import load_dataset

MODEL = Path(__file__).resolve().parents[2] / "tasks" / "models" / "ball_in_box"


@pytest.mark.slow
def test_convex_weights_follow_the_ball_along_x_on_renders():
    run = Run.load(MODEL)
    data = load_dataset(ensure_dataset(run.header["dataset"], run.task, "train", seed=0, uniform=False,
                                       demos=run.header["demos"]), task=run.task)
    result = sweep(run, data, steps=5)
    assert result["monotone"], result["implied_x"]
    assert result["correlation"] > 0.95
    assert np.ptp(result["implied_y"]) < 0.02  # the ball's y did not move; neither may its implied y
