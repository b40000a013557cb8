"""Mesh instances: convex decomposition of a user's OBJ/GLB/STL with coacd, cached.

PhysX needs convex collision shapes; one hull around a cup would fill its opening. coacd splits the
mesh into convex parts, written as one multi-geometry file that ``add_multiple_convex_collisions_from_file``
reads part by part. The result is cached under ``~/.cache/langcompo/convex`` keyed by the mesh's
content hash, so a mesh is decomposed once. coacd's default search (resolution 2000, 150 MCTS
iterations) took about 150 s for a 16-sided thin-walled cup on this 2-core CPU; the lighter settings
below took 27 s for the same cup (27 parts) and still keep its opening.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from langcompo.errors import TaskError
from langcompo.io import atomic_path

CACHE_DIR = Path(os.environ.get("LANGCOMPO_CACHE", Path.home() / ".cache" / "langcompo")) / "convex"


def load_mesh(path: str | Path):
    """Load a mesh file as one ``trimesh.Trimesh`` (scenes are concatenated)."""
    import trimesh

    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types for bad files
        raise TaskError(f"unreadable mesh {path}: {exc}") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise TaskError(f"unreadable mesh {path}: no triangles found")
    return mesh


def convex_parts(path: str | Path, threshold: float = 0.08, cache_dir: Path | None = None) -> Path:
    """Return a cached GLB of the convex parts of the mesh at ``path`` (coacd, concavity ``threshold``)."""
    import coacd
    import numpy as np
    import trimesh

    path = Path(path)
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()[:20]
    except OSError as exc:
        raise TaskError(f"cannot read mesh {path}: {exc.strerror}") from exc
    out = (cache_dir or CACHE_DIR) / f"{digest}_{threshold:g}.glb"
    if out.is_file():
        return out
    mesh = load_mesh(path)
    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)),
        threshold=threshold,
        resolution=500,
        preprocess_resolution=30,
        mcts_iterations=40,
        mcts_nodes=10,
        seed=0,
    )
    scene = trimesh.Scene()
    for k, (verts, faces) in enumerate(parts):
        scene.add_geometry(trimesh.Trimesh(verts, faces), geom_name=f"part_{k}")
    with atomic_path(out) as tmp:
        scene.export(str(tmp), file_type="glb")
    return out
