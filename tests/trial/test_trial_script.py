"""Trial scripts, multi-object layouts and prompt sets: no simulator needed."""

from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

from langcompo.errors import TaskError
from langcompo.pipeline import oracle_resolver
from langcompo.sim.objects import load_instances
from langcompo.sim.spec import load_task
from langcompo.trial import (
    ObjectEntry,
    SceneDrawConfig,
    StepResult,
    half_extent,
    layout_objects,
    load_prompt_set,
    load_trial_script,
    named_objects,
    parse_trial_script,
    save_trial_script,
    scene_layout,
    step_seed,
    step_summary,
)
from langcompo.trial.objects import layout_scene_objects

ROOT = Path(__file__).resolve().parents[2]
INSTANCES = load_instances()


def _fake_env(layout, task: str = "ball_in_box"):
    """Just enough of an env for oracle_resolver: objects() as (instance, actor with an id), the
    spec and the slot actors."""
    objs = [(INSTANCES[p.instance],
             SimpleNamespace(per_scene_id=[k + 1])) for k, p in enumerate((*layout.slots,
                                                                           *layout.distractors))]
    slots = [a for _, a in objs[: len(layout.slots)]]
    return SimpleNamespace(unwrapped=SimpleNamespace(objects=lambda: objs, task_spec=load_task(task),
                                                     slot_actors=slots))


def _no_overlap(layout) -> bool:
    placed = [(INSTANCES[p.instance], (p.x, p.y)) for p in (*layout.slots, *layout.distractors)]
    for i, (a, pa) in enumerate(placed):
        for b, pb in placed[:i]:
            (ax, ay), (bx, by) = half_extent(a), half_extent(b)
            if abs(pa[0] - pb[0]) < ax + bx and abs(pa[1] - pb[1]) < ay + by:
                return False
    return True


@pytest.mark.parametrize("task", ["ball_in_box", "cup_on_paper"])
def test_shipped_trial_scripts_are_5_scenes_of_3_unambiguous_steps_on_unseen_objects(task):
    script = load_trial_script(ROOT / "prompts" / "trials" / f"{task}.yaml")
    spec = load_task(task)
    assert script.task == task and len(script.scenes) == 5
    assert all(len(s.steps) == 3 for s in script.scenes)
    for scene in script.scenes:
        layout = scene_layout(spec, INSTANCES, scene.objects, scene.seed, script.split)
        ids = [p.instance for p in (*layout.slots, *layout.distractors)]
        assert all(INSTANCES[i].split == "unseen" for i in ids)
        categories = [INSTANCES[i].category for i in ids]
        assert max(categories.count(c) for c in set(categories)) >= 3
        assert _no_overlap(layout)
        resolve = oracle_resolver(_fake_env(layout, task))
        objects = layout_scene_objects(INSTANCES, ids[: len(layout.slots)], ids[len(layout.slots):])
        by_id = {k + 1: INSTANCES[i] for k, i in enumerate(ids)}
        targets = []
        for step in scene.steps:
            for slot, prompt in zip(spec.slots, step.prompts):
                hits = list(resolve(prompt))
                assert len(hits) == 1, f"{prompt!r} names {len(hits)} objects in scene {scene}"
                assert by_id[hits[0]].category in slot.categories, prompt
                # the step judge's reading of the prompt: the same one instance
                named = named_objects(prompt, objects, spec)
                assert [o.actor_id for o in named] == hits, prompt
            targets.append(resolve(step.prompts[1])[0])
        assert len(set(targets)) == 3  # every step has a free target


def test_layout_is_deterministic_per_seed_and_assigns_slots_in_order():
    spec = load_task("ball_in_box")
    objects = [ObjectEntry(category="ball", count=3), ObjectEntry(instance="green_box", x=-0.05, y=0.12),
               ObjectEntry(category="box", count=1)]
    a = scene_layout(spec, INSTANCES, objects, 3)
    assert a == scene_layout(spec, INSTANCES, objects, 3)
    assert a != scene_layout(spec, INSTANCES, objects, 4)
    assert len(a.slots) == 2 and len(a.distractors) == 3
    assert INSTANCES[a.slots[0].instance].category == "ball"
    # first box listed, position kept
    assert (a.slots[1].instance, a.slots[1].x, a.slots[1].y) == ("green_box", -0.05, 0.12)
    ids = [p.instance for p in (*a.slots, *a.distractors)]
    assert len(set(ids)) == 5 and "green_box" in ids and all(INSTANCES[i].split == "unseen" for i in ids)
    assert _no_overlap(a)
    margin = SceneDrawConfig().margin
    for p in (*a.slots, *a.distractors):
        slot = spec.slots[0] if INSTANCES[p.instance].category == "ball" else spec.slots[1]
        assert slot.x[0] - margin <= p.x <= slot.x[1] + margin
        assert slot.y[0] - margin <= p.y <= slot.y[1] + margin
    # the explicit object list of a layout rebuilds the same layout, whatever the seed
    assert scene_layout(spec, INSTANCES, layout_objects(a), 99) == a


def test_layout_errors_are_one_line():
    spec = load_task("ball_in_box")
    with pytest.raises(TaskError, match="needs 5 unseen instances of 'ball'"):
        scene_layout(spec, INSTANCES,
                     [ObjectEntry(category="ball", count=5), ObjectEntry(instance="blue_box")], 0)
    with pytest.raises(TaskError, match="no object for slot 'box'"):
        scene_layout(spec, INSTANCES, [ObjectEntry(instance="red_ball")], 0)
    with pytest.raises(TaskError, match="overlaps"):
        scene_layout(spec, INSTANCES,
                     [ObjectEntry("red_ball", x=0.0, y=-0.1), ObjectEntry("blue_ball", x=0.01, y=-0.1),
                      ObjectEntry("blue_box")], 0)
    with pytest.raises(TaskError, match="twice"):
        scene_layout(spec, INSTANCES,
                     [ObjectEntry("red_ball"), ObjectEntry("red_ball"), ObjectEntry("blue_box")], 0)
    with pytest.raises(TaskError, match="no room"):
        scene_layout(spec, INSTANCES, [ObjectEntry("red_ball"), ObjectEntry(category="box", count=3)], 0,
                     config=SceneDrawConfig(margin=0.0, restarts=3))


@pytest.mark.parametrize(
    "data, message",
    [
        ({"scenes": []}, "missing 'task'"),
        ({"task": "ball_in_box", "scenes": []}, "non-empty list"),
        ({"task": "ball_in_box", "scenes": [{"objects": [{"instance": "red_ball"}], "steps": [["ball"]]}]},
         "needs 2 prompts"),
        ({"task": "ball_in_box",
          "scenes": [{"objects": [{"instance": "red_ball", "category": "ball"}], "steps": [["a", "b"]]}]},
          "either 'instance' or 'category'"),
        ({"task": "ball_in_box",
          "scenes": [{"objects": [{"instance": "red_ball", "x": 0.1}], "steps": [["a", "b"]]}]},
          "both x and y"),
        ({"task": "ball_in_box",
          "scenes": [{"objects": [{"category": "ball", "count": 0}], "steps": [["a", "b"]]}]},
          "positive integer"),
        ({"task": "ball_in_box", "colour": "red", "scenes": []}, "unknown keys"),
        ({"task": "nope", "scenes": []}, "unknown task"),
    ],
)
def test_bad_scripts_name_the_problem(data, message):
    with pytest.raises(TaskError, match=message) as info:
        parse_trial_script(data, "t.yaml")
    assert "\n" not in str(info.value)


def test_save_then_load_round_trips(tmp_path):
    data = {
        "task": "ball_in_box", "model": "runs/x", "segmenter": "oracle", "seed": 4,
        "scenes": [{"seed": 9,
                    "objects": [{"instance": "red_ball", "x": -0.0123456789, "y": -0.1},
                                {"category": "box", "count": 2}],
                    "steps": [["red ball", "blue box"],
                              {"prompts": ["red ball", "green box"], "segmenter": "embedded"}]}],
    }
    script = parse_trial_script(data)
    path = save_trial_script(script, tmp_path / "s.yaml")
    again = load_trial_script(path)
    assert again.scenes == script.scenes and (again.task, again.model, again.segmenter,
                                              again.seed) == ("ball_in_box", "runs/x", "oracle", 4)
    assert again.scenes[0].objects[0].x == -0.0123456789  # positions survive YAML exactly
    assert again.scenes[0].steps[1].segmenter == "embedded" and again.scenes[0].steps[0].segmenter is None
    assert path.read_text().startswith("# A langcompo trial script")
    unseeded = [{k: v for k, v in data["scenes"][0].items() if k != "seed"}]
    assert parse_trial_script({**data, "scenes": unseeded}).scenes[0].seed == 4


def test_step_seeds_differ_per_scene_and_step():
    seeds = {step_seed(s, k) for s in range(5) for k in range(1, 4)}
    assert len(seeds) == 15 and step_seed(2, 1) == step_seed(2, 1)


def test_step_summary_counts_per_step_index():
    def row(scene, step, success, found=True):
        return StepResult(scene, step, ["a", "b"], "oracle", 0, [found, True], success, 1.0)

    summary = step_summary([row(1, 1, True), row(1, 2, False, found=False), row(2, 1, False),
                            row(2, 2, True)])
    assert [(s["step"], s["successes"], s["trials"]) for s in summary["per_step"]] == [(1, 1, 2), (2, 1, 2)]
    assert (summary["successes"], summary["steps"], summary["not_found"],
            summary["success_rate"]) == (2, 4, 1, 0.5)


@pytest.mark.parametrize("task", ["ball_in_box", "cup_on_paper", "pick_to_bowl"])
def test_prompt_sets_match_the_task_and_every_phrase_names_an_object_of_its_slot(task):
    from langcompo.segment.vocabulary import load_vocabulary

    spec = load_task(task)
    ps = load_prompt_set(task)
    vocab = load_vocabulary()
    names = {i.id.replace("_", " "): i for i in INSTANCES.instances.values()}
    assert ps.defaults == tuple(spec.prompts)
    assert len(ps.alternatives) == len(spec.slots) and all(len(a) >= 4 for a in ps.alternatives)
    for slot, default, alts in zip(spec.slots, ps.defaults, ps.alternatives):
        for phrase in (default, *alts):
            parsed = vocab.parse(phrase)
            category = names[phrase].category if phrase in names else (parsed.category if parsed else None)
            assert category in slot.categories, f"{task}: {phrase!r} does not name a {slot.name}"
    layout = scene_layout(spec, INSTANCES, ps.scene, 0)
    assert len(layout.slots) + len(layout.distractors) >= 4 and _no_overlap(layout)
    assert yaml.safe_load((ROOT / "prompts" / f"{task}.yaml").read_text())["task"] == task


def test_a_step_may_be_a_plain_english_instruction():
    script = parse_trial_script({"task": "ball_in_box", "scenes": [{
        "objects": [{"instance": "red_ball"}, {"instance": "blue_box"}],
        "steps": ["put the red ball in the blue box",
                  {"instruction": "drop the red ball into the blue box", "segmenter": "oracle"}]}]}, "t.yaml")
    first, second = script.scenes[0].steps
    assert first.prompts == ("red ball", "blue box")
    assert second.prompts == ("red ball", "blue box") and second.segmenter == "oracle"
    with pytest.raises(TaskError, match="t.yaml: scene 1 step 1.*understood") as info:
        parse_trial_script({"task": "ball_in_box", "scenes": [{
            "objects": [{"instance": "red_ball"}, {"instance": "blue_box"}], "steps": ["please do it now"]}]},
            "t.yaml")
    assert "\n" not in str(info.value)


def test_the_oracle_resolves_a_slot_prompt_the_vocabulary_does_not_know():
    """A slot's own spec prompt that is no vocabulary prompt (wall_avoidance's slots, renamed to
    words no vocabulary holds) names that slot's object, anything else unknown names nothing."""
    from dataclasses import replace

    walls = load_task("wall_avoidance")
    spec = replace(walls, slots=tuple(replace(s, prompt=f"zork {k}") for k, s in enumerate(walls.slots)))
    objs = [(SimpleNamespace(id=f"obj_{k}", category="wall", color_name="grey"),
             SimpleNamespace(per_scene_id=[k + 1])) for k in range(len(spec.slots))]
    env = SimpleNamespace(unwrapped=SimpleNamespace(objects=lambda: objs, task_spec=spec,
                                                    slot_actors=[a for _, a in objs]))
    resolve = oracle_resolver(env)
    assert [resolve(s.prompt) for s in spec.slots] == [[k + 1] for k in range(len(spec.slots))]
    assert resolve("flying saucer") == []
