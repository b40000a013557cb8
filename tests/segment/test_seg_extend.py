"""Extending the embedded segmenter to a task: the vocabulary it gains, the renders of the task's
own env it learns from, the instance variants, and the command end to end (slow)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from langcompo.errors import LangcompoError
from langcompo.segment.builder import DEFAULT_EMBEDDED_WEIGHTS
from langcompo.segment.embedded import VOCABULARY_FILE, build_model, load_embedded, save_embedded
from langcompo.segment.recipe import PROCEDURAL_CATEGORIES, task_vocabulary
from langcompo.segment.vocabulary import load_vocabulary, save_vocabulary
from langcompo.sim.objects import load_instances
from langcompo.sim.spec import available_tasks, load_task


@pytest.fixture(scope="module")
def vocab():
    return load_vocabulary()


def test_extended_vocabulary_adds_categories_and_drops_taken_phrasings(vocab):
    base = vocab.restricted(PROCEDURAL_CATEGORIES)
    assert set(base.categories) == set(PROCEDURAL_CATEGORIES) and base.parse("wall") is None
    assert all(set(g) <= set(PROCEDURAL_CATEGORIES) for g in base.confusable)
    grown = base.extended({"wall": ["Grey  wall", "wall", "carton"]})
    assert grown.train["wall"] == ("grey wall", "wall")  # "carton" is a box's phrasing already
    assert grown.parse("brown wall").category == "wall" and grown.parse("carton").category == "box"
    with pytest.raises(LangcompoError, match="belongs to another category"):
        base.extended({"crate_thing": ["crate"]})
    with pytest.raises(LangcompoError, match="in the vocabulary already"):
        base.extended({"ball": ["orb"]})


def test_vocabulary_round_trips_through_yaml(vocab, tmp_path):
    grown = vocab.restricted(PROCEDURAL_CATEGORIES).extended({"gadget": ["gizmo"]})
    save_vocabulary(grown, tmp_path / "v.yaml")
    assert load_vocabulary(tmp_path / "v.yaml") == grown


def test_task_vocabulary_names_what_the_slots_need(vocab):
    base = vocab.restricted(PROCEDURAL_CATEGORIES)
    specs = [load_task("wall_avoidance"), load_task("incline_pick_place"), load_task("cube_stacking")]
    grown, added = task_vocabulary(specs, base)
    assert added == ["carton", "goal", "platform", "wall"]  # cube_stacking's cubes are known
    assert grown.train["wall"] == ("wall",) and grown.train["goal"] == ("goal",)
    assert grown.train["carton"] == ("cuboid",)  # the prompt's noun; "carton" is a box's phrasing
    assert grown.parse("grey wall").colour == "grey"
    assert vocab.split_colour("Light  Blue glass cup") == ("light blue", "glass cup")


def test_the_shipped_vocabulary_covers_every_shipped_task(vocab):
    grown, added = task_vocabulary([load_task(t) for t in available_tasks()], vocab)
    assert added == [] and grown == vocab
    for task in available_tasks():  # every slot's prompt names a category the segmenter learns
        spec = load_task(task)
        for slot in spec.slots:
            assert vocab.parse(slot.prompt) is not None or set(slot.categories) <= set(vocab.categories), (
                task, slot.prompt)


def test_a_segmenter_folder_carries_its_own_vocabulary(tmp_path, vocab, tiny_config):
    from langcompo.segment.instances import InstanceSelector

    save_embedded(tmp_path / "seg", build_model(tiny_config, 0), tiny_config)
    assert load_embedded(tmp_path / "seg").vocabulary is None  # the shipped vocabulary's segmenter
    grown = vocab.restricted(PROCEDURAL_CATEGORIES).extended({"gadget": ["gizmo"]})
    save_vocabulary(grown, tmp_path / "seg" / VOCABULARY_FILE)
    seg = load_embedded(tmp_path / "seg")
    assert seg.vocabulary == grown
    assert seg.anchors().shape[0] == len(grown.all_prompts("train")) < len(vocab.all_prompts("train"))
    assert InstanceSelector(seg).vocabulary.parse("red gizmo").category == "gadget"
    from langcompo.segment.builder import build_segmenter, check_backend  # a folder is a --segmenter

    assert build_segmenter(str(tmp_path / "seg")).vocabulary == grown
    assert check_backend(str(tmp_path / "seg")) == str(tmp_path / "seg") and check_backend("oracle")
    with pytest.raises(LangcompoError, match="or the folder of an embedded segmenter's weights"):
        check_backend(str(tmp_path))  # a folder without a checkpoint


def test_instance_variants_vary_and_avoid_unseen_instances(vocab):
    from langcompo.sim.segscenes import _similar, instance_variants

    pool = load_instances(load_task("incline_pick_place").instances_path())
    train = [i for i in pool.instances.values()
             if i.split == "train" and i.category in ("carton", "platform")]
    unseen = [i for i in pool.instances.values() if i.split == "unseen"]
    a = instance_variants(train, unseen, vocab.colours, 4, np.random.default_rng(0))
    b = instance_variants(train, unseen, vocab.colours, 4, np.random.default_rng(0))
    assert [v.id for v in a] == [v.id for v in b] and [v.color for v in a] == [v.color for v in b]
    assert a[:len(train)] == train and len(a) > 2 * len(train)
    assert all(v.split == "train" and not _similar(v, unseen) for v in a[len(train):])
    assert len({v.color_name for v in a}) >= 3  # other colours than the training instances' blue and brown
    base = {i.id: i for i in train}
    for v in a[len(train):]:
        orig = base[v.id.rsplit("_v", 1)[0]]
        ratio = v.params["half_x"] / orig.params["half_x"]
        assert 0.85 <= ratio <= 1.15


def test_task_renders_label_each_object_by_its_prompt_and_actor(vocab):
    """The task's own env and camera: slots labelled as their prompts read, the colour word from
    the prompt, else the instance's, else (stock envs) the pixels' nearest vocabulary colour."""
    from langcompo.sim.segscenes import task_env_scenes

    walls = list(task_env_scenes(load_task("wall_avoidance"), 2, "unseen", 5, vocab))
    assert [s.categories for s in walls] == [["wall", "wall", "goal"]] * 2
    goals = {i.id: i for i in load_instances(load_task("wall_avoidance").instances_path()).instances.values()}
    for s in walls:
        assert s.colours[:2] == ["grey", "brown"] and s.instances[2] in goals
        assert s.colours[2] == goals[s.instances[2]].color_name and goals[s.instances[2]].split == "unseen"
        assert s.masks.shape == (3, *s.image.shape[:2]) and s.masks.any(axis=(1, 2)).all()
        assert (s.masks.sum(0) <= 1).all()  # one actor per pixel
    cube = next(iter(task_env_scenes(load_task("pick_cube"), 1, "train", 0, vocab)))
    assert cube.categories == ["cube", "ball"] and cube.colours == ["red", "green"]


@pytest.mark.slow  # about 2 minutes: renders, a few steps, two evaluations
def test_extend_command_teaches_a_new_category_and_keeps_the_folder_whole(tmp_path, vocab):
    from langcompo.app import main

    base = tmp_path / "base"
    shutil.copytree(DEFAULT_EMBEDDED_WEIGHTS, base)
    save_vocabulary(vocab.restricted(PROCEDURAL_CATEGORIES), base / VOCABULARY_FILE)  # knows no platform
    out = tmp_path / "ext"
    with pytest.raises(SystemExit) as exc:
        main(["segmenter", "extend", "--task", "incline_pick_place", "--base", str(base), "--out", str(out),
              "--work-dir", str(tmp_path / "work"),
              "--scenes", "3", "--replay", "4", "--replay-per-task", "0", "--steps", "2",
              "--eval-per-task", "1"])
    assert exc.value.code in (0, None)
    seg = load_embedded(out)
    assert {"carton", "platform"} <= set(seg.vocabulary.categories)
    assert "wall" not in seg.vocabulary.categories
    metrics = json.loads((out / "evaluation.json").read_text())
    assert metrics["added_categories"] == ["carton", "platform"]
    assert set(metrics["tasks_unseen"]) == {"incline_pick_place"}
    assert 0 <= metrics["base_categories"]["after"]["miou_default"] <= 1
    assert seg.colours is not None
