"""Quaternion log/exp maps and the tangent-space orientation encoding of Sec. IV-D ("Modeling Orientation").

Following Ude et al. (2014), an orientation trajectory q_{1:T} is written as axis-angle vectors
r_{1:T} in the tangent space of a reference quaternion q_0 (the first quaternion of the
demonstrations, which all start at the same home pose)::

    r_t = 2 log(q_t * conj(q_0)),        q_t = exp(r_t / 2) * q_0

so r_t is the rotation (axis times angle, world frame) that takes q_0 to q_t. Such r trajectories
are continuous and are modelled exactly like Cartesian positions.

Two details keep the encoding continuous:

* q and -q are the same rotation. :func:`make_continuous` flips signs so consecutive quaternions
  lie in the same hemisphere (and the first one in q_0's), removing jumps caused by sign flips.
* The relative quaternion d_t = q_t * conj(q_0) is then *not* forced to w >= 0. Its log uses
  ``atan2(|v|, w)`` so the rotation angle runs over [0, 2 pi) instead of wrapping at pi; a
  trajectory that turns through +-pi relative to q_0 stays continuous, and ``exp`` gives back the
  very same (signed) quaternion.

All functions are numpy, vectorised over leading dimensions, quaternions as (w, x, y, z).
"""

from __future__ import annotations

import numpy as np

_SMALL = 1e-8


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions [..., 4]; raises ``ValueError`` on a zero quaternion."""
    q = np.asarray(q, dtype=np.float64)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm < _SMALL):
        raise ValueError("zero quaternion cannot be normalised")
    return q / norm


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion), [..., 4]."""
    q = np.asarray(q, dtype=np.float64)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b, broadcasting over leading dimensions, [..., 4]."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_log(q: np.ndarray) -> np.ndarray:
    """Logarithm of unit quaternions, [..., 4] -> [..., 3] (half the rotation vector).

    log(w, v) = atan2(|v|, w) * v / |v|. With w < 0 allowed the angle is in [0, pi), so the map is
    injective on the unit sphere away from q = -1 (see module docstring).
    """
    q = quat_normalize(q)
    w, v = q[..., :1], q[..., 1:]
    vnorm = np.linalg.norm(v, axis=-1, keepdims=True)  # [..., 1]
    half = np.arctan2(vnorm, w)  # [..., 1] in [0, pi]
    # half / |v| -> 1 / w as |v| -> 0 (w -> +-1); the series keeps it exact near the identity.
    scale = np.where(vnorm > _SMALL, half / np.maximum(vnorm, _SMALL), 1.0 / w)
    return scale * v


def quat_exp(u: np.ndarray) -> np.ndarray:
    """Exponential of pure quaternions, [..., 3] -> unit quaternions [..., 4]; inverse of :func:`quat_log`."""
    u = np.asarray(u, dtype=np.float64)
    half = np.linalg.norm(u, axis=-1, keepdims=True)  # [..., 1]
    # sin(x)/x via np.sinc(x/pi), exact at 0.
    return np.concatenate([np.cos(half), np.sinc(half / np.pi) * u], axis=-1)


def make_continuous(quats: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
    """Flip signs along axis -2 so consecutive quaternions have a non-negative dot product.

    quats: [..., T, 4]. ``reference`` [..., 4] (default: the first quaternion as given) fixes the
    sign of the first step. The rotations are unchanged; only the q / -q representative is chosen.
    """
    q = quat_normalize(quats).copy()
    prev = q[..., 0, :] if reference is None else quat_normalize(reference)
    for t in range(q.shape[-2]):
        flip = np.sum(q[..., t, :] * prev, axis=-1, keepdims=True) < 0.0
        q[..., t, :] = np.where(flip, -q[..., t, :], q[..., t, :])
        prev = q[..., t, :]
    return q


def quats_to_tangent(quats: np.ndarray, quat0: np.ndarray) -> np.ndarray:
    """Orientation trajectory [..., T, 4] -> axis-angle in q_0's tangent space [..., T, 3].

    r_t = 2 log(q_t * conj(q_0)) after sign continuity (Sec. IV-D, Ude et al.).
    """
    quat0 = quat_normalize(quat0)
    q = make_continuous(quats, reference=quat0)
    rel = quat_mul(q, quat_conj(quat0)[..., None, :])  # [..., T, 4]
    return 2.0 * quat_log(rel)


def tangent_to_quats(r: np.ndarray, quat0: np.ndarray) -> np.ndarray:
    """Inverse of :func:`quats_to_tangent`: [..., T, 3] -> unit quaternions [..., T, 4].

    q_t = exp(r_t / 2) * q_0. Returns the sign-continuous representatives.
    """
    quat0 = quat_normalize(quat0)
    return quat_mul(quat_exp(0.5 * np.asarray(r, dtype=np.float64)), quat0[..., None, :])


def quat_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle in radians between orientations a and b [..., 4] (sign-invariant), in [0, pi]."""
    dot = np.abs(np.sum(quat_normalize(a) * quat_normalize(b), axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))
