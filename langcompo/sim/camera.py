"""Projecting world points into the scene camera (for drawing trajectories on images)."""

from __future__ import annotations

import numpy as np

from langcompo.sim.spec import CameraSpec


def camera_axes(camera: CameraSpec) -> tuple[np.ndarray, np.ndarray]:
    """World-to-camera rotation [3, 3] (rows: OpenCV x right, y down, z forward) and the eye [3].

    Same frame as ``sapien_utils.look_at(eye, target)`` with world z up.
    """
    eye = np.asarray(camera.eye, float)
    forward = np.asarray(camera.target, float) - eye
    forward /= np.linalg.norm(forward)
    left = np.cross([0.0, 0.0, 1.0], forward)
    left /= np.linalg.norm(left)
    up = np.cross(forward, left)
    return np.stack([-left, -up, forward]), eye


def project(points: np.ndarray, camera: CameraSpec) -> np.ndarray:
    """float [..., 2] pixel coordinates (u right, v down) of world points [..., 3]."""
    rot, eye = camera_axes(camera)
    cam = (np.asarray(points, float) - eye) @ rot.T  # [..., 3]
    f = (camera.height / 2) / np.tan(np.deg2rad(camera.fov) / 2)
    u = f * cam[..., 0] / cam[..., 2] + camera.width / 2
    v = f * cam[..., 1] / cam[..., 2] + camera.height / 2
    return np.stack([u, v], axis=-1)
