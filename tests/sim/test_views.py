"""Tasks with more than one scene camera: the ``views:`` spec entry, its digest, the datasets that
store every view, and (with the renderer) demonstrations recorded from two cameras."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import h5py
import numpy as np
import pytest

from langcompo.data.dataset import append_demo, finish, load_dataset, open_for_writing
from langcompo.errors import DatasetError, TaskError
from langcompo.sim import spec as spec_module
from langcompo.sim.collect import camera_record, collect, dataset_header
from langcompo.sim.objects import load_instances
from langcompo.sim.spec import CameraSpec, load_task
from langcompo.types import Demo, View
from tests.sim.test_dataset_executor import _demo as single_view_demo

# A user's single-view task (the shipped cup_in_box example at a small camera). Its digest below is
# what spec.py computed for it before views existed: datasets and models carry such digests.
SPEC = """\
name: views_test_task
env_id: LangcompoTabletop-v1
description: Put the cup in the box, seen by two cameras.
demonstrator: scripted
slots:
  - {name: cup, categories: [cup], prompt: cup, role: pick, x: [-0.08, 0.04], y: [-0.16, -0.06]}
  - {name: box, categories: [box], prompt: box, role: place, x: [-0.06, 0.04], y: [0.07, 0.14]}
phases: {approach: 20, descend: 12, grasp: 8, lift: 16, transport: 22, lower: 10, release: 8, retreat: 8}
camera: {width: 64, height: 48, eye: [0.28, 0.0, 0.50], target: [-0.03, 0.0, 0.0], fov: 48.0}
"""
SINGLE_VIEW_DIGEST = "b07304b460857ff2"
SIDE_VIEW = "  - {eye: [0.0, 0.55, 0.45], target: [0.0, 0.0, 0.05], width: 40}\n"


@pytest.fixture()
def write_spec(tmp_path: Path, monkeypatch):
    """Write a variant of SPEC (``extra`` appended) and return its path; each test's spec is another
    file of the same name, so the paths earlier tests loaded are forgotten."""
    monkeypatch.setattr(spec_module, "_LOADED_BY_PATH", {})

    def write(extra: str = "", name: str = "views_test_task") -> Path:
        path = tmp_path / f"{name}.yaml"
        path.write_text(SPEC.replace("name: views_test_task", f"name: {name}") + extra)
        return path

    return write


def test_views_inherit_the_cameras_size_and_fov(write_spec) -> None:
    spec = load_task(str(write_spec("views:\n" + SIDE_VIEW + "  - {eye: [0.4, -0.3, 0.3], target: [0, 0, 0],"
                                    " fov: 60, height: 32}\n")))
    side, other = spec.views
    assert side == CameraSpec(width=40, height=48, eye=(0.0, 0.55, 0.45), target=(0.0, 0.0, 0.05), fov=48.0)
    assert (other.width, other.height, other.fov) == (64, 32, 60)
    assert spec.cameras == (spec.camera, side, other)
    assert load_task(str(write_spec())).views == () and load_task(str(write_spec("views:\n"))).views == ()


def test_the_digest_changes_only_for_a_task_with_views(write_spec) -> None:
    single = load_task(str(write_spec()))
    assert single.cameras == (single.camera,)
    assert single.digest == SINGLE_VIEW_DIGEST  # as before views existed
    with_view = load_task(str(write_spec("views:\n" + SIDE_VIEW)))
    assert with_view.digest != single.digest
    moved = load_task(str(write_spec("views:\n" + SIDE_VIEW.replace("0.55", "0.6"))))
    assert moved.digest not in (single.digest, with_view.digest)


@pytest.mark.parametrize(
    ("views", "message"),
    [
        ("views: {eye: [0, 0, 1], target: [0, 0, 0]}\n", "views must be a list"),
        ("views: [[0, 0, 1]]\n", r"views\[0\] must be a mapping"),
        ("views:\n  - {eye: [0, 0.5, 0.5], target: [0, 0, 0], zoom: 2}\n", r"unknown keys \['zoom'\]"),
        ("views:\n  - {eye: [0, 0.5, 0.5]}\n", r"views\[0\] needs target"),
        ("views:\n  - {eye: [0, 0.5], target: [0, 0, 0]}\n", "three numbers"),
        ("views:\n  - {eye: [], target: [0, 0, 0]}\n", "three numbers"),
        ("views:\n  - {eye: [0, 0, 0], target: [0, 0, 0]}\n", "the same point"),
        ("views:\n  - {eye: [0, 0.5, 0.5], target: [0, 0, 0], width: 0}\n", "positive whole numbers"),
        ("views:\n  - {eye: [0, 0.5, 0.5], target: [0, 0, 0], fov: 180}\n", "between 0 and 180"),
        ("views:\n  - {eye: [0.28, 0.0, 0.50], target: [-0.03, 0.0, 0.0]}\n", "same camera as view 0"),
        ("views:\n" + SIDE_VIEW * 2, r"views\[1\] is the same camera as view 1"),
    ],
)
def test_a_malformed_view_is_a_one_line_task_error(write_spec, views: str, message: str) -> None:
    with pytest.raises(TaskError, match=message) as error:
        load_task(str(write_spec(views)))
    assert "\n" not in str(error.value)


def test_the_header_records_views_only_for_a_multi_view_task(write_spec) -> None:
    instances = load_instances()
    single = dataset_header(load_task(str(write_spec())), instances, "train", 0, 1, False)
    assert "views" not in single  # a single-view partial file resumes against the header it has
    spec = load_task(str(write_spec("views:\n" + SIDE_VIEW, name="views_test_task_2")))
    header = dataset_header(spec, instances, "train", 0, 1, False)
    assert header["views"] == [camera_record(spec.views[0])]
    assert header["camera"] == camera_record(spec.camera)
    assert header["views"][0] == {"width": 40, "height": 48, "eye": [0.0, 0.55, 0.45],
                                  "target": [0.0, 0.0, 0.05], "fov": 48.0}


# -- datasets -------------------------------------------------------------------------------------
SIZES = [(12, 20), (8, 8)]  # (H, W) of views 1 and 2; view 0 is 16 x 16
CAMERAS = [{"width": w, "height": h, "eye": [0.0, 0.5, 0.4], "target": [0.0, 0.0, 0.0], "fov": 48.0}
           for h, w in SIZES]
HEADER = {"task": "ball_in_box", "spec_digest": "abc", "split": "train", "seed": 0, "requested": 2}


def _view(rng: np.random.Generator, h: int, w: int) -> View:
    return View(
        image=rng.integers(0, 255, (h, w, 3), dtype=np.uint8),
        segmentation=rng.integers(0, 3, (h, w)).astype(np.int32),
        coarse_masks=rng.random((2, h, w)) > 0.5,
    )


def _demo(seed: int, sizes: list[tuple[int, int]] = SIZES, T: int = 12) -> Demo:
    """test_dataset_executor's random demonstration with a random view of each size in ``sizes``."""
    rng = np.random.default_rng([seed, 1])
    return dataclasses.replace(single_view_demo(seed, T), views=[_view(rng, h, w) for h, w in sizes])


def _write(path: Path, demos: list[Demo], cameras: list[dict] | None = CAMERAS) -> None:
    f, _ = open_for_writing(path, {**HEADER, **({"views": cameras} if cameras else {})}, overwrite=False)
    for k, d in enumerate(demos):
        append_demo(f, k, d, f'{{"k": {k}}}')
    finish(f, path, {})


def test_two_views_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "d.h5"
    _write(path, [_demo(0), _demo(1)])
    ds = load_dataset(path, task="ball_in_box", spec_digest="abc")
    assert ds.num_views == 3 and ds.meta["views"] == CAMERAS
    for k, d in enumerate(ds.demos):
        want = _demo(k)
        assert d.num_views == 3 and len(d.views) == 2
        np.testing.assert_array_equal(d.image, want.image)
        for got, expected in zip(d.views, want.views):
            for name in ("image", "segmentation", "coarse_masks"):
                np.testing.assert_array_equal(getattr(got, name), getattr(expected, name))
                assert getattr(got, name).dtype == getattr(expected, name).dtype
        assert d.view(2).image.shape == (8, 8, 3) and d.true_masks(view=1).shape == (2, 12, 20)
    with h5py.File(path) as f:
        assert sorted(f["demos/demo_00000/views"]) == ["view_1", "view_2"]
        assert f["demos/demo_00000/views/view_1/image"].compression == "gzip"


def test_a_single_view_dataset_loads_with_no_views(tmp_path: Path) -> None:
    path = tmp_path / "old.h5"
    _write(path, [_demo(0, sizes=[]), _demo(1, sizes=[])], cameras=None)
    with h5py.File(path) as f:
        assert "views" not in f.attrs and "views" not in f["demos/demo_00000"]  # as files before views
    ds = load_dataset(path)
    assert ds.num_views == 1 and all(d.views == [] and d.num_views == 1 for d in ds.demos)
    np.testing.assert_array_equal(ds.demos[1].view(0).image, _demo(1).image)


def test_inconsistent_views_are_dataset_errors(tmp_path: Path) -> None:
    path = tmp_path / "d.h5"
    _write(path, [_demo(0), _demo(1)])
    with h5py.File(path, "a") as f:  # view 2 of demo 1: a segmentation of another size than its image
        group = f["demos/demo_00001/views/view_2"]
        del group["segmentation"]
        group["segmentation"] = np.zeros((8, 9), np.int32)
    with pytest.raises(DatasetError, match=r"d\.h5: demonstration 1 view 2 has inconsistent shapes"):
        load_dataset(path)

    other = tmp_path / "sizes.h5"  # view 1 of another size in demo 1 than in demo 0
    _write(other, [_demo(0), _demo(1, sizes=[(12, 16), (8, 8)])])
    with pytest.raises(DatasetError, match="demonstration 1 view 1 has inconsistent shapes"):
        load_dataset(other)

    missing = tmp_path / "missing.h5"  # demo 0 lost its views: fewer than the root attribute lists
    _write(missing, [_demo(0), _demo(1)])
    with h5py.File(missing, "a") as f:
        del f["demos/demo_00000/views"]
    with pytest.raises(DatasetError, match="missing.h5: demonstration 0 has 0 further views.*lists 2"):
        load_dataset(missing)

    f, _ = open_for_writing(tmp_path / "short.h5", {**HEADER, "views": CAMERAS}, overwrite=False)
    with f, pytest.raises(DatasetError, match="demonstration 0 has 1 further views.*lists 2"):
        append_demo(f, 0, _demo(0, sizes=SIZES[:1]), "{}")  # refused before anything is written
    with h5py.File(tmp_path / "short.h5.partial") as f:
        assert len(f["demos"]) == 0


# -- recording (needs the renderer) ---------------------------------------------------------------
@pytest.mark.sim
def test_a_task_with_a_side_view_records_both_cameras(write_spec, tmp_path: Path) -> None:
    spec_path = write_spec("views:\n" + SIDE_VIEW, name="views_e2e_task")
    spec = load_task(str(spec_path))
    path = tmp_path / "two_views.h5"
    collect(str(spec_path), 1, "train", 0, path)
    ds = load_dataset(path, task=spec.name, spec_digest=spec.digest)
    assert ds.num_views == 2 and ds.meta["views"] == [camera_record(spec.views[0])]
    d = ds.demos[0]
    side = d.views[0]
    assert d.image.shape == (48, 64, 3) and side.image.shape == (48, 40, 3)  # the view's own size
    assert not np.array_equal(side.image, d.image[:, :40])
    for v in (0, 1):
        seg = d.view(v).segmentation
        assert not set(np.unique(seg).tolist()) & set(range(1, 16)), f"the robot is hidden in view {v}"
        true = d.true_masks(view=v)
        assert true.any(axis=(1, 2)).all(), f"both objects are seen in view {v}"
        assert (d.view(v).coarse_masks >= true).all()  # each view's coarse masks are its own
    pixels = [d.true_masks(view=v).sum(axis=(1, 2)) for v in (0, 1)]  # [N] per view
    assert not np.array_equal(*pixels), "the side view sees the objects at other sizes"


@pytest.mark.sim
@pytest.mark.slow  # ~15 s: ManiSkill's motion-planning solution of PickCube
def test_motion_planned_demos_record_the_views_an_env_is_given() -> None:
    from langcompo.sim.demos import record_mplib
    from langcompo.sim.layout import sample_layouts
    from langcompo.sim.runtime import make_env

    spec = load_task("pick_cube")
    view = CameraSpec(width=96, height=64, eye=(0.0, 0.6, 0.4), target=(0.0, 0.0, 0.15), fov=50.0)
    env = make_env("LangcompoPickCube-v1", "pd_joint_pos", views=(view,))  # overrides the spec's views
    try:
        assert list(env.unwrapped.scene.sensors) == ["scene_camera", "scene_camera_1"]
        layout = sample_layouts(spec, load_instances(spec.instances_path()), 1, "train", 0)[0]
        demo = record_mplib(env, spec, layout, 0).demo
    finally:
        env.close()
    assert demo is not None and demo.num_views == 2
    assert demo.image.shape == (128, 128, 3) and demo.views[0].image.shape == (64, 96, 3)
    assert demo.true_masks(view=1).any(axis=(1, 2)).all()  # the cube and the goal, seen from the side
