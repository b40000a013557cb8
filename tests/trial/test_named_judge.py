"""The step judges score the named instance, not its category; which tasks hold multi-object scenes;
prompt sets and trial scripts derived from a task spec. No simulator needed."""

from pathlib import Path

import numpy as np
import pytest

from langcompo.errors import LangcompoError, TaskError
from langcompo.sim.objects import load_instances
from langcompo.sim.spec import available_tasks, load_task
from langcompo.trial import (
    SceneObject,
    derive_prompt_set,
    derive_trial_script,
    find_trial_script,
    holds_extra_objects,
    judge_own_scene,
    judge_placement,
    load_prompt_set,
    load_trial_script,
    named_objects,
    save_trial_script,
    scene_layout,
)
from langcompo.trial.objects import layout_scene_objects, mask_object, slot_description
from langcompo.trial.prompts import PROMPTS_DIR, slot_pool
from langcompo.trial.session import trial_layout

ROOT = Path(__file__).resolve().parents[2]
INSTANCES = load_instances()
CUP_ON_PAPER = load_task("cup_on_paper")
# the shell's cup_on_paper scene: slot objects first (a cup, a paper), then the other objects
CUPS = layout_scene_objects(INSTANCES, ["glass_cup", "yellow_paper"], ["red_mug", "blue_mug", "red_paper"])
BY_ID = {o.id: o for o in CUPS}
OWN_SCENE_TASKS = ["pick_cube", "stack_cube", "place_sphere", "cube_stacking", "wall_avoidance",
                   "incline_pick_place", "cup_stacking", "box_in_drawer"]


def _ids(prompt, objects=CUPS, spec=CUP_ON_PAPER):
    return {o.id for o in named_objects(prompt, objects, spec)}


def test_a_prompt_names_instances_by_kind_and_colour_not_just_the_category():
    assert _ids("glass") == {"glass_cup"}  # a kind word of one instance's name
    assert _ids("the glass".removeprefix("the ")) == {"glass_cup"}
    assert _ids("glass cup") == {"glass_cup"}  # the instance's own name
    assert _ids("light blue glass") == {"glass_cup"}
    assert _ids("red mug") == {"red_mug"} and _ids("red cup") == {"red_mug"}  # colour
    assert _ids("mug") == {"red_mug", "blue_mug"}  # a kind two instances share
    assert _ids("cup") == _ids("coffee cup") == {"glass_cup", "red_mug", "blue_mug"}  # the category
    assert _ids("yellow paper") == {"yellow_paper"} and _ids("red card") == {"red_paper"}
    assert _ids("purple mug") == set() and _ids("flying saucer") == set()


def test_a_wrong_instance_moved_is_a_failure_though_its_category_is_right():
    """"now the glass onto the yellow paper": the blue mug segmented and placed is no success."""
    prompts = ["glass", "yellow paper"]
    named = [named_objects(p, CUPS, CUP_ON_PAPER) for p in prompts]
    glass, blue = BY_ID["glass_cup"], BY_ID["blue_mug"]
    yellow, red_paper = BY_ID["yellow_paper"], BY_ID["red_paper"]
    wrong = judge_placement(prompts, named, [blue, yellow], 0, 1, set(), {("blue_mug", "yellow_paper")})
    assert not wrong.success and "blue mug" in wrong.reason and "glass cup" in wrong.reason
    # the right mask, but the robot moved the blue mug onto the paper
    moved = judge_placement(prompts, named, [glass, yellow], 0, 1, set(), {("blue_mug", "yellow_paper")})
    assert not moved.success and "glass cup is not placed on the yellow paper" in moved.reason
    # the glass cup onto the other paper
    elsewhere = judge_placement(prompts, named, [glass, yellow], 0, 1, set(), {("glass_cup", "red_paper")})
    assert not elsewhere.success
    assert not judge_placement(prompts, named, [glass, red_paper], 0, 1, set(),
                               {("glass_cup", "red_paper")}).success  # the target's mask is wrong too
    already = judge_placement(prompts, named, [glass, yellow], 0, 1, {("glass_cup", "yellow_paper")},
                              {("glass_cup", "yellow_paper")})
    assert not already.success and "already" in already.reason
    assert not judge_placement(prompts, named, [None, yellow], 0, 1, set(), set()).success
    right = judge_placement(prompts, named, [glass, yellow], 0, 1, set(), {("glass_cup", "yellow_paper")})
    assert right.success and right.reason is None
    # a prompt naming the category accepts any cup its mask is
    any_cup = [named_objects(p, CUPS, CUP_ON_PAPER) for p in ("cup", "yellow paper")]
    assert judge_placement(["cup", "yellow paper"], any_cup, [blue, yellow], 0, 1, set(),
                           {("blue_mug", "yellow_paper")}).success


def test_the_mask_is_the_object_holding_most_of_its_pixels():
    seg = np.zeros((8, 8), np.int32)
    seg[:4, :4] = BY_ID["glass_cup"].actor_id
    seg[:4, 4:] = BY_ID["blue_mug"].actor_id
    mask = np.zeros((8, 8), bool)
    mask[:4, 3:] = True  # 4 glass pixels, 16 blue mug pixels
    assert mask_object(mask, seg, CUPS).id == "blue_mug"
    mask[:, :] = False
    mask[5:, :] = True  # background only
    assert mask_object(mask, seg, CUPS) is None


def test_the_own_scene_judge_needs_each_slot_object_named_and_masked():
    spec = load_task("cube_stacking")
    paper = load_instances(spec.instances_path())
    objects = layout_scene_objects(paper, ["dark_red_cube", "lime_cube", "navy_cube"])
    prompts = ["red cube", "green cube", "blue cube"]
    named = [named_objects(p, objects, spec) for p in prompts]
    assert [[o.id for o in n] for n in named] == [["dark_red_cube"], ["lime_cube"], ["navy_cube"]]
    assert judge_own_scene(prompts, named, objects, objects, True).success
    failed = judge_own_scene(prompts, named, objects, objects, False)
    assert not failed.success and "success test" in failed.reason
    swapped = ["blue cube", "green cube", "red cube"]
    verdict = judge_own_scene(swapped, [named_objects(p, objects, spec) for p in swapped],
                              objects[::-1], objects, True)
    assert not verdict.success and "'blue cube' names navy cube" in verdict.reason
    wrong_mask = judge_own_scene(prompts, named, [objects[0], objects[2], objects[2]], objects, True)
    assert not wrong_mask.success and "'green cube' is the navy cube" in wrong_mask.reason


def test_a_stock_task_describes_its_objects_by_the_spec_prompts():
    spec = load_task("stack_cube")
    objects = [SceneObject(s.name, *slot_description(spec, k), k + 1, k) for k, s in enumerate(spec.slots)]
    assert [(o.category, o.color_name) for o in objects] == [("cube", "red"), ("cube", "green")]
    assert _ids("red cube", objects, spec) == {"cube_a"} and _ids("green block", objects, spec) == {"cube_b"}
    assert _ids("cube", objects, spec) == {"cube_a", "cube_b"} and _ids("purple ball", objects, spec) == set()


def test_which_tasks_hold_extra_objects():
    assert all(holds_extra_objects(load_task(t)) for t in ("ball_in_box", "cup_on_paper", "pick_to_bowl"))
    assert not any(holds_extra_objects(load_task(t)) for t in OWN_SCENE_TASKS)
    spec = load_task("cube_stacking")
    objects = [{"instance": i} for i in ("red_cube", "green_cube", "blue_cube", "lime_cube")]
    from langcompo.trial import parse_object

    entries = [parse_object("t", "o", o) for o in objects]
    with pytest.raises(LangcompoError, match="builds only its own objects.*lime_cube") as info:
        trial_layout(spec, load_instances(spec.instances_path()), entries, 0)
    assert "\n" not in str(info.value)
    own = trial_layout(spec, load_instances(spec.instances_path()), (), 4)  # the task's own layout
    assert len(own.slots) == 3 and not own.distractors


def _slot_ids(spec, slot, instances):
    return {i.id for split in ("unseen", "train") for i in slot_pool(spec, slot, instances, split)}


def _candidates(spec, instances):
    """Every object a task's phrases may name: a stock task's slot objects as the spec describes
    them, else every instance each slot may hold, with that slot."""
    if spec.demonstrator == "mplib":
        return [SceneObject(s.name, *slot_description(spec, j), j + 1, j) for j, s in enumerate(spec.slots)]
    objects = {}
    for k, slot in enumerate(spec.slots):
        for instance_id in sorted(_slot_ids(spec, slot, instances)):
            inst = instances[instance_id]
            objects.setdefault(inst.id, SceneObject(inst.id, inst.category, inst.color_name,
                                                    len(objects) + 1, k))
    return list(objects.values())


@pytest.mark.parametrize("task", [t for t in available_tasks() if not (PROMPTS_DIR / f"{t}.yaml").is_file()])
def test_a_task_without_a_written_prompt_set_derives_one_whose_phrases_name_its_slots(task):
    spec = load_task(task)
    instances = load_instances(spec.instances_path())
    ps = load_prompt_set(task)
    assert ps == derive_prompt_set(spec) and ps.source == "derived from the task spec"
    assert ps.defaults == tuple(spec.prompts) and len(ps.alternatives) == len(spec.slots)
    objects = _candidates(spec, instances)
    for k, (slot, alts) in enumerate(zip(spec.slots, ps.alternatives)):
        assert alts, f"{task}: no alternatives for {slot.name}"
        own = {o.id for o in objects if o.slot == k}
        for phrase in (ps.defaults[k], *alts):
            hits = {o.id for o in named_objects(phrase, objects, spec)}
            assert hits and hits <= own, f"{task}: {phrase!r} names {hits}, not the {slot.name} slot's"
    assert (ps.scene == ()) == (not holds_extra_objects(spec))


def test_written_prompt_sets_are_still_read():
    assert load_prompt_set("cup_on_paper").source.endswith("prompts/cup_on_paper.yaml")
    with pytest.raises(TaskError, match="no prompt set"):
        load_prompt_set("cup_on_paper", "/nonexistent/p.yaml")


def test_a_derived_multi_object_trial_names_one_object_per_slot_in_every_step(tmp_path):
    spec = load_task("pick_to_bowl")  # a multi-object task with no trial script written
    assert not (ROOT / "prompts" / "trials" / "pick_to_bowl.yaml").exists()
    script = find_trial_script("pick_to_bowl")
    assert script == derive_trial_script(spec) and len(script.scenes) == 5
    for scene in script.scenes:
        layout = scene_layout(spec, INSTANCES, scene.objects, scene.seed, script.split)
        ids = [p.instance for p in (*layout.slots, *layout.distractors)]
        assert len(ids) >= 4 and all(INSTANCES[i].split == "unseen" for i in ids)
        objects = layout_scene_objects(INSTANCES, ids[: len(layout.slots)], ids[len(layout.slots):])
        for step in scene.steps:
            for slot, prompt in zip(spec.slots, step.prompts):
                hits = named_objects(prompt, objects, spec)
                assert len(hits) == 1 and hits[0].category in slot.categories, (prompt, hits)
    again = load_trial_script(save_trial_script(script, tmp_path / "derived.yaml"))
    assert again.scenes == script.scenes


def test_a_derived_own_scene_trial_is_the_task_layout_of_each_seed(tmp_path):
    spec = load_task("cube_stacking")
    script = find_trial_script("cube_stacking")
    assert [s.seed for s in script.scenes] == [0, 1, 2, 3, 4]
    assert all(s.objects == () and [st.prompts for st in s.steps] == [tuple(spec.prompts)]
               for s in script.scenes)
    path = save_trial_script(script, tmp_path / "cube.yaml")
    assert "objects:" not in path.read_text()  # the seed alone gives the layout
    assert load_trial_script(path).scenes == script.scenes
    assert find_trial_script("ball_in_box").source.endswith("prompts/trials/ball_in_box.yaml")  # written


@pytest.mark.parametrize("target", ["missing.yaml", "no_such_task"])
def test_a_missing_script_that_is_no_task_is_one_line(target):
    with pytest.raises(TaskError, match="no trial script at") as info:
        find_trial_script(target)
    assert "\n" not in str(info.value)
