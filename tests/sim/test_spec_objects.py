"""Task specs, instance files and the train/unseen split."""

import math
from pathlib import Path

import numpy as np
import pytest

from langcompo.errors import TaskError
from langcompo.sim.objects import CATEGORIES, _ring_segments, load_instances
from langcompo.sim.spec import available_tasks, load_task

OUR_TASKS = ["ball_in_box", "cup_on_paper", "pick_to_bowl"]


def test_all_tasks_load_with_consistent_lengths():
    names = available_tasks()
    assert set(OUR_TASKS + ["pick_cube", "stack_cube"]) <= set(names)
    for name in names:
        spec = load_task(name)
        assert spec.T == sum(spec.phases.values()) > 0
        assert len(spec.slots) >= 2 and spec.camera.width == 128
        assert spec.digest == load_task(name).digest


def test_hold_steps_set_execution_and_leave_the_digest_alone():
    from dataclasses import replace

    from langcompo.sim.executor import executor_config

    bib, drawer = load_task("ball_in_box"), load_task("box_in_drawer")
    assert (bib.hold_steps, drawer.hold_steps) == (4, 25)
    assert (
        executor_config(drawer).hold_steps == 25
        and executor_config(drawer).settle_steps == drawer.settle_steps
    )
    assert replace(bib, hold_steps=12).digest == bib.digest  # datasets and models stay valid
    assert replace(bib, settle_steps=bib.settle_steps + 1).digest != bib.digest


def test_unknown_task_names_the_available_ones():
    with pytest.raises(TaskError, match="unknown task 'nope'.*ball_in_box"):
        load_task("nope")


@pytest.mark.parametrize(("edit", "message"), [
    ({"env_id": []}, r"env_id must be text, got \[\] \(list\)"),
    ({"settle_steps": "20"}, "settle_steps must be a whole number, got '20'"),
    ({"phases": {"approach": 2.5}}, "phases must be a mapping of strings to whole numbers"),
    ({"camera": {"width": True}}, "width must be a whole number, got True"),
    ({"camera": [128]}, "camera must be a mapping"),
    ({"slots": "ball"}, "slots: is a list of mappings"),
    ({"slots": [7]}, r"slots\[0\] must be a mapping"),
], ids=["env_id-list", "int-as-text", "fractional-phase", "bool-width", "camera-list", "slots-text",
        "slot-number"])
def test_a_field_of_the_wrong_type_is_named(tmp_path: Path, edit: dict, message: str):
    """A spec whose YAML parses but gives a field the wrong type is refused at load, naming the field
    (before, ``env_id: []`` loaded and broke ``langcompo tasks``'s table with a traceback)."""
    import yaml

    data = {**yaml.safe_load((Path(load_task("ball_in_box").instances_path()).parent / "ball_in_box.yaml")
                             .read_text()), "name": "typed_task", **edit}
    path = tmp_path / "typed_task.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(TaskError, match=message):
        load_task(str(path))


def test_a_slot_list_given_as_text_is_not_split_into_letters(tmp_path: Path):
    import yaml

    data = yaml.safe_load((Path(load_task("ball_in_box").instances_path()).parent / "ball_in_box.yaml")
                          .read_text())
    data["slots"][0]["categories"] = "ball"
    path = tmp_path / "letters.yaml"
    path.write_text(yaml.safe_dump({**data, "name": "letters"}))
    with pytest.raises(TaskError, match="categories must be a list of strings"):
        load_task(str(path))


@pytest.mark.parametrize("task", OUR_TASKS)
def test_each_slot_has_disjoint_train_and_unseen_instances(task):
    spec = load_task(task)
    instances = load_instances(spec.instances_path())
    for slot in spec.slots:
        train = instances.select(slot.categories, "train")
        unseen = instances.select(slot.categories, "unseen")
        assert train and unseen, slot.name
        train_shapes = {(i.category, tuple(sorted(i.params.items()))) for i in train}
        unseen_shapes = {(i.category, tuple(sorted(i.params.items()))) for i in unseen}
        assert not train_shapes & unseen_shapes, "an unseen instance has a training instance's shape"
        assert not {i.id for i in train} & {i.id for i in unseen}


def test_every_primitive_category_has_instances():
    instances = load_instances()
    present = {i.category for i in instances.instances.values()}
    assert set(CATEGORIES) - {"mesh"} <= present


def test_user_instance_file_and_its_errors(tmp_path: Path):
    good = tmp_path / "mine.yaml"
    good.write_text(
        "instances:\n"
        "  - {id: big_ball, category: ball, split: train, color: [1, 0, 0], color_name: red, radius: 0.03}\n"
    )
    assert load_instances(good)["big_ball"].params["radius"] == 0.03
    bad_cat = tmp_path / "bad.yaml"
    bad_cat.write_text(
        "instances:\n  - {id: x, category: teapot, split: train, color: [1, 0, 0], color_name: red}\n"
    )
    with pytest.raises(TaskError, match="unknown category 'teapot'"):
        load_instances(bad_cat)
    missing = tmp_path / "missing.yaml"
    missing.write_text(
        "instances:\n  - {id: x, category: ball, split: train, color: [1, 0, 0], color_name: red}\n"
    )
    with pytest.raises(TaskError, match="missing shape parameters"):
        load_instances(missing)
    with pytest.raises(TaskError, match="cannot read"):
        load_instances(tmp_path / "absent.yaml")
    mesh = tmp_path / "mesh.yaml"
    mesh.write_text(
        "instances:\n"
        "  - {id: m, category: cup, split: train, color: [1, 0, 0], color_name: red, "
        "mesh: no.obj, scale: 1}\n"
    )
    with pytest.raises(TaskError, match="mesh file .* not found"):
        load_instances(mesh)


def _rotate(q, v):
    """Rotate vector v by the unit quaternion q (w, x, y, z)."""
    w, x, y, z = q
    u = np.array([x, y, z])
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


def test_a_tilted_ring_widens_upwards_like_a_bowl():
    base, height = 0.025, 0.04
    for p, q, half in _ring_segments(base, height, 0.005, 16, tilt=math.radians(25)):
        axis = _rotate(q, np.array([0.0, 0.0, half[2]]))  # the segment's half-height axis, world frame
        bottom, top = np.asarray(p) - axis, np.asarray(p) + axis
        assert abs(bottom[2]) < 1e-6 and abs(top[2] - height) < 1e-6
        assert np.hypot(*top[:2]) - np.hypot(*bottom[:2]) == pytest.approx(
            height * math.tan(math.radians(25)), abs=1e-4
        )
        assert np.hypot(*bottom[:2]) == pytest.approx(base + 0.0025, abs=1e-4)  # the floor's edge
