"""3-D scene scans: multi-view depth fused into a point cloud, a distance field, occupancy, 3-D slot boxes.

The paper's 3-D task scans the scene from several predefined camera poses, estimates a Euclidean
(signed) distance field and marks ``ESDF < epsilon`` (0.02 m) as occupied. Here, with the robot
hidden (as :func:`~langcompo.sim.envs.capture_scene` does):

1. every scan camera renders depth and the simulator's per-actor segmentation;
2. :func:`backproject` lifts each valid pixel to the world frame (OpenCV intrinsics and
   world-to-camera extrinsics, pixel centres at ``u + 0.5``); :func:`fuse` concatenates the views
   and keeps the points inside the workspace bounds, each labelled with its segmentation id;
3. :func:`distance_field` voxelises the points on the task's grid (surface voxels) and takes
   ``scipy.ndimage.distance_transform_edt`` to them. The sign comes from space carving: a voxel
   some camera sees in front of its depth is free (positive distance); one no camera sees free is
   inside or unobserved (negative), so solid objects and the table are occupied throughout, as
   with an ESDF. Surface voxels are 0;
4. :func:`slot_boxes`: each slot's labelled points, coarsened to an axis-aligned box padded by
   ``box_pad`` (the 3-D counterpart of the 2-D rectangles of :mod:`langcompo.sim.masks`).
   :func:`segmented_slot_boxes` gives the same boxes from text-grounded masks of the cameras' colour
   images instead of the simulator's labels (the language path of a 3-D model).

Grid convention: ``distance[i, j, k]`` is the value at the voxel centre
``grid_origin + voxel_size * (i, j, k)`` (x, y, z in metres, world frame).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from langcompo.sim.spec import ScanSpec


@dataclass
class DepthView:
    """One camera's depth image (metres along the optical axis, 0 = no hit) with its parameters, and
    its colour image where it was captured."""

    depth: np.ndarray  # float32 [H, W]
    segmentation: np.ndarray  # int32 [H, W]
    intrinsic: np.ndarray  # float [3, 3], OpenCV
    extrinsic: np.ndarray  # float [3, 4] or [4, 4], world -> OpenCV camera
    rgb: np.ndarray | None = None  # uint8 [H, W, 3]


@dataclass
class Scan:
    """A fused scan of one scene and its fields (see the module docstring for conventions)."""

    points: np.ndarray  # float32 [P, 3], world frame
    point_labels: np.ndarray  # int32 [P], segmentation id of each point
    distance: np.ndarray  # float16/32 [X, Y, Z], signed distance (metres)
    grid_origin: np.ndarray  # float32 [3], centre of voxel (0, 0, 0)
    voxel_size: float
    slot_boxes: np.ndarray  # float32 [N, 2, 3], (min, max) corner per slot
    epsilon: float = 0.02
    # the views a segmenter sees, kept by a live capture (:func:`capture_scan`), not stored: the
    # cameras it was fused from, then the task's scene camera (not fused; the view the segmenter's
    # extension to the task trained on), each with its colour image
    views: list[DepthView] | None = field(default=None, repr=False, compare=False)

    def occupancy(self, epsilon: float | None = None) -> np.ndarray:
        """bool [X, Y, Z]: distance < epsilon (the paper's occupancy from the ESDF)."""
        return np.asarray(self.distance, np.float32) < (self.epsilon if epsilon is None else epsilon)

    def grid_points(self) -> np.ndarray:
        """float32 [X, Y, Z, 3]: the world position of every voxel centre."""
        return grid_centres(self.grid_origin, self.voxel_size, self.distance.shape)

    def box_masks(self) -> np.ndarray:
        """bool [N, X, Y, Z]: the voxels whose centres lie in each slot's box."""
        c = self.grid_points()
        lo, hi = self.slot_boxes[:, 0], self.slot_boxes[:, 1]
        return np.stack([((c >= lo[n]) & (c <= hi[n])).all(axis=-1) for n in range(len(self.slot_boxes))])

    def slot_voxels(self) -> np.ndarray:
        """bool [N, X, Y, Z]: each slot's occupied voxels, those in its box (a slot's 3-D truth mask)."""
        return self.box_masks() & self.occupancy()


def grid_centres(origin: np.ndarray, voxel_size: float, shape: tuple[int, ...]) -> np.ndarray:
    axes = [origin[d] + voxel_size * np.arange(shape[d], dtype=np.float32) for d in range(3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).astype(np.float32)


def grid_of(scan: ScanSpec) -> tuple[np.ndarray, tuple[int, int, int]]:
    """The grid's origin (centre of voxel 0) and shape for a scan spec's bounds."""
    return np.asarray(scan.lo, np.float32) + scan.voxel_size / 2, scan.grid_shape


def backproject(
    depth: np.ndarray, intrinsic: np.ndarray, extrinsic: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World points [H * W, 3] of a depth image and which are valid (depth > 0) [H * W]."""
    h, w = depth.shape
    v, u = np.mgrid[0:h, 0:w]
    z = depth.reshape(-1).astype(np.float64)
    pix = np.stack([u.reshape(-1) + 0.5, v.reshape(-1) + 0.5, np.ones(h * w)], axis=0)  # [3, HW]
    cam = (np.linalg.inv(intrinsic) @ pix) * z  # [3, HW], OpenCV camera frame
    ext = np.asarray(extrinsic, np.float64)[:3]
    rot, t = ext[:, :3], ext[:, 3]
    world = (rot.T @ (cam - t[:, None])).T
    return world.astype(np.float32), z > 0


def fuse(views: list[DepthView], lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """All views' valid points inside the bounds ``lo``..``hi``: points [P, 3] and their labels [P]."""
    pts, labels = [], []
    lo, hi = np.asarray(lo, np.float32), np.asarray(hi, np.float32)
    for view in views:
        p, valid = backproject(view.depth, view.intrinsic, view.extrinsic)
        keep = valid & (p >= lo).all(axis=1) & (p <= hi).all(axis=1)
        pts.append(p[keep])
        labels.append(view.segmentation.reshape(-1)[keep].astype(np.int32))
    return np.concatenate(pts), np.concatenate(labels)


def free_space(views: list[DepthView], centres: np.ndarray, margin: float) -> np.ndarray:
    """bool [...]: voxel centres that some camera sees in front of its depth (by more than ``margin``).

    A pixel without a hit (depth 0) sees free space all along its ray.
    """
    flat = centres.reshape(-1, 3).astype(np.float64)
    free = np.zeros(len(flat), bool)
    for view in views:
        ext = np.asarray(view.extrinsic, np.float64)[:3]
        cam = flat @ ext[:, :3].T + ext[:, 3]
        z = cam[:, 2]
        front = z > 1e-6
        uvw = cam[front] @ np.asarray(view.intrinsic, np.float64).T
        u = np.floor(uvw[:, 0] / uvw[:, 2]).astype(np.int64)
        v = np.floor(uvw[:, 1] / uvw[:, 2]).astype(np.int64)
        h, w = view.depth.shape
        inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
        idx = np.flatnonzero(front)[inside]
        d = view.depth[v[inside], u[inside]].astype(np.float64)
        free[idx] |= (d <= 0) | (z[idx] < d - margin)
    return free.reshape(centres.shape[:-1])


def distance_field(points: np.ndarray, views: list[DepthView] | None, origin: np.ndarray, voxel_size: float,
                   shape: tuple[int, int, int]) -> np.ndarray:
    """float32 [X, Y, Z]: distance (metres) from each voxel centre to the nearest surface voxel.

    Surface voxels (holding a point) are 0. With ``views`` the field is signed: voxels no view sees
    as free space are negative (inside or unobserved); without, it is unsigned.
    """
    idx = np.floor((points - (origin - voxel_size / 2)) / voxel_size).astype(np.int64)
    ok = ((idx >= 0) & (idx < np.asarray(shape))).all(axis=1)
    surface = np.zeros(shape, bool)
    surface[tuple(idx[ok].T)] = True
    if not surface.any():
        raise ValueError("no scanned point lies inside the grid")
    dist = ndimage.distance_transform_edt(~surface).astype(np.float32) * voxel_size
    if views is not None:
        free = free_space(views, grid_centres(origin, voxel_size, shape), margin=voxel_size)
        dist[~free & ~surface] *= -1.0
    return dist


def slot_boxes(points: np.ndarray, labels: np.ndarray, slot_ids: np.ndarray, pad: float) -> np.ndarray:
    """float32 [N, 2, 3]: each slot's points' axis-aligned bounds, padded; NaN for an unseen slot."""
    out = np.full((len(slot_ids), 2, 3), np.nan, np.float32)
    for n, sid in enumerate(slot_ids):
        mine = points[labels == sid]
        if len(mine):
            out[n, 0], out[n, 1] = mine.min(axis=0) - pad, mine.max(axis=0) + pad
    return out


def largest_cluster(points: np.ndarray, scan: ScanSpec) -> np.ndarray:
    """The points [P, 3] of the largest cluster: those in the largest connected set of the scan grid's
    voxels that hold a point, voxels one voxel apart counting as connected."""
    lo = np.asarray(scan.lo, np.float64)
    idx = np.floor((points - lo) / scan.voxel_size).astype(np.int64)
    idx = np.clip(idx, 0, np.asarray(scan.grid_shape) - 1)  # [P, 3]
    held = np.zeros(scan.grid_shape, bool)
    held[tuple(idx.T)] = True
    labels, count = ndimage.label(ndimage.binary_dilation(held), structure=np.ones((3, 3, 3), bool))
    if count <= 1:
        return points
    of_point = labels[tuple(idx.T)]  # [P], every point's voxel is in some set
    return points[of_point == np.bincount(of_point).argmax()]


# A view's points of a slot join the reference view's when at least this share of them lies within
# CONSENSUS_MARGIN of the reference's box: on box_in_drawer the top scan camera's "box" mask covered the
# cabinet, 20 cm from the box, while the scene camera's masks had IoU 0.97.
CONSENSUS_MARGIN = 0.04  # metres
CONSENSUS_FRACTION = 0.5


def segmented_slot_boxes(views: list[DepthView], masks: list[np.ndarray], scan: ScanSpec,
                         reference: int | None = None) -> np.ndarray:
    """float32 [N, 2, 3]: each slot's box from its masks bool [N, H, W] in every view (one per view).

    Each mask, shrunk by a pixel (an edge pixel's depth may hit what lies behind the object), lifts its
    pixels to world points (:func:`backproject`, inside the scan's bounds); the slot's points of every
    view are pooled, and the box of their :func:`largest_cluster` (a stray pixel's point elsewhere in
    the scene does not stretch it) is padded by ``box_pad``. NaN for a slot no view shows.

    ``reference``: the index of the view whose masks are trusted (the one the segmenter was trained
    on). Where it shows a slot, another view's points of the slot are pooled only if they agree with
    it (:data:`CONSENSUS_FRACTION` of them within :data:`CONSENSUS_MARGIN` of its points' box), so a
    view whose mask took another object does not move the box; other views complete the sides the
    reference does not see.
    """
    lo, hi = np.asarray(scan.lo, np.float32), np.asarray(scan.hi, np.float32)
    per_view: list[list[np.ndarray]] = [[] for _ in range(masks[0].shape[0])]  # [slot][view] -> [P, 3]
    for view, view_masks in zip(views, masks, strict=True):
        points, valid = backproject(view.depth, view.intrinsic, view.extrinsic)
        inside = valid & (points >= lo).all(axis=1) & (points <= hi).all(axis=1)
        for n, mask in enumerate(view_masks):
            core = ndimage.binary_erosion(mask) if mask.sum() > 4 else mask
            per_view[n].append(points[inside & core.reshape(-1)])
    out = np.full((len(per_view), 2, 3), np.nan, np.float32)
    for n, parts in enumerate(per_view):
        if reference is not None and len(parts[reference]):
            ref = largest_cluster(parts[reference], scan)
            near_lo, near_hi = ref.min(axis=0) - CONSENSUS_MARGIN, ref.max(axis=0) + CONSENSUS_MARGIN
            parts = [p for p in parts if len(p) and
                     ((p >= near_lo) & (p <= near_hi)).all(axis=1).mean() >= CONSENSUS_FRACTION]
        mine = np.concatenate(parts) if parts else np.zeros((0, 3), np.float32)
        if len(mine):
            mine = largest_cluster(mine, scan)
            out[n, 0], out[n, 1] = mine.min(axis=0) - scan.box_pad, mine.max(axis=0) + scan.box_pad
    return out


def scan_from_views(views: list[DepthView], scan: ScanSpec, slot_ids: np.ndarray) -> Scan:
    """Fuse ``views`` and compute the fields of a :class:`Scan` on ``scan``'s grid."""
    points, labels = fuse(views, scan.lo, scan.hi)
    origin, shape = grid_of(scan)
    dist = distance_field(points, views, origin, scan.voxel_size, shape)
    return Scan(points, labels, dist.astype(np.float16), origin.astype(np.float32), float(scan.voxel_size),
                slot_boxes(points, labels, slot_ids, scan.box_pad), float(scan.epsilon))


def scan_camera_views(points: np.ndarray, scan: ScanSpec) -> list[DepthView]:
    """Depth images of a fused point cloud [P, 3] as the spec's scan cameras would see it (z-buffer).

    A cloud fused from those cameras reprojects onto the pixels it came from, so the views (and the
    space carving of :func:`distance_field`) are recovered from the points alone. Labels are 0.
    """
    from langcompo.sim.camera import camera_axes

    views = []
    pts = np.asarray(points, np.float64)
    for cam in scan.cameras:
        rot, eye = camera_axes(cam)
        f = (cam.height / 2) / np.tan(np.deg2rad(cam.fov) / 2)
        intrinsic = np.array([[f, 0, cam.width / 2], [0, f, cam.height / 2], [0, 0, 1.0]])
        extrinsic = np.concatenate([rot, (-rot @ eye)[:, None]], axis=1)
        c = pts @ rot.T - rot @ eye
        front = c[:, 2] > 1e-6
        u = np.floor(f * c[front, 0] / c[front, 2] + cam.width / 2).astype(np.int64)
        v = np.floor(f * c[front, 1] / c[front, 2] + cam.height / 2).astype(np.int64)
        z = c[front, 2]
        ok = (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height)
        depth = np.full(cam.height * cam.width, np.inf)
        np.minimum.at(depth, v[ok] * cam.width + u[ok], z[ok])
        depth[~np.isfinite(depth)] = 0.0
        views.append(
            DepthView(
                depth.reshape(cam.height, cam.width).astype(np.float32),
                np.zeros((cam.height, cam.width), np.int32),
                intrinsic,
                extrinsic,
            )
        )
    return views


def scan_from_points(points: np.ndarray, scan: ScanSpec) -> Scan:
    """A :class:`Scan` (signed distance on ``scan``'s grid) from a fused point cloud [P, 3] alone.

    The free space is carved with :func:`scan_camera_views`; there are no slot boxes (NaN).
    """
    points = np.asarray(points, np.float32)
    lo, hi = np.asarray(scan.lo, np.float32), np.asarray(scan.hi, np.float32)
    points = points[(points >= lo).all(axis=1) & (points <= hi).all(axis=1)]
    origin, shape = grid_of(scan)
    dist = distance_field(points, scan_camera_views(points, scan), origin, scan.voxel_size, shape)
    return Scan(
        points,
        np.zeros(len(points), np.int32),
        dist.astype(np.float16),
        origin.astype(np.float32),
        float(scan.voxel_size),
        np.full((0, 2, 3), np.nan, np.float32),
        float(scan.epsilon),
    )


# ------------------------------------------------------------------------------------------------
# Capturing from a ManiSkill env
# ------------------------------------------------------------------------------------------------


def capture_views(env, rgb: bool = False, scene: bool = False) -> list[DepthView]:
    """Render every scan camera (sensors ``scan_0``, ``scan_1``, ...) with the robot hidden; with ``rgb``
    their colour images too; with ``scene`` the task's scene camera last (its depth and colour image)."""
    from langcompo.sim.envs import SCAN_PREFIX, SCENE_CAMERA, robot_hidden

    base = env.unwrapped
    names = sorted((n for n in base.scene.sensors if n.startswith(SCAN_PREFIX)),
                   key=lambda n: int(n[len(SCAN_PREFIX):]))
    if not names:
        raise ValueError(f"{type(base).__name__} has no scan cameras ({SCAN_PREFIX}*)")
    if scene and SCENE_CAMERA in base.scene.sensors:
        names.append(SCENE_CAMERA)
    views = []
    with robot_hidden(env):
        base.scene.update_render(update_sensors=True, update_human_render_cameras=False)
        for name in names:
            camera = base.scene.sensors[name]
            camera.capture()
            colour = rgb or name == SCENE_CAMERA
            obs = camera.get_obs(rgb=colour, depth=True, segmentation=True, position=False)
            params = camera.get_params()
            views.append(
                DepthView(
                    depth=obs["depth"][0, ..., 0].cpu().numpy().astype(np.float32) / 1000.0,  # mm -> m
                    segmentation=obs["segmentation"][0, ..., 0].cpu().numpy().astype(np.int32),
                    intrinsic=params["intrinsic_cv"][0].cpu().numpy().astype(np.float64),
                    extrinsic=params["extrinsic_cv"][0].cpu().numpy().astype(np.float64),
                    rgb=obs["rgb"][0].cpu().numpy().astype(np.uint8) if colour else None,
                )
            )
    return views


def scene_view(views: list[DepthView], scan: ScanSpec) -> int | None:
    """The index of the task's scene camera among a live scan's :attr:`Scan.views` (after the scan
    cameras, where :func:`capture_scan` kept it), else None."""
    return len(scan.cameras) if len(views) > len(scan.cameras) else None


def capture_scan(env, scan: ScanSpec, slot_ids: np.ndarray, keep_views: bool = False) -> Scan:
    """Scan the env's current scene: fused points, signed distance field and 3-D slot boxes; with
    ``keep_views`` the scan keeps the views a segmenter sees (:attr:`Scan.views`)."""
    views = capture_views(env, rgb=keep_views, scene=keep_views)
    result = scan_from_views(views[:len(scan.cameras)], scan, slot_ids)
    if keep_views:
        result.views = views
    return result
