"""State encoding, gripper-edge cutting into executor segments, MED."""

import numpy as np
import pytest

from langcompo.motion.rotations import quat_angle
from langcompo.motion.synthetic import demo_trajectory
from langcompo.motion.trajectory import (
    decode_states,
    encode_states,
    gripper_edges,
    med_cm,
    phase_gating,
    segments,
)
from langcompo.types import Trajectory


def make_trajectory(gripper: np.ndarray) -> Trajectory:
    T = len(gripper)
    mu = np.zeros((T, 7))
    mu[:, 0] = np.arange(T)  # x = step index, to check which poses land in which segment
    mu[:, 3] = np.linspace(0, 0.5, T)  # a rotation about x relative to quat0
    mu[:, 6] = gripper
    return Trajectory(t=np.linspace(0, 1, T), mu=mu, sigma=np.ones((T, 7)), gating=np.full((T, 2), 0.5),
                      quat0=np.array([0.0, 1.0, 0.0, 0.0]))


def test_gripper_edges_find_falling_and_rising_edges():
    g = np.array([1.0, 0.9, 0.2, -0.3, -1.0, -0.8, 0.1, 1.0])
    assert gripper_edges(g).tolist() == [3, 6]
    assert gripper_edges(np.ones(5)).tolist() == []


def test_segments_partition_the_trajectory_and_carry_the_next_command():
    g = np.r_[np.full(10, 0.95), np.full(12, -0.97), np.full(8, 0.9)]
    segs = segments(make_trajectory(g))
    assert [(s.start, s.stop) for s in segs] == [(0, 10), (10, 22), (22, 30)]
    assert [(s.gripper, s.gripper_after) for s in segs] == [(1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
    assert segs[1].tcp_pos[:, 0].tolist() == list(range(10, 22))
    assert all(s.tcp_quat.shape == (s.stop - s.start, 4) for s in segs)
    assert np.allclose(np.linalg.norm(segs[0].tcp_quat, axis=-1), 1.0)


def test_segments_of_constant_gripper_is_one_segment():
    segs = segments(make_trajectory(np.full(15, -1.0)))
    assert len(segs) == 1 and (segs[0].start, segs[0].stop) == (0, 15)
    assert segs[0].gripper == segs[0].gripper_after == -1.0


def test_encode_decode_round_trip_on_a_demo():
    pos, quat, grip = demo_trajectory(np.array([[0.05, -0.1, 0.02], [-0.05, 0.1, 0.02]]))
    states = encode_states(pos[None], quat[None], grip[None], quat[0])
    assert states.shape == (1, len(pos), 7)
    assert np.allclose(states[0, 0, 3:6], 0.0)  # the reference orientation is the origin
    p, q, g = decode_states(states[0], quat[0])
    assert np.allclose(p, pos) and np.allclose(g, grip)
    assert np.max(quat_angle(q, quat)) < 1e-6


def test_med_cm():
    a = np.zeros((4, 3))
    b = np.array([[0.01, 0, 0], [0, 0.02, 0], [0, 0, 0.03], [0, 0, 0]])
    assert med_cm(a, b) == pytest.approx(1.5)
    with pytest.raises(ValueError):
        med_cm(a, b[:3])


def test_phase_gating_averages_a_window():
    w = np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]])
    assert np.allclose(phase_gating(w, 0, 2), [0.75, 0.25])
