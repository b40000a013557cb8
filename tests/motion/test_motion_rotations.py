"""Quaternion log/exp and the tangent-space orientation encoding (Sec. IV-D, Ude et al.)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from langcompo.motion.rotations import (
    make_continuous,
    quat_angle,
    quat_conj,
    quat_exp,
    quat_log,
    quat_mul,
    quats_to_tangent,
    tangent_to_quats,
)


def random_quats(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def axis_angle_quat(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([np.cos(angle / 2)[:, None], np.sin(angle / 2)[:, None] * axis], axis=-1)


def test_exp_inverts_log_on_random_quaternions_of_both_signs():
    q = random_quats(np.random.default_rng(0), 2000)  # w of both signs
    assert np.max(np.abs(quat_exp(quat_log(q)) - q)) < 1e-6


def test_log_matches_scipy_rotation_vector():
    q = random_quats(np.random.default_rng(1), 500)
    q[q[:, 0] < 0] *= -1  # scipy's rotvec uses the w >= 0 representative
    rotvec = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_rotvec()
    assert np.max(np.abs(2 * quat_log(q) - rotvec)) < 1e-6


def test_tangent_round_trip_on_random_rotations():
    rng = np.random.default_rng(2)
    quats = random_quats(rng, 3 * 50).reshape(3, 50, 4)
    quat0 = random_quats(rng, 1)[0]
    back = tangent_to_quats(quats_to_tangent(quats, quat0), quat0)
    assert np.max(quat_angle(back, quats)) < 1e-6
    # the representatives returned are the sign-continuous ones, component for component
    assert np.max(np.abs(back - make_continuous(quats, reference=quat0))) < 1e-6


def test_tangent_encodes_rotation_from_reference():
    rng = np.random.default_rng(3)
    quat0, q = random_quats(rng, 2)
    r = quats_to_tangent(q[None], quat0)[0]
    rel = quat_mul(q, quat_conj(quat0))
    expected = Rotation.from_quat(rel[[1, 2, 3, 0]]).as_rotvec()  # world-frame rotation taking q0 to q
    # q is first brought into q0's hemisphere, so the relative rotation is the w >= 0 one
    assert np.allclose(r, expected, atol=1e-6)


def test_tangent_round_trip_near_identity_is_exact():
    quat0 = np.array([0.0, 1.0, 0.0, 0.0])
    r = np.array([[0.0, 0.0, 0.0], [1e-9, -2e-9, 0.0], [1e-5, 0.0, 3e-5]])
    assert np.max(np.abs(quats_to_tangent(tangent_to_quats(r, quat0), quat0) - r)) < 1e-12


def test_continuous_across_pi_boundary():
    """Turning through +-pi relative to q0 must not make r jump to the antipodal vector."""
    axis = np.array([0.3, -0.5, 0.8])
    angles = np.linspace(0.0, 1.8 * np.pi, 181)  # passes pi
    quat0 = axis_angle_quat(np.array([1.0, 2.0, 0.5]), np.array([0.7]))[0]
    quats = quat_mul(axis_angle_quat(axis, angles), quat0)
    r = quats_to_tangent(quats, quat0)
    steps = np.linalg.norm(np.diff(r, axis=0), axis=-1)
    assert steps.max() < 1.5 * (angles[1] - angles[0])
    assert np.allclose(np.linalg.norm(r, axis=-1), angles, atol=1e-6)


def test_sign_flips_do_not_change_the_encoding():
    rng = np.random.default_rng(4)
    angles = np.linspace(0.0, 1.2 * np.pi, 60)
    quat0 = random_quats(rng, 1)[0]
    quats = quat_mul(axis_angle_quat(rng.normal(size=3), angles), quat0)
    flipped = quats * rng.choice([-1.0, 1.0], size=(60, 1))
    assert np.max(np.abs(quats_to_tangent(flipped, quat0) - quats_to_tangent(quats, quat0))) < 1e-9
    assert np.max(np.abs(quats_to_tangent(quats, -quat0) - quats_to_tangent(quats, quat0))) < 1e-9


def test_make_continuous_removes_hemisphere_jumps():
    q = np.array([[1.0, 0, 0, 0], [-0.99, -0.141, 0, 0], [0.98, 0.199, 0, 0]])
    out = make_continuous(q)
    assert np.all(np.sum(out[1:] * out[:-1], axis=-1) > 0)
    assert np.allclose(np.abs(out), np.abs(q / np.linalg.norm(q, axis=-1, keepdims=True)))


def test_zero_quaternion_is_rejected():
    with pytest.raises(ValueError):
        quat_log(np.zeros(4))
