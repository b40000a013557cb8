"""Collect, store, and replay real ManiSkill demonstrations (needs the Vulkan renderer)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import langcompo.sim.collect as collect_mod
from langcompo.data.dataset import load_dataset
from langcompo.sim.collect import collect, replay
from langcompo.sim.layout import Layout
from langcompo.sim.spec import load_task
from langcompo.types import first_closed_step

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]


def test_collect_is_resumable_and_replays(tmp_path, monkeypatch):
    path = tmp_path / "bib.h5"
    real_append = collect_mod.append_demo
    calls = {"n": 0}

    def interrupt_on_second(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real_append(*args, **kwargs)

    monkeypatch.setattr(collect_mod, "append_demo", interrupt_on_second)
    with pytest.raises(KeyboardInterrupt):
        collect("ball_in_box", 2, "train", 0, path)
    assert not path.exists()
    monkeypatch.setattr(collect_mod, "append_demo", real_append)
    report = collect("ball_in_box", 2, "train", 0, path)
    assert report.resumed_from == 1 and report.demos == 2

    ds = load_dataset(path, task="ball_in_box", spec_digest=load_task("ball_in_box").digest)
    spec = load_task("ball_in_box")
    for d in ds.demos:
        assert d.image.shape == (128, 128, 3) and d.T == spec.T
        ids = set(np.unique(d.segmentation).tolist())
        assert set(d.slot_ids.tolist()) <= ids, "both objects are visible"
        assert not ids & set(range(1, 16)), "the robot is hidden from the scene camera"
        for n in range(len(d.slot_ids)):
            true = d.segmentation == d.slot_ids[n]
            assert (d.coarse_masks[n] >= true).all() and d.coarse_masks[n].sum() < 4 * true.sum() + 200
        assert first_closed_step(d.gripper) == d.phases[list(spec.phases).index("grasp")]
    rep = replay(path)
    assert rep.successes == [True, True]


def test_stock_task_demos_come_from_motion_planning(tmp_path):
    path = tmp_path / "pc.h5"
    collect("pick_cube", 1, "train", 0, path)
    ds = load_dataset(path)
    d = ds.demos[0]
    spec = load_task("pick_cube")
    assert d.T == spec.T and list(d.phases) == [0, 20, 32, 38]
    assert (d.gripper[:32] > 0).all() and (d.gripper[32:] < 0).all()
    assert replay(path).successes == [True]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), *args], capture_output=True, text=True, timeout=120
    )


def test_cli_bad_input_is_one_line_and_exit_2(tmp_path):
    r = _cli("collect", "nope", "--out", str(tmp_path / "x.h5"))
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "unknown task 'nope'" in r.stderr
    r = _cli("replay", str(tmp_path / "missing.h5"))
    assert r.returncode == 2 and "no dataset at" in r.stderr
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"\x00" * 64)
    r = _cli("replay", str(junk))
    assert r.returncode == 2 and "not a readable HDF5" in r.stderr
    existing = tmp_path / "keep.h5"
    existing.write_bytes(b"precious")
    r = _cli("collect", "ball_in_box", "-n", "1", "--out", str(existing))
    assert r.returncode == 2 and "exists; pass --overwrite" in r.stderr
    assert existing.read_bytes() == b"precious"


@pytest.mark.slow  # minutes: `make test-slow` (CI runs both passes)
def test_mesh_instance_from_a_user_file_is_decomposed_and_demonstrated(tmp_path, monkeypatch):
    import trimesh

    monkeypatch.setattr("langcompo.sim.meshes.CACHE_DIR", tmp_path / "cache")
    wall = trimesh.creation.annulus(r_min=0.021, r_max=0.025, height=0.08, sections=16)
    base = trimesh.creation.cylinder(radius=0.025, height=0.006, sections=16)
    cup = trimesh.util.concatenate([wall, base])
    cup.export(tmp_path / "cup.obj")
    (tmp_path / "mine.yaml").write_text(
        "instances:\n"
        "  - {id: my_cup, category: cup, split: train, color: [0.2, 0.8, 0.2], color_name: green, "
        "mesh: cup.obj, scale: 1.0}\n"
        "  - {id: my_paper, category: paper, split: train, color: [1, 1, 1], color_name: white, "
        "half_x: 0.05, half_y: 0.07}\n"
    )
    from langcompo.sim.objects import load_instances

    inst = load_instances(tmp_path / "mine.yaml")["my_cup"]
    assert abs(inst.params["height"] - 0.080) < 1e-3 and abs(inst.params["radius"] - 0.025) < 1e-3
    path = tmp_path / "cup.h5"
    collect("cup_on_paper", 1, "train", 0, path, instances_file=tmp_path / "mine.yaml")
    assert list((tmp_path / "cache").glob("*.glb")), "the convex decomposition is cached"
    assert load_dataset(path).demos[0].instances == ["my_cup", "my_paper"]
    # the dataset carries the definitions: no --instances needed to read it back
    from langcompo.data.dataset import dataset_instances

    carried = dataset_instances(path)
    assert (
        carried["my_cup"].params["mesh"] == str((tmp_path / "cup.obj").resolve())
        and carried["my_paper"].category == "paper"
    )
    from langcompo.checks import dataset_instances as checked  # what `train` runs before writing

    assert checked("cup_on_paper", path)["my_cup"].is_mesh


def test_unreadable_mesh_is_a_task_error(tmp_path):
    from langcompo.errors import TaskError
    from langcompo.sim.objects import load_instances

    (tmp_path / "bad.obj").write_text("this is not a mesh\n")
    (tmp_path / "mine.yaml").write_text(
        "instances:\n"
        "  - {id: x, category: cup, split: train, color: [1, 0, 0], color_name: red, "
        "mesh: bad.obj, scale: 1}\n"
    )
    with pytest.raises(TaskError, match="unreadable mesh"):
        load_instances(tmp_path / "mine.yaml")


def test_place_sphere_demos_come_from_maniskills_own_solution(tmp_path):
    path = tmp_path / "ps.h5"
    collect("place_sphere", 2, "train", 0, path)
    ds = load_dataset(path)
    spec = load_task("place_sphere")
    assert len(ds) == 2
    for d in ds.demos:
        assert d.T == spec.T and list(d.phases) == [0, 20, 32, 38, 50, 74]
        assert (d.gripper[:32] > 0).all() and (d.gripper[32:74] < 0).all() and (d.gripper[74:] > 0).all()
        assert d.true_masks().any(axis=(1, 2)).all()  # the scene camera shows the sphere and the bin
    # the first layout is a corner of both slots' ranges, and the demo starts there
    first = Layout.from_json(ds.layouts[0])
    assert first.slots[0].x in spec.slots[0].x and first.slots[1].x in spec.slots[1].x
    assert abs(ds.demos[0].object_pos[0, 0] - first.slots[0].x) < 1e-4
    assert replay(path).successes == [True, True]
