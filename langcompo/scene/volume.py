"""The 3-D spatial MoE: each F_i an occupancy field over xyz (Sec. IV-B, "Extension to 3D").

The image model of :mod:`langcompo.scene.model` with ``coord_dim`` 3, ``out_channels`` 1 and
``output`` occupancy: Eq. (1) mixes occupancy probabilities instead of colours, the three training
stages (:func:`~langcompo.scene.train.train_scene_model`) use binary cross-entropy, sample points
near the occupied surfaces (``SceneTrainConfig.surface_fraction``) and in free space, and the
object stage samples in the slots' coarse 3-D boxes; Algorithm 1 scores sparse voxel centres near
the target's surfaces (:func:`volume_target`), as the paper's 3-D inference does. An anchored
volume model (``SceneModelConfig.anchored``) works in frames at the objects' 3-D box centres (the
slot boxes' voxel spans on the [-1, 1] axes, :func:`~langcompo.scene.data.box_extents`), which a
scan's slot boxes give at inference.

Conventions: a volume is indexed [X, Y, Z] like :class:`langcompo.sim.scan.Scan`; model coordinates
are the voxel centres normalised to [-1, 1] per axis (x, y, z), so a grid's world frame is
``origin + voxel_size * index`` outside the model. Internally (PreparedScenes) volumes are stored
[Z, Y, X], so that coordinate d runs along the d-th axis from the end, as in 2-D.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from langcompo.errors import LangcompoError
from langcompo.scene.config import SceneModelConfig, SearchConfig
from langcompo.scene.data import PreparedScenes, box_extents
from langcompo.scene.model import SceneModel
from langcompo.scene.search import Found, SearchResult, search_order, search_target
from langcompo.scene.targets import surface_band, volume_grid, volume_target, windowed
from langcompo.types import mask_iou

OCCUPANCY_MODEL = SceneModelConfig(coord_dim=3, out_channels=1, output="occupancy")


@dataclass
class VolumeInputs:
    """What the 3-D scene model learns from: occupancy bool [K, X, Y, Z], slot masks bool [K, N, X, Y, Z]."""

    occupancy: np.ndarray
    masks: np.ndarray

    def __post_init__(self) -> None:
        self.occupancy = np.asarray(self.occupancy, bool)
        self.masks = np.asarray(self.masks, bool)
        if self.occupancy.ndim != 4:
            raise ValueError(f"occupancy must be [K, X, Y, Z], got {self.occupancy.shape}")
        occ = self.occupancy.shape
        if self.masks.ndim != 5 or self.masks.shape[0] != occ[0] or self.masks.shape[2:] != occ[1:]:
            raise ValueError(f"masks must be [K, N, X, Y, Z] matching occupancy {self.occupancy.shape}, got "
                             f"{self.masks.shape}")
        if not self.masks.reshape(*self.masks.shape[:2], -1).any(axis=-1).all():
            raise ValueError("a slot mask is empty: every slot must be marked in every training volume")

    @property
    def num_objects(self) -> int:
        return int(self.masks.shape[1])

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(self.occupancy.shape[1:])  # type: ignore[return-value]


def prepare_volume(inputs: VolumeInputs, band: int = 2) -> PreparedScenes:
    """Training tensors of ``inputs``: occupancy [K, 1, Z, Y, X], masks [K, N, Z, Y, X], (x, y, z) boxes,
    and the flat indices of the voxels within ``band`` voxels of the occupied surfaces."""
    occ = inputs.occupancy.transpose(0, 3, 2, 1)  # [K, Z, Y, X]
    masks = inputs.masks.transpose(0, 1, 4, 3, 2)
    centres, half = box_extents(inputs.masks)
    surface = np.stack([surface_band(o, band) for o in occ]).reshape(-1)
    return PreparedScenes(
        images=torch.from_numpy(np.ascontiguousarray(occ[:, None], np.float32)),
        masks=torch.from_numpy(np.ascontiguousarray(masks)),
        centres=torch.from_numpy(centres),
        half=torch.from_numpy(half),
        surface=torch.from_numpy(np.flatnonzero(surface)),
    )


def render_volume(model: SceneModel, z: np.ndarray, shape: tuple[int, int, int]) -> tuple[np.ndarray,
                                                                                          np.ndarray]:
    """Latents z [N, d_z] -> occupancy probability float32 [X, Y, Z] and masks float32 [N, X, Y, Z]."""
    values, masks = model.query(volume_grid(shape), torch.as_tensor(np.asarray(z), dtype=torch.float32))
    return values[:, 0].reshape(shape).numpy(), masks.T.reshape(-1, *shape).numpy()


@torch.no_grad()
def training_iou(model: SceneModel, data: PreparedScenes) -> np.ndarray:
    """Occupancy IoU [K] of each training volume rendered from its own latents (threshold 0.5)."""
    from langcompo.scene.model import coordinate_grid

    shape = tuple(data.images.shape[2:])
    grid = coordinate_grid(shape)
    out = []
    for k in range(data.num_demos):
        values, _ = model.query(grid, model.training_states()[k])
        out.append(mask_iou(values[:, 0].numpy() > 0.5, data.images[k, 0].reshape(-1).numpy() > 0.5))
    return np.asarray(out)


def search_volume(
    model: SceneModel,
    occupancy: np.ndarray,
    corners: list[np.ndarray],
    config: SearchConfig | None = None,
    masks_hint: np.ndarray | None = None,
    seed: int = 0,
) -> SearchResult:
    """Latents of a new occupancy volume bool [X, Y, Z] (Sec. IV-F on sparse near-surface points).

    Objects in sequence, larger first (by ``masks_hint`` [N, X, Y, Z] if given, else by the training
    boxes). An anchored model needs ``masks_hint``: its boxes' centres are the anchors; with
    ``config.window_margin`` the hint's boxes also bound each object's window. The result's
    reconstruction is the occupancy probability [X, Y, Z] of the best candidate and its masks
    [N, X, Y, Z] (:func:`render_volume_result`). Deterministic for ``seed``.
    """
    found = search_volume_latents(model, occupancy, corners, config, masks_hint, seed)
    return render_volume_result(model, found, np.asarray(occupancy).shape)


def search_volume_latents(
    model: SceneModel,
    occupancy: np.ndarray,
    corners: list[np.ndarray],
    config: SearchConfig | None = None,
    masks_hint: np.ndarray | None = None,
    seed: int = 0,
) -> Found:
    """The search of :func:`search_volume`, without rendering."""
    config = config or SearchConfig()
    occupancy = np.asarray(occupancy, bool)
    anchors = None
    if model.config.anchored:
        if masks_hint is None:
            raise LangcompoError("an anchored 3-D scene model searches with every object's box (a scan "
                                 "with slot boxes)")
        anchors = torch.from_numpy(box_extents(np.asarray(masks_hint, bool)[None])[0][0])  # [N, 3]
    target = volume_target(occupancy, config, seed, anchors, masks_hint if windowed(model, config) else None)
    order = search_order(model, masks_hint)
    z, errors, weights, seconds = search_target(model, target, corners, config, order,
                                                np.random.default_rng(seed))
    return Found(z, errors, weights, seconds, order)


def render_volume_result(model: SceneModel, found: Found, shape: tuple[int, int, int]) -> SearchResult:
    """The search's result with its best candidate's occupancy rendered on a grid of ``shape``."""
    recon, masks = render_volume(model, found.latents[0], shape)
    return SearchResult(found.latents, found.errors, found.weights, recon, masks, found.seconds, found.order)


# ------------------------------------------------------------------------------------------------
# Meshes and the figure: the fused scan's mesh beside the reconstruction's
# ------------------------------------------------------------------------------------------------


def occupancy_mesh(values: np.ndarray, origin: np.ndarray, voxel_size: float, level: float = 0.5,
                   step_size: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Marching cubes (scikit-image) of a field [X, Y, Z] at ``level``: vertices [V, 3] (world, metres),
    faces [F, 3].

    The field is padded with empty space, so surfaces at the grid's border close; ``step_size`` > 1
    gives a coarser mesh (fewer faces, for figures).
    """
    from skimage import measure

    padded = np.pad(np.asarray(values, np.float32), 1, constant_values=0.0)
    if padded.max() <= level or padded.min() >= level:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int64)
    verts, faces, _, _ = measure.marching_cubes(padded, level=level, step_size=step_size)
    return (np.asarray(origin, np.float32) + (verts - 1) * voxel_size).astype(np.float32), faces


def write_mesh_figure(
    path: str | Path,
    rows: list[tuple[str, tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]],
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
    max_faces: int = 30000,
) -> Path:
    """A PNG with one row per configuration: the scan's mesh and the reconstruction's mesh.

    ``rows``: (title, (verts, faces) of the scan, (verts, faces) of the reconstruction). Meshes are
    drawn with matplotlib's Poly3DCollection (faces subsampled to ``max_faces``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from langcompo.io import atomic_path

    path = Path(path)
    fig = plt.figure(figsize=(8, 3.6 * len(rows)))
    rng = np.random.default_rng(0)
    for r, (title, scan_mesh, recon_mesh) in enumerate(rows):
        for c, (label, (verts, faces), colour) in enumerate(
            [("scan", scan_mesh, (0.75, 0.72, 0.65)), ("reconstruction", recon_mesh, (0.35, 0.55, 0.85))]
        ):
            ax = fig.add_subplot(len(rows), 2, 2 * r + c + 1, projection="3d")
            if len(faces) > max_faces:
                faces = faces[rng.choice(len(faces), max_faces, replace=False)]
            if len(faces):
                tri = verts[faces]
                normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
                normal /= np.linalg.norm(normal, axis=1, keepdims=True) + 1e-12
                shade = 0.45 + 0.55 * np.abs(normal @ np.array([0.3, -0.4, 0.87]))
                ax.add_collection3d(Poly3DCollection(tri, facecolors=np.clip(np.outer(shade, colour), 0, 1),
                                                     linewidths=0))
            lo, hi = bounds if bounds is not None else (verts.min(axis=0), verts.max(axis=0))
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_zlim(lo[2], hi[2])
            ax.set_box_aspect(np.asarray(hi) - np.asarray(lo))
            ax.view_init(elev=35, azim=-150)
            ax.set_title(f"{title}: {label}", fontsize=9)
            ax.set_axis_off()
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=90)
    plt.close(fig)
    return path
