"""Depth fusion, distance fields, occupancy and 3-D slot boxes on synthetic depth (no simulator)."""

import dataclasses
import math

import h5py
import numpy as np
import pytest

from langcompo.data.dataset import append_demo, finish, load_dataset, open_for_writing
from langcompo.errors import DatasetError
from langcompo.sim.camera import camera_axes, project
from langcompo.sim.scan import (
    DepthView,
    Scan,
    backproject,
    distance_field,
    fuse,
    grid_centres,
    scan_from_views,
    segmented_slot_boxes,
    slot_boxes,
)
from langcompo.sim.spec import CameraSpec, ScanSpec, load_task
from langcompo.types import Demo

BOX_HALF, BOX_TOP, BOX_ID, TABLE_ID = 0.05, 0.08, 7, 3


def _camera(cam: CameraSpec) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV intrinsics [3, 3] and world->camera extrinsics [3, 4] of a look-at camera."""
    rot, eye = camera_axes(cam)
    f = (cam.height / 2) / math.tan(math.radians(cam.fov) / 2)
    k = np.array([[f, 0, cam.width / 2], [0, f, cam.height / 2], [0, 0, 1.0]])
    return k, np.concatenate([rot, (-rot @ eye)[:, None]], axis=1)


def _render(cam: CameraSpec) -> DepthView:
    """Ray-cast a table plane z = 0 with a solid box |x|, |y| < BOX_HALF, 0 < z < BOX_TOP on it."""
    k, ext = _camera(cam)
    rot, eye = ext[:, :3], np.asarray(cam.eye, float)
    v, u = np.mgrid[0 : cam.height, 0 : cam.width]
    pix = np.stack([u + 0.5, v + 0.5, np.ones_like(u, float)], -1).reshape(-1, 3)
    dirs = (np.linalg.inv(k) @ pix.T).T @ rot  # world ray per unit optical depth
    depth = np.full(len(dirs), np.inf)
    label = np.zeros(len(dirs), np.int32)
    def hit(t: np.ndarray) -> np.ndarray:
        return eye + t[:, None] * dirs

    # faces of the box: top, then the four sides; the table last
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, value in [(2, BOX_TOP), (0, BOX_HALF), (0, -BOX_HALF), (1, BOX_HALF), (1, -BOX_HALF)]:
            t = (value - eye[axis]) / dirs[:, axis]
            p = hit(t)
            inside = np.ones(len(t), bool)
            for a, (lo, hi) in enumerate([(-BOX_HALF, BOX_HALF), (-BOX_HALF, BOX_HALF), (0.0, BOX_TOP)]):
                if a != axis:
                    inside &= (p[:, a] >= lo - 1e-9) & (p[:, a] <= hi + 1e-9)
            better = inside & (t > 0) & (t < depth)
            depth[better], label[better] = t[better], BOX_ID
        t = -eye[2] / dirs[:, 2]
        better = (t > 0) & (t < depth)
        depth[better], label[better] = t[better], TABLE_ID
    depth[~np.isfinite(depth)] = 0.0
    return DepthView(
        depth.reshape(cam.height, cam.width).astype(np.float32), label.reshape(cam.height, cam.width), k, ext
    )


CAMS = (
    CameraSpec(96, 96, eye=(0.0, 0.001, 0.8), target=(0.0, 0.0, 0.0), fov=50.0),
    CameraSpec(96, 96, eye=(0.6, 0.3, 0.5), target=(0.0, 0.0, 0.03), fov=50.0),
    CameraSpec(96, 96, eye=(-0.5, -0.4, 0.45), target=(0.0, 0.0, 0.03), fov=50.0),
)
# voxel centres on the table plane and the box's top, boundaries off the box's sides
SCAN = ScanSpec(
    cameras=CAMS,
    lo=(-0.205, -0.205, -0.035),
    hi=(0.195, 0.195, 0.165),
    voxel_size=0.01,
    epsilon=0.02,
    box_pad=0.01,
)


def test_backprojection_puts_known_depth_at_the_right_world_points():
    view = _render(CAMS[1])
    pts, valid = backproject(view.depth, view.intrinsic, view.extrinsic)
    labels = view.segmentation.reshape(-1)[valid]
    pts = pts[valid]
    table = pts[labels == TABLE_ID]
    assert np.abs(table[:, 2]).max() < 1e-4, "table points lie on z = 0"
    box = pts[labels == BOX_ID]
    on_top = np.isclose(box[:, 2], BOX_TOP, atol=1e-4)
    assert on_top.sum() > 50 and (np.abs(box[on_top, :2]) <= BOX_HALF + 1e-4).all()
    on_side = np.isclose(np.abs(box[:, 0]), BOX_HALF, atol=1e-4) | np.isclose(
        np.abs(box[:, 1]), BOX_HALF, atol=1e-4
    )
    assert (on_top | on_side).all(), "every box point lies on a face of the box"
    # the points project back to the pixel centres they came from
    v, u = np.mgrid[0 : CAMS[1].height, 0 : CAMS[1].width]
    uv = project(pts, CAMS[1])
    expected = np.stack([u.reshape(-1)[valid] + 0.5, v.reshape(-1)[valid] + 0.5], -1)
    assert np.abs(uv - expected).max() < 1e-3


def test_fusion_crops_to_the_bounds_and_keeps_labels():
    views = [_render(c) for c in CAMS]
    pts, labels = fuse(views, SCAN.lo, SCAN.hi)
    assert ((pts >= np.array(SCAN.lo) - 1e-6) & (pts <= np.array(SCAN.hi) + 1e-6)).all()
    assert set(np.unique(labels).tolist()) == {TABLE_ID, BOX_ID}
    everything = sum(int((v.depth > 0).sum()) for v in views)
    assert 0 < len(pts) < everything, "points outside the workspace are dropped"


def test_distance_field_is_zero_on_surfaces_grows_away_and_is_negative_inside():
    views = [_render(c) for c in CAMS]
    scan = scan_from_views(views, SCAN, np.array([BOX_ID]))
    d = scan.distance.astype(np.float32)
    c = scan.grid_points()
    assert d.shape == SCAN.grid_shape == (40, 40, 20)
    # a column above the table, away from the box: 0 at the table's voxel, then the height above it
    i, j = np.argmin(np.abs(c[:, 0, 0, 0] - 0.155)), np.argmin(np.abs(c[0, :, 0, 1] - 0.155))
    col, z = d[i, j], c[i, j, :, 2]
    k0 = int(np.argmin(np.abs(z)))
    assert col[k0] == 0.0
    above = col[k0 + 1 :]
    assert (np.diff(above) >= -1e-3).all() and above[-1] > 0.1
    assert np.allclose(above[:5], z[k0 + 1 : k0 + 6] - z[k0], atol=0.006)
    assert (col[:k0] < 0).all(), "below the table is unseen: inside"
    # the box's interior is negative, its top surface voxels zero
    idx = np.unravel_index(np.argmin(np.linalg.norm(c - [0.0, 0.0, 0.035], axis=-1)), d.shape)
    assert d[idx] < -0.02
    top = np.unravel_index(np.argmin(np.linalg.norm(c - [0.0, 0.0, BOX_TOP], axis=-1)), d.shape)
    assert abs(d[top]) < 0.011
    # occupancy: the solid below the table, the box, and a 2 cm shell; free air above it
    occ = scan.occupancy()
    assert occ[idx] and not occ[i, j, -1]
    frac = occ.mean()
    expect = (
        (c[..., 2] < 0.02)
        | (
            (np.abs(c[..., 0]) < BOX_HALF + 0.02)
            & (np.abs(c[..., 1]) < BOX_HALF + 0.02)
            & (c[..., 2] < BOX_TOP + 0.02)
        )
    ).mean()
    assert abs(frac - expect) < 0.06, (frac, expect)


def test_unsigned_field_and_empty_grid():
    pts = np.array([[0.0, 0.0, 0.0]], np.float32)
    origin = np.array([-0.05, -0.05, -0.05], np.float32)
    d = distance_field(pts, None, origin, 0.01, (11, 11, 11))
    assert d[5, 5, 5] == 0 and np.isclose(d[5, 5, 8], 0.03) and np.isclose(d.max(), math.sqrt(3) * 0.05)
    with pytest.raises(ValueError, match="no scanned point"):
        distance_field(pts + 1.0, None, origin, 0.01, (11, 11, 11))


def test_slot_boxes_contain_the_slot_points_and_are_coarse():
    views = [_render(c) for c in CAMS]
    pts, labels = fuse(views, SCAN.lo, SCAN.hi)
    boxes = slot_boxes(pts, labels, np.array([BOX_ID, 99]), pad=0.01)
    mine = pts[labels == BOX_ID]
    assert ((mine >= boxes[0, 0]) & (mine <= boxes[0, 1])).all()
    assert np.allclose(boxes[0, 0, :2], -BOX_HALF - 0.01, atol=2e-3) and np.allclose(
        boxes[0, 1, :2], BOX_HALF + 0.01, atol=2e-3
    )
    assert np.isclose(boxes[0, 1, 2], BOX_TOP + 0.01, atol=2e-3)
    assert np.isnan(boxes[1]).all(), "an unseen slot has no box"
    scan = Scan(
        pts,
        labels,
        np.zeros(SCAN.grid_shape, np.float16),
        np.float32(SCAN.lo) + np.float32(0.005),
        0.01,
        boxes[:1],
    )
    masks = scan.box_masks()
    cells = grid_centres(scan.grid_origin, 0.01, SCAN.grid_shape)[masks[0]]
    assert (
        masks.shape == (1, *SCAN.grid_shape)
        and len(cells)
        and (np.abs(cells[:, :2]) <= BOX_HALF + 0.01 + 1e-5).all()
    )
    # a slot's 3-D truth: its occupied voxels inside its box, not those outside it
    inside = tuple(np.argwhere(masks[0])[0])
    distance = np.ones(SCAN.grid_shape, np.float16)
    distance[inside] = distance[0, 0, 0] = 0.0  # two occupied voxels, (0, 0, 0) outside the box
    voxels = dataclasses.replace(scan, distance=distance).slot_voxels()
    assert voxels.shape == masks.shape and voxels.sum() == 1 and voxels[0][inside]


def test_segmented_slot_boxes_match_the_labelled_ones_and_ignore_a_stray_pixel():
    """Boxes from per-view masks (here the rendered labels, as a segmenter's) are the labelled points'
    boxes up to the trimmed edges; a stray mask pixel on the far table does not stretch them; a slot
    masked in no view has no box."""
    views = [_render(c) for c in CAMS]
    pts, labels = fuse(views, SCAN.lo, SCAN.hi)
    truth = slot_boxes(pts, labels, np.array([BOX_ID]), pad=SCAN.box_pad)[0]
    masks = []
    for view in views:
        box = view.segmentation == BOX_ID
        stray = np.zeros_like(box)
        table = np.argwhere(view.segmentation == TABLE_ID)
        stray[tuple(table[0])] = True  # a table pixel far from the box, wrongly in the box's mask
        masks.append(np.stack([box | stray, np.zeros_like(box)]))
    boxes = segmented_slot_boxes(views, masks, SCAN)
    assert np.abs(boxes[0] - truth).max() < 0.012, (boxes[0], truth)
    centre, true_centre = boxes[0].mean(axis=0), truth.mean(axis=0)
    assert np.abs(centre[:2] - true_centre[:2]).max() < 0.004
    assert np.isnan(boxes[1]).all()


def test_a_view_whose_mask_took_another_object_does_not_move_the_box_from_the_reference_view():
    """With a reference view, another view whose mask lies on the table away from the box (a segmenter
    that took another object there) is left out, and the views that agree with the reference still
    complete the box; unchecked, the wrong view's larger patch takes the box over."""
    views = [_render(c) for c in CAMS]
    masks = [(v.segmentation == BOX_ID)[None] for v in views]
    points, _ = backproject(views[1].depth, *_camera(CAMS[1]))
    points = points.reshape(*views[1].depth.shape, 3)
    # the table strip beyond x = 0.09 inside the scan's bounds, 4 cm from the box, larger than it
    far = (views[1].segmentation == TABLE_ID) & (points[..., 0] > 0.09) & (points[..., 0] < 0.19) \
        & (np.abs(points[..., 1]) < 0.19)
    wrong = [*masks[:1], far[None], *masks[2:]]
    agreeing = segmented_slot_boxes([views[0], *views[2:]], [masks[0], *masks[2:]], SCAN)
    trusted = segmented_slot_boxes(views, wrong, SCAN, reference=0)
    np.testing.assert_allclose(trusted, agreeing)
    unchecked = segmented_slot_boxes(views, wrong, SCAN)
    assert np.abs(unchecked[0] - agreeing[0]).max() > 0.05, unchecked


def _demo(k: int) -> Demo:
    rng = np.random.default_rng(k)
    return Demo(
        image=rng.integers(0, 255, (8, 8, 3), dtype=np.uint8), segmentation=np.zeros((8, 8), np.int32),
        coarse_masks=np.zeros((2, 8, 8), bool), tcp_pos=rng.normal(size=(5, 3)).astype(np.float32),
        tcp_quat=np.tile(np.array([0, 1, 0, 0], np.float32), (5, 1)), gripper=np.ones(5, np.float32),
        phases=np.array([0, 2], np.int32), seed=k, instances=["a", "b"], slot_ids=np.array([1, 2], np.int32),
        object_pos=np.zeros((2, 3), np.float32),
    )


def test_dataset_round_trip_of_the_scan_group_and_old_files_still_load(tmp_path):
    views = [_render(c) for c in CAMS]
    scan = scan_from_views(views, SCAN, np.array([BOX_ID, TABLE_ID]))
    path = tmp_path / "scan.h5"
    f, _ = open_for_writing(path, {"task": "t", "spec_digest": "x", "split": "train"}, overwrite=False)
    append_demo(f, 0, _demo(0), "{}", scan)
    append_demo(f, 1, _demo(1), "{}", scan)
    finish(f, path, {})
    ds = load_dataset(path)
    back = ds.scans[1]
    assert back.points.dtype == np.float32 and np.array_equal(back.points, scan.points)
    assert np.array_equal(back.point_labels, scan.point_labels) and back.distance.dtype == np.float16
    assert np.array_equal(back.distance, scan.distance) and np.allclose(back.grid_origin, scan.grid_origin)
    assert back.voxel_size == scan.voxel_size and back.epsilon == 0.02
    assert np.array_equal(back.slot_boxes, scan.slot_boxes) and np.array_equal(
        back.occupancy(), scan.occupancy()
    )
    old = tmp_path / "old.h5"  # written without scans, as every dataset before the scan group
    f, _ = open_for_writing(old, {"task": "t", "spec_digest": "x", "split": "train"}, overwrite=False)
    append_demo(f, 0, _demo(0), "{}")
    finish(f, old, {})
    assert load_dataset(old).scans == [None]
    with h5py.File(path, "a") as h:  # a scan on only some demonstrations is an error
        del h["demos/demo_00000/scan"]
    with pytest.raises(DatasetError, match="3-D scan"):
        load_dataset(path)


def test_box_in_drawer_spec_has_a_small_grid_and_other_specs_hash_without_scan():
    spec = load_task("box_in_drawer")
    assert spec.scan is not None and len(spec.scan.cameras) >= 3
    x, y, z = spec.scan.grid_shape
    assert max(x, y, z) <= 64 and spec.scan.epsilon == 0.02
    other = load_task("ball_in_box")
    assert other.scan is None and other.views == () and other.layout_design == "grid"
    import hashlib
    import json
    from dataclasses import asdict

    added_later = ("scan", "views", "layout_design", "hold_steps", "recipe")
    legacy = {k: v for k, v in asdict(other).items() if k not in added_later}
    for slot in legacy["slots"]:  # slot fields added later (colour filter, z/yaw ranges), unset here
        assert not slot.pop("colors") and slot.pop("z") is None and slot.pop("yaw") is None
    assert other.digest == hashlib.sha256(json.dumps(legacy, sort_keys=True).encode()).hexdigest()[:16]
