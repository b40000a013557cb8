"""Writers of what a generation or an episode produced: trajectory files, figures, videos.

Each writes atomically (all or nothing) and returns the paths it wrote.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from langcompo.io import atomic_dir, atomic_path
from langcompo.motion import segments
from langcompo.pipeline.results import Generation, Result, VolumeResult
from langcompo.sim.spec import TaskSpec


def write_generation(
    out_dir: str | Path, result: Result, spec: TaskSpec, image: np.ndarray, prompts: list[str]
) -> dict[str, Path]:
    """Write an image generation's files into ``out_dir`` atomically (all or nothing).

    trajectory.json / trajectory.npz: t, position [T, 3], orientation quaternion [T, 4] (w, x, y, z)
    and tangent axis-angle [T, 3], gripper [T], sigma [T, 7], gating [T, N] and the sub-trajectories
    cut at gripper edges; colorized.png, mask_<i>.png, reconstruction.png, latents.npz and panel.png.
    """
    import cv2

    from langcompo.sim.camera import project
    from langcompo.viz import write_panel

    pos, _, _ = result.poses()
    out_dir = Path(out_dir)
    recon = np.clip(result.reconstruction, 0, 1)
    with atomic_dir(out_dir) as tmp:
        _write_trajectory(tmp, result, _trajectory_payload(result, spec, prompts))
        cv2.imwrite(str(tmp / "colorized.png"), cv2.cvtColor(result.perceived.colorized, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(tmp / "reconstruction.png"),
                    cv2.cvtColor((recon * 255).astype(np.uint8), cv2.COLOR_RGB2BGR))
        for i, m in enumerate(result.perceived.masks):
            cv2.imwrite(str(tmp / f"mask_{i}_{spec.slot_names[i]}.png"), m.astype(np.uint8) * 255)
        uv = project(pos, spec.camera) * (image.shape[1] / spec.camera.width)
        write_panel(tmp / "panel.png", image, result.perceived.colorized, recon, result.model_masks,
                    result.trajectory, uv, spec.slot_names, title=f"{spec.name}: " + ", ".join(prompts))
    names = ("trajectory.json", "trajectory.npz", "panel.png", "colorized.png", "reconstruction.png",
             "latents.npz")
    return {name: out_dir / name for name in names}


def write_volume_generation(out_dir: str | Path, result: VolumeResult, spec: TaskSpec) -> dict[str, Path]:
    """Write a 3-D generation into ``out_dir`` atomically: trajectory.json / .npz and latents.npz as
    for images, reconstruction.npz (occupancy probability and masks, the grid) and scene.png (the
    scan's mesh beside the reconstruction's)."""
    out_dir = Path(out_dir)
    scan = result.scan
    with atomic_dir(out_dir) as tmp:
        _write_trajectory(tmp, result, _trajectory_payload(result, spec, spec.prompts))
        np.savez_compressed(tmp / "reconstruction.npz", occupancy=result.reconstruction.astype(np.float16),
                            masks=result.model_masks.astype(np.float16), grid_origin=scan.grid_origin,
                            voxel_size=scan.voxel_size)
        write_scan_figure(tmp / "scene.png", [("scene", scan, result.reconstruction)], spec)
    names = ("trajectory.json", "trajectory.npz", "latents.npz", "reconstruction.npz", "scene.png")
    return {name: out_dir / name for name in names}


def _trajectory_payload(result: Generation, spec: TaskSpec, prompts: list[str]) -> dict[str, Any]:
    """The trajectory.json content of a generation (2-D or 3-D)."""
    traj = result.trajectory
    pos, quat, grip = result.poses()
    pieces = segments(traj)
    return {
        "task": spec.name,
        "prompts": prompts,
        "slots": spec.slot_names,
        "t": traj.t.tolist(),
        "position": pos.tolist(),
        "orientation_quat_wxyz": quat.tolist(),
        "orientation_tangent": traj.mu[:, 3:6].tolist(),
        "reference_quat_wxyz": traj.quat0.tolist(),
        "gripper": grip.tolist(),
        "sigma": traj.sigma.tolist(),
        "gating": traj.gating.tolist(),
        "segments": [{"start": s.start, "stop": s.stop, "gripper": s.gripper,
                      "gripper_after": s.gripper_after}
                     for s in pieces],
        "timings": result.timings,
    }


def _write_trajectory(folder: Path, result: Result | VolumeResult, payload: dict[str, Any]) -> None:
    """trajectory.json, trajectory.npz and latents.npz of a generation into ``folder``."""
    traj = result.trajectory
    pos, quat, grip = result.poses()
    pieces = segments(traj)
    (folder / "trajectory.json").write_text(json.dumps(payload, indent=1) + "\n")
    np.savez(folder / "trajectory.npz", t=traj.t, position=pos, orientation=quat, tangent=traj.mu[:, 3:6],
             gripper=grip, mu=traj.mu, sigma=traj.sigma, gating=traj.gating,
             segment_bounds=np.array([[s.start, s.stop] for s in pieces]))
    np.savez(folder / "latents.npz", latents=result.latents, errors=result.search_errors)


def write_scan_figure(path: Path, rows: list[tuple[str, Any, np.ndarray]], spec: TaskSpec) -> Path:
    """Meshes (marching cubes) of each row's (title, Scan, reconstruction [X, Y, Z]) scan occupancy
    beside its reconstruction."""
    from langcompo.scene.volume import occupancy_mesh, write_mesh_figure

    meshes = []
    for title, scan, recon in rows:
        meshes.append((title,
                       occupancy_mesh(scan.occupancy().astype(np.float32), scan.grid_origin, scan.voxel_size,
                                             step_size=2),
                       occupancy_mesh(recon, scan.grid_origin, scan.voxel_size, step_size=2)))
    bounds = (np.asarray(spec.scan.lo, np.float32), np.asarray(spec.scan.hi, np.float32))
    return write_mesh_figure(path, meshes, bounds)


def write_video(path: Path, frames: list[np.ndarray], fps: float = 30) -> None:
    """Write rollout frames as an H.264 mp4, atomically."""
    import imageio.v2 as imageio

    with atomic_path(Path(path)) as tmp:
        imageio.mimwrite(tmp, frames, fps=fps, format="FFMPEG", codec="libx264", macro_block_size=1)
