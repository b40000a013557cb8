"""Datasets carry the instance definitions they were recorded with (a user's mesh instance included)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from langcompo import checks
from langcompo.data.dataset import append_demo, dataset_instances, finish, load_dataset, open_for_writing
from langcompo.errors import LangcompoError, TaskError
from langcompo.sim.instance_record import instance_record, instances_from_record, write_instance_file
from langcompo.sim.objects import load_instances
from langcompo.types import Demo


def _user_file(tmp_path):
    import trimesh

    trimesh.creation.cylinder(radius=0.03, height=0.09, sections=12).export(tmp_path / "mug.obj")
    path = tmp_path / "mine.yaml"
    path.write_text(
        "instances:\n"
        "  - {id: my_mug, category: cup, split: train, color: [0.2, 0.8, 0.2], color_name: green, "
        "mesh: mug.obj, scale: 1.0}\n"
        "  - {id: my_paper, category: paper, split: train, color: [1, 1, 1], color_name: white, "
        "half_x: 0.05, half_y: 0.07}\n"
    )
    return path


def _demo(instances: list[str]) -> Demo:
    rng = np.random.default_rng(0)
    T = 8
    return Demo(
        image=rng.integers(0, 255, (8, 8, 3), dtype=np.uint8),
        segmentation=np.zeros((8, 8), np.int32),
        coarse_masks=np.zeros((2, 8, 8), bool),
        tcp_pos=np.zeros((T, 3), np.float32),
        tcp_quat=np.tile(np.array([1, 0, 0, 0], np.float32), (T, 1)),
        gripper=np.ones(T, np.float32),
        phases=np.array([0, 4], np.int32),
        seed=0,
        instances=instances,
        slot_ids=np.array([1, 2], np.int32),
        object_pos=np.zeros((2, 3), np.float32),
    )


def _dataset(tmp_path, record: dict | None, instances=("my_mug", "my_paper")):
    path = tmp_path / "d.h5"
    header = {"task": "cup_on_paper", "spec_digest": "abc", "split": "train", "seed": 0, "requested": 1}
    if record is not None:
        header["instances"] = record
    f, _ = open_for_writing(path, header, overwrite=True)
    append_demo(f, 0, _demo(list(instances)), "{}")
    finish(f, path, {})
    return path


def test_the_record_rebuilds_the_instance_set(tmp_path) -> None:
    original = load_instances(_user_file(tmp_path))
    record = json.loads(json.dumps(instance_record(original)))  # stored as JSON in the HDF5 file
    rebuilt = instances_from_record(record, "d.h5")
    assert list(rebuilt.instances) == ["my_mug", "my_paper"] and rebuilt.digest == original.digest
    for iid in rebuilt.instances:
        a, b = original[iid], rebuilt[iid]
        assert (a.category, a.split, a.color, a.color_name) == (b.category, b.split, b.color, b.color_name)
        assert json.dumps(a.params, sort_keys=True) == json.dumps(b.params, sort_keys=True)
    assert record["definitions"][0]["mesh_sha256"] and "mesh_sha256" not in record["definitions"][1]
    again = load_instances(write_instance_file(rebuilt, tmp_path / "out" / "instances.yaml"))
    assert abs(again["my_mug"].params["height"] - original["my_mug"].params["height"]) < 1e-9


def test_a_dataset_carries_its_instances_and_old_ones_still_load(tmp_path) -> None:
    path = _dataset(tmp_path, instance_record(load_instances(_user_file(tmp_path))))
    assert dataset_instances(path)["my_mug"].category == "cup"
    assert dataset_instances(load_dataset(path))["my_paper"].params["half_y"] == 0.07
    assert checks.dataset_instances("cup_on_paper", path)["my_mug"].is_mesh
    old = _dataset(tmp_path, None)
    assert dataset_instances(old) is None and len(load_dataset(old)) == 1
    with pytest.raises(
        LangcompoError, match="names instance 'my_mug', which .*instances.yaml does not define; pass"
    ):
        checks.dataset_instances("cup_on_paper", old)
    assert checks.dataset_instances("cup_on_paper", old, load_instances(tmp_path / "mine.yaml"))["my_mug"]


def test_a_moved_or_changed_mesh_is_one_line(tmp_path) -> None:
    path = _dataset(tmp_path, instance_record(load_instances(_user_file(tmp_path))))
    mesh = tmp_path / "mug.obj"
    mesh.write_text(mesh.read_text() + "# edited\n")
    with pytest.raises(
        TaskError, match="mesh of instance 'my_mug' .* changed since the dataset was collected"
    ) as info:
        dataset_instances(path)
    assert "\n" not in str(info.value)
    mesh.rename(tmp_path / "elsewhere.obj")
    with pytest.raises(TaskError, match="mesh of instance 'my_mug' moved: .*mug.obj not found"):
        dataset_instances(path)


def test_a_run_keeps_the_datasets_instances_as_a_file(tmp_path) -> None:
    from langcompo.sim.instance_record import run_instances_file, save_run_instances

    carrying = _dataset(tmp_path, instance_record(load_instances(_user_file(tmp_path))))
    run = tmp_path / "run"
    assert run_instances_file(run) is None
    written = save_run_instances(dataset_instances(load_dataset(carrying)), run)
    assert written == run_instances_file(run) and load_instances(written)["my_mug"].is_mesh
    assert (
        save_run_instances(dataset_instances(load_dataset(_dataset(tmp_path, None))), tmp_path / "old_run")
        is None
    )
    own = load_instances(
        tmp_path / "mine.yaml"
    )  # the record is the task's own file unchanged: nothing to keep
    assert save_run_instances(dataset_instances(carrying), tmp_path / "plain_run", task_instances=own) is None
    assert save_run_instances(dataset_instances(carrying), tmp_path / "given", tmp_path / "mine.yaml",
                              task_instances=own)
    assert run_instances_file(tmp_path / "old_run") is None
