"""The robustness perturbations: what they change and what they must keep."""

import numpy as np
import pytest

from langcompo.data.dataset import Dataset
from langcompo.errors import LangcompoError
from langcompo.evaluate import robustness
from langcompo.evaluate.data import subset
from langcompo.motion.rotations import quat_normalize
from langcompo.sim.spec import load_task
from langcompo.types import Demo, gripper_edges


def _demo(seed: int, T: int = 40) -> Demo:
    rng = np.random.default_rng(seed)
    seg = np.zeros((32, 32), np.int32)
    seg[4:14, 4:14] = 7  # slot 0: a 10x10 square
    seg[18:30, 16:28] = 9  # slot 1
    t = np.linspace(0, 1, T)
    pos = np.stack([t, t**2, np.sin(3 * t)], -1).astype(np.float32)
    angle = 0.8 * t
    quat = np.stack([np.cos(angle / 2), np.sin(angle / 2), 0 * t, 0 * t], -1).astype(np.float32)
    return Demo(
        image=rng.integers(0, 255, (32, 32, 3), dtype=np.uint8), segmentation=seg,
        coarse_masks=np.stack([seg == 7, seg == 9]), tcp_pos=pos, tcp_quat=quat,
        gripper=np.where((np.arange(T) >= 15) & (np.arange(T) < 30), -1.0, 1.0).astype(np.float32),
        phases=np.array([0, 15, 30], np.int32), seed=seed, instances=["a", "b"],
        slot_ids=np.array([7, 9], np.int32),
    )


@pytest.fixture
def dataset() -> Dataset:
    return Dataset("ball_in_box", "digest", "train", [_demo(k) for k in range(6)],
                   [f"layout{k}" for k in range(6)], {"source": "synthetic"})


def test_incomplete_masks_cuts_exactly_k_demos_in_half(dataset):
    out = robustness.incomplete_masks(dataset, k=2, seed=3)
    changed = [k for k, (a,
                         b) in enumerate(zip(dataset.demos, out.demos)) if not np.array_equal(a.segmentation,
                                                                                              b.segmentation)]
    assert len(changed) == 2
    for k in changed:
        before, after = dataset.demos[k], out.demos[k]
        cut = [s for s in range(2) if not np.array_equal(before.true_masks()[s], after.true_masks()[s])]
        assert len(cut) == 1
        old, new = before.true_masks()[cut[0]], after.true_masks()[cut[0]]
        assert not (new & ~old).any(), "a cut mask must be a subset of the original"
        assert 0.25 < new.sum() / old.sum() < 0.75
        assert after.coarse_masks[cut[0]].sum() < before.coarse_masks[cut[0]].sum() or new.sum() < old.sum()
    again = robustness.incomplete_masks(dataset, k=2, seed=3)
    assert again.demos[changed[0]].segmentation.tolist() == out.demos[changed[0]].segmentation.tolist()
    assert "incomplete_masks" in out.meta["source"]


def test_temporal_warp_keeps_phase_boundaries_and_moves_timing_inside(dataset):
    out = robustness.temporal_warp(dataset, strength=0.6, seed=0)
    moved = 0.0
    for a, b in zip(dataset.demos, out.demos):
        assert np.allclose(a.tcp_pos[a.phases], b.tcp_pos[b.phases])  # phase starts are where they were
        assert gripper_edges(a.gripper).tolist() == gripper_edges(b.gripper).tolist()
        assert np.allclose(np.linalg.norm(b.tcp_quat, axis=-1), 1.0, atol=1e-5)
        moved = max(moved, float(np.abs(a.tcp_pos - b.tcp_pos).max()))
    assert moved > 1e-3
    same = robustness.temporal_warp(dataset, strength=0.0, seed=0)
    assert all(np.allclose(a.tcp_pos, b.tcp_pos) for a, b in zip(dataset.demos, same.demos))


def test_warp_indices_are_monotone_and_bounded():
    rng = np.random.default_rng(0)
    for _ in range(20):
        src = robustness.warp_indices(np.array([0, 7, 20, 33]), 50, 0.95, rng)
        assert (np.diff(src) > 0).all() and src[0] == 0 and src[-1] <= 49
        assert src[[7, 20, 33]].tolist() == [7, 20, 33]
    with pytest.raises(ValueError, match="monotone"):
        robustness.temporal_warp(Dataset("t", "d", "train", []), strength=1.0, seed=0)


def test_quaternion_resampling_stays_on_the_rotation_path(dataset):
    demo = robustness.warp_demo(dataset.demos[0], 0.5, np.random.default_rng(1))
    angle = 2 * np.arctan2(demo.tcp_quat[:, 1], demo.tcp_quat[:, 0])
    assert (np.diff(angle) >= -1e-6).all()  # the x rotation still only increases
    assert np.allclose(quat_normalize(demo.tcp_quat), demo.tcp_quat, atol=1e-5)


def test_distractors_are_added_from_categories_other_than_the_slots():
    spec = load_task("ball_in_box")
    assert spec.distractors == 0
    out = robustness.with_distractors(spec, 2, ("ball", "cube", "cylinder"))
    assert out.distractors == 2 and out.distractor_categories == ("cube", "cylinder")
    assert out.slots == spec.slots and out.digest != spec.digest


def test_subset_takes_the_first_n_and_refuses_more(dataset):
    sub = subset(dataset, 4, "pool[:4]")
    assert [d.seed for d in sub.demos] == [0, 1, 2, 3] and sub.layouts == ["layout0", "layout1",
                                                                           "layout2", "layout3"]
    assert sub.meta["source"] == "pool[:4]"
    with pytest.raises(LangcompoError, match="needs 7"):
        subset(dataset, 7, "pool")
