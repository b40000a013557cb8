"""Cheaper robot visuals for rollout videos: the Panda's render meshes simplified by vertex clustering.

On lavapipe (the CPU Vulkan driver) a video frame's cost is the Panda's visual meshes (135k
triangles). Clustering their vertices on a 1 cm grid keeps 17k triangles and the look of the arm
at video size, for about a third of the frame's time (BENCHMARKS.md, "Shell interactivity";
`python -m bench.shell` measures the step). Only render bodies change: collision shapes, and
so the physics, are untouched, and the scene camera that perception sees hides the robot
(:func:`~langcompo.sim.envs.capture_scene`), so generations are the same with either mesh.
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np
import sapien

MeshArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # vertices, triangles, normals, uvs
_SIMPLIFIED: dict[tuple[str, float], MeshArrays] = {}  # content hash and cell -> clustered mesh


def cluster_mesh(vertices: np.ndarray, triangles: np.ndarray, normals: np.ndarray, uvs: np.ndarray,
                 cell: float) -> MeshArrays:
    """Vertex clustering: vertices [V, 3] in one grid cell of ``cell`` metres merge into their mean
    (normals renormalised, uvs averaged); triangles [F, 3] that collapse are dropped.

    Returns (vertices [V', 3] float32, triangles [F', 3] uint32, normals [V', 3], uvs [V', 2]).
    """
    key = np.floor(vertices / cell).astype(np.int64)
    key -= key.min(axis=0)
    span = key.max(axis=0) + 1
    linear = (key[:, 0] * span[1] + key[:, 1]) * span[2] + key[:, 2]
    _, inverse, counts = np.unique(linear, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)

    def mean(values: np.ndarray) -> np.ndarray:
        total = np.zeros((counts.size, values.shape[1]), np.float64)
        np.add.at(total, inverse, values)
        return (total / counts[:, None]).astype(np.float32)

    normal = mean(normals)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True).clip(1e-8)
    faces = inverse[triangles]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    return mean(vertices), faces[keep].astype(np.uint32), normal, mean(uvs)


def _simplified(part: Any, scale: np.ndarray, cell: float) -> MeshArrays:
    """The clustered arrays of one render mesh part (scaled), computed once per content and cell."""
    vertices = np.asarray(part.vertices, np.float32) * scale
    triangles = np.asarray(part.triangles)
    key = (hashlib.blake2b(vertices.tobytes() + triangles.tobytes(), digest_size=16).hexdigest(), cell)
    if key not in _SIMPLIFIED:
        normals, uvs = np.asarray(part.get_vertex_normal()), np.asarray(part.get_vertex_uv())
        mesh = cluster_mesh(vertices, triangles, normals, uvs, cell)
        # a part smaller than a cell would vanish: it keeps its own mesh
        _SIMPLIFIED[key] = mesh if len(mesh[1]) else (vertices, triangles.astype(np.uint32), normals, uvs)
    return _SIMPLIFIED[key]


def simplify_robot_visuals(env: Any, cell: float = 0.01) -> tuple[int, int]:
    """Replace every robot link's render body by one of clustered meshes (same materials, poses and
    visibility). Call it after each reset that rebuilds the scene. Returns the robot's triangle
    count (before, after)."""
    render = sapien.render
    before = after = 0
    for link in env.unwrapped.agent.robot.get_links():
        for obj in link._objs:
            entity = obj.entity
            body = entity.find_component_by_type(render.RenderBodyComponent)
            if body is None:
                continue
            simple = render.RenderBodyComponent()
            for shape in body.render_shapes:
                if not isinstance(shape, render.RenderShapeTriangleMesh):
                    simple.attach(shape.clone())
                    continue
                scale = np.asarray(shape.scale, np.float32)
                for part in shape.parts:
                    vertices, triangles, normals, uvs = _simplified(part, scale, cell)
                    before += len(part.triangles)
                    after += len(triangles)
                    mesh = render.RenderShapeTriangleMesh(vertices, triangles, normals, uvs, part.material)
                    mesh.local_pose = shape.local_pose
                    simple.attach(mesh)
            simple.visibility = body.visibility
            entity.remove_component(body)
            entity.add_component(simple)
    return before, after
