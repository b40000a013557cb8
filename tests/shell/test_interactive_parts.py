"""The parts that keep the shell interactive, without a simulator: the background writer, the robot
mesh clustering of the video camera, and the video settings."""

import threading
import time

import numpy as np
import pytest

from langcompo.io import BackgroundWriter, atomic_path
from langcompo.sim.lowpoly import cluster_mesh
from langcompo.trial import VideoConfig


def _slow_write(path, text, delay, log):
    time.sleep(delay)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    log.append((path.name, threading.current_thread().name))


def test_background_writer_runs_in_order_off_the_caller_and_flush_waits(tmp_path):
    writer, log = BackgroundWriter(), []
    began = time.perf_counter()
    writer.submit(_slow_write, tmp_path / "a.txt", "first", 0.3, log)
    writer.submit(_slow_write, tmp_path / "b.txt", "second", 0.0, log)
    assert time.perf_counter() - began < 0.2  # submitting does not wait for the writers
    assert writer.busy and not (tmp_path / "a.txt").exists()
    writer.flush()
    assert not writer.busy
    assert [name for name, _ in log] == ["a.txt", "b.txt"]  # submission order, one worker
    assert all(thread != threading.current_thread().name for _, thread in log)
    assert (tmp_path / "a.txt").read_text() == "first" and (tmp_path / "b.txt").read_text() == "second"
    writer.close()


def _fail():
    raise OSError("disk full")


def test_background_writer_reports_a_failed_writer_once(tmp_path):
    writer, log = BackgroundWriter(), []
    writer.submit(_fail)
    writer.submit(_slow_write, tmp_path / "c.txt", "after", 0.0, log)
    with pytest.raises(OSError, match="disk full"):
        writer.flush()
    assert (tmp_path / "c.txt").read_text() == "after"  # a failure does not stop the later writers
    writer.flush()  # reported once
    writer.submit(_fail)
    deadline = time.perf_counter() + 5
    while writer.busy and time.perf_counter() < deadline:
        time.sleep(0.01)
    with pytest.raises(OSError):
        writer.check()  # check() raises a finished failure without waiting
    writer.check()
    writer.close()


def _grid_sphere(n):
    """A UV sphere of radius 0.05 m: vertices [V, 3], triangles [F, 3], normals, uvs."""
    theta, phi = np.meshgrid(np.linspace(0, np.pi, n), np.linspace(0, 2 * np.pi, 2 * n), indexing="ij")
    normals = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)],
                       -1).reshape(-1, 3)
    uvs = np.stack([phi / (2 * np.pi), theta / np.pi], -1).reshape(-1, 2)
    idx = np.arange(n * 2 * n).reshape(n, 2 * n)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    tris = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return (0.05 * normals).astype(np.float32), tris.astype(np.uint32), normals.astype(np.float32), \
        uvs.astype(np.float32)


def test_cluster_mesh_keeps_the_shape_with_fewer_triangles():
    vertices, tris, normals, uvs = _grid_sphere(60)
    v, f, n, uv = cluster_mesh(vertices, tris, normals, uvs, 0.01)
    assert len(f) < len(tris) / 10 and len(f) > 50
    assert f.max() < len(v) and v.dtype == np.float32 and f.dtype == np.uint32
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]))  # no collapsed ones
    radius = np.linalg.norm(v, axis=1)
    assert np.all(np.abs(radius - 0.05) < 0.01)  # every merged vertex stays within a cell of the surface
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
    assert uv.shape == (len(v), 2) and uv.min() >= 0 and uv.max() <= 1
    # on a plane grid of 2 mm spacing a cell finer than the spacing keeps every triangle
    x, y = np.meshgrid(np.arange(50) * 0.002, np.arange(50) * 0.002, indexing="ij")
    grid = np.stack([x, y, np.zeros_like(x)], -1).reshape(-1, 3).astype(np.float32)
    idx = np.arange(2500).reshape(50, 50)
    quads = [idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]]
    plane = np.concatenate([np.stack(quads[:3], -1).reshape(-1, 3),
                            np.stack([quads[0], quads[2], quads[3]], -1).reshape(-1, 3)]).astype(np.uint32)
    up, flat = np.tile([0, 0, 1], (2500, 1)).astype(np.float32), grid[:, :2].copy()
    assert len(cluster_mesh(grid + 1e-4, plane, up, flat, 0.001)[1]) == len(plane)
    assert len(cluster_mesh(grid + 1e-4, plane, up, flat, 0.02)[1]) < len(plane) / 50


def test_video_config_validates_and_keeps_the_playback_speed():
    assert VideoConfig(frame_stride=3).fps == 10.0 and VideoConfig(frame_stride=1).fps == 30.0
    for bad in ({"frame_stride": 0}, {"size": 8}, {"robot_cell": -0.1}):
        with pytest.raises(ValueError):
            VideoConfig(**bad)
