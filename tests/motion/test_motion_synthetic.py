"""The motion model on the synthetic task: held-out MED under 1 cm and gating that follows the phases.

One training run with the default config (20 demonstrations x 8 candidates, the benchmark's size)
is shared by the tests; the "w/o gating" ablation is marked slow.
"""

import matplotlib.image
import numpy as np
import pytest

from langcompo.motion import (
    MotionConfig,
    MotionTrainConfig,
    med_cm,
    phase_gating,
    train_motion_model,
    write_gating_figure,
)
from langcompo.motion.synthetic import PHASES, SLOT_NAMES, SyntheticTask, phase_starts

STARTS = dict(zip([name for name, _ in PHASES], phase_starts().tolist()))
T = int(sum(n for _, n in PHASES))


def held_out_med(model, test) -> float:
    return float(np.mean([med_cm(model.generate(z).mu[:, :3], pos) for z, pos in zip(test.latents.z[:, 0],
                                                                                     test.tcp_pos)]))


@pytest.fixture(scope="module")
def task_data():
    task = SyntheticTask.create(0)
    rng = np.random.default_rng(1)
    return task.sample(20, 8, rng), task.sample(10, 1, rng, include_corners=False)


@pytest.fixture(scope="module")
def model(task_data):
    train, _ = task_data
    return train_motion_model(train.latents, train.tcp_pos, train.tcp_quat, train.gripper,
                              MotionTrainConfig(), seed=0)


def test_held_out_med_under_1cm(model, task_data):
    _, test = task_data
    assert held_out_med(model, test) < 1.0


def test_gating_follows_the_phases(model, task_data):
    _, test = task_data
    gating = np.stack([model.generate(z).gating for z in test.latents.z[:, 0]])  # [K, T, N]
    before_grasp = phase_gating(gating.mean(0), 0, STARTS["grasp"])
    place = phase_gating(gating.mean(0), STARTS["lower"], T)
    transport = gating.mean(0)[STARTS["transport"] : STARTS["lower"], 0]
    assert before_grasp[0] > 0.8  # the ball before the grasp
    assert place[1] > 0.8  # the box while lowering and releasing
    assert transport[:5].mean() > 0.5 > transport[-5:].mean()  # handed over during transport


def test_generated_gripper_edges_match_the_demonstration(model, task_data):
    _, test = task_data
    from langcompo.motion import segments

    segs = segments(model.generate(test.latents.z[0, 0]))
    assert [(s.start, s.stop) for s in segs] == [(0, STARTS["grasp"]), (STARTS["grasp"], STARTS["release"]),
                                                 (STARTS["release"], T)]
    assert [s.gripper_after for s in segs] == [-1.0, 1.0, 1.0]


def test_gating_figure_is_written(model, task_data, tmp_path):
    _, test = task_data
    path = write_gating_figure(tmp_path / "gating.png", model.generate(test.latents.z[0, 0]), SLOT_NAMES,
                               phase_starts())
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 300
    assert image[..., :3].std() > 0.05  # not blank
    with pytest.raises(ValueError, match="slot names"):
        write_gating_figure(tmp_path / "bad.png", model.generate(test.latents.z[0, 0]), ["ball"], [])


@pytest.mark.slow
def test_without_gating_also_fits_but_gating_is_uniform(model, task_data):
    train, test = task_data
    cfg = MotionTrainConfig(model=MotionConfig(gating=False))
    ablation = train_motion_model(train.latents, train.tcp_pos, train.tcp_quat, train.gripper, cfg, seed=0)
    assert held_out_med(ablation, test) < 2.5
    assert np.allclose(ablation.generate(test.latents.z[0, 0]).gating, 0.5)
