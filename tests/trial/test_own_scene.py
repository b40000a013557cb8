"""Trials on a task whose env holds only its own objects (a tiny cube_stacking run), and the step
judge on a rendered cup_on_paper scene where the wrong cup was moved."""

import json

import numpy as np
import pytest
import torch
import yaml
from mani_skill.utils.structs.pose import Pose

import langcompo.trial.prompts as prompts_module
from langcompo.pipeline import oracle_resolver
from langcompo.sim.envs import capture_scene
from langcompo.sim.objects import load_instances
from langcompo.sim.runtime import make_task_env
from langcompo.sim.spec import load_task
from langcompo.trial import (
    ObjectEntry,
    judge_placement,
    named_objects,
    scene_layout,
    scene_objects,
    trial_command,
)
from langcompo.trial.judge import placed_pairs
from langcompo.trial.objects import mask_object, named_resolver

pytestmark = pytest.mark.sim


def _write(path, data):
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_task_without_a_script_plays_the_derived_one(tiny_cube, tmp_path, monkeypatch):
    monkeypatch.setattr(prompts_module, "TRIAL_SCENES", 1)  # one scene of the derived five
    out = tmp_path / "out"
    code = trial_command("cube_stacking", tiny_cube.folder, out_dir=out)
    report = json.loads((out / "results.json").read_text())
    assert report["script"] == "the trial script derived from task cube_stacking"
    (row,) = report["steps"]
    assert row["prompts"] == ["red cube", "green cube", "blue cube"] and all(row["found"])
    assert code == (0 if row["success"] else 1) and (row["why"] is None) == row["success"]


def test_every_step_of_an_own_scene_starts_from_its_layout_and_names_the_slot_objects(tiny_cube, tmp_path,
                                                                                       capsys):
    steps = [["red cube", "green cube", "blue cube"], ["blue cube", "green cube", "red cube"]]
    script = _write(tmp_path / "t.yaml", {"task": "cube_stacking", "segmenter": "oracle",
                                          "scenes": [{"seed": 7, "steps": steps}]})
    out = tmp_path / "out"
    trial_command(script, tiny_cube.folder, out_dir=out)
    first, second = json.loads((out / "results.json").read_text())["steps"]
    assert second["poses_before"] == first["poses_before"]  # reset to the layout, not where step 1 left it
    assert len(first["poses_before"]) == 3
    assert not second["success"] and "'blue cube' names" in second["why"]
    # a scene of the task listing an object its env cannot hold: one line, exit 2, nothing written
    crowded = _write(tmp_path / "c.yaml", {"task": "cube_stacking", "scenes": [{
        "objects": [{"instance": i} for i in ("red_cube", "green_cube", "blue_cube", "lime_cube")],
        "steps": [["red cube", "green cube", "blue cube"]]}]})
    capsys.readouterr()
    assert trial_command(crowded, tiny_cube.folder, out_dir=tmp_path / "o2") == 2
    err = capsys.readouterr().err
    assert "builds only its own objects" in err and err.count("\n") == 1 and not (tmp_path / "o2").exists()


def _put_on(env, objects, obj_id, target_id):
    """Set the actor of ``obj_id`` upright on the middle of ``target_id``'s actor, at rest."""
    actors = {int(a.per_scene_id[0]): a for _, a in env.unwrapped.objects()}
    ids = {o.id: o.actor_id for o in objects}
    target = actors[ids[target_id]].pose.p
    actors[ids[obj_id]].set_pose(Pose.create_from_pq(target + torch.tensor([[0.0, 0.0, 0.002]])))


def test_the_wrong_cup_moved_onto_the_named_paper_is_judged_a_failure():
    """The shell's cup_on_paper scene: "now the glass onto the yellow paper". A category-level mask
    (the blue mug, as a segmenter that scores the category gave) moved onto the yellow paper is no
    success; the glass cup, which the named-instance oracle segments, placed there is."""
    spec = load_task("cup_on_paper")
    objects_listed = [ObjectEntry(instance=i) for i in ("glass_cup", "yellow_paper", "red_mug", "blue_mug",
                                                         "red_paper")]
    layout = scene_layout(spec, load_instances(), objects_listed, 11)
    env = make_task_env(spec, "unseen")
    try:
        env.reset(seed=11, options={"layout": layout, "reconfigure": True})
        _, seg = capture_scene(env)
        objects = scene_objects(env)
        by_id = {o.id: o for o in objects}
        prompts = ["glass", "yellow paper"]
        named = [named_objects(p, objects, spec) for p in prompts]
        before = placed_pairs(env, objects)
        assert before == set()
        # the category's reading of "glass" names every cup; one of them is the blue mug
        assert len(oracle_resolver(env)("glass")) == 3
        assert named_resolver(env, spec)("glass") == [by_id["glass_cup"].actor_id]
        blue_mask = seg == by_id["blue_mug"].actor_id
        glass_mask = np.isin(seg, named_resolver(env, spec)("glass"))
        yellow_mask = np.isin(seg, named_resolver(env, spec)("yellow paper"))
        masks = [mask_object(m, seg, objects) for m in (blue_mask, yellow_mask)]
        assert [m.id for m in masks] == ["blue_mug", "yellow_paper"]
        _put_on(env, objects, "blue_mug", "yellow_paper")
        after = placed_pairs(env, objects)
        assert after == {("blue_mug", "yellow_paper")}  # the category is right: a cup on the paper
        wrong = judge_placement(prompts, named, masks, 0, 1, before, after)
        assert not wrong.success and "blue mug" in wrong.reason
        glass = [mask_object(m, seg, objects) for m in (glass_mask, yellow_mask)]
        assert not judge_placement(prompts, named, glass, 0, 1, before, after).success  # glass not moved
        _put_on(env, objects, "glass_cup", "yellow_paper")
        after = placed_pairs(env, objects)
        assert ("glass_cup", "yellow_paper") in after
        assert judge_placement(prompts, named, glass, 0, 1, before, after).success
    finally:
        env.close()
