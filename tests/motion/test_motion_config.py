"""Pinned defaults and validation of the motion configs."""

import pytest

from langcompo.motion.configuration import MotionConfig, MotionTrainConfig


def test_model_defaults_pinned():
    c = MotionConfig()
    assert (c.hidden, c.num_layers, c.num_frequencies, c.cond_hidden, c.num_score_basis) == (128,
                                                                                             3, 12, 64, 16)
    assert (c.gating, c.latent_scores, c.sigma_floor, c.std_floor) == (True, False, 1e-3, 1e-3)
    assert MotionConfig.VERSION == 1


def test_train_defaults_pinned():
    c = MotionTrainConfig()
    assert (c.max_steps, c.batch_size, c.lr, c.final_lr_ratio, c.grad_clip) == (2000, 16, 3e-3, 0.05, 1.0)
    assert c.gating_entropy == 0.1
    assert (c.latent_dropout, c.dropout_warmup, c.val_fraction, c.eval_every, c.patience) == (0.3, 0.3,
                                                                                              0.15, 50, 10)
    assert c.model == MotionConfig()


def test_round_trip_through_dict():
    c = MotionTrainConfig(model=MotionConfig(gating=False, hidden=32), max_steps=7)
    assert MotionTrainConfig.from_dict(c.to_dict()) == c


@pytest.mark.parametrize(
    "make",
    [
        lambda: MotionConfig(hidden=0),
        lambda: MotionConfig(sigma_floor=0.0),
        lambda: MotionTrainConfig(latent_dropout=1.0),
        lambda: MotionTrainConfig(val_fraction=1.0),
        lambda: MotionTrainConfig(gating_entropy=-0.1),
    ],
)
def test_invalid_values_are_rejected(make):
    with pytest.raises(ValueError):
        make()


def test_unknown_keys_are_rejected():
    with pytest.raises(ValueError, match="unknown"):
        MotionConfig.from_dict({"hidden": 8, "width": 3})
