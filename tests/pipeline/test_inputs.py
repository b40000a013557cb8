"""What the motion model reads, by name: the state layout, the spans the names resolve to, the
refusals, and finished sweep jobs written with per-slot spans."""

from pathlib import Path

import pytest

from langcompo.errors import TaskError
from langcompo.evaluate.jobs import _same_job
from langcompo.pipeline import pipeline_config
from langcompo.pipeline.inputs import MotionInputs, resolve_inputs
from langcompo.pipeline.recipes import RECIPES, Recipe
from langcompo.scene.config import SceneModelConfig

ROOT = Path(__file__).resolve().parents[2]


def test_state_parts_follow_the_scene_models_anchors():
    assert SceneModelConfig().state_parts() == {"latent": list(range(8))}
    anchored = SceneModelConfig(anchored=True).state_parts()
    assert anchored == {"latent": list(range(8)), "centre": [8, 9]}
    full = SceneModelConfig(anchored=True, anchor_extent=True, anchor_shape=True).state_parts()
    assert full["extent"] == [10] and full["shape"] == [11, 12, 13, 14]
    two = SceneModelConfig(anchored=True, anchor_extent=True, num_views=2).state_parts()
    assert two["centre"] == [8, 9, 10, 11] and two["extent"] == [12, 13]  # centres first, then features


def test_names_resolve_to_the_spans_the_motion_model_reads():
    full = SceneModelConfig(anchored=True, anchor_extent=True, anchor_shape=True)
    slots = ["object", "bowl"]
    assert resolve_inputs(MotionInputs(), full, slots) == {"read_from": (), "read_to": (), "noise_from": ()}
    bowl = MotionInputs(read={"object": ["centre", "extent", "shape"], "bowl": ["centre"]},
                        noise={"*": ["shape"]})
    assert resolve_inputs(bowl, full, slots) == {"read_from": (8,), "read_to": (15, 10), "noise_from": (11,)}
    latent = MotionInputs(read={"*": ["latent"]}, noise={"bowl": ["extent", "shape"]})
    assert resolve_inputs(latent, full, slots) == {"read_from": (), "read_to": (8,), "noise_from": (15, 10)}


@pytest.mark.parametrize("inputs,message", [
    (MotionInputs(read={"*": ["latent", "shape"]}), "not consecutive"),
    (MotionInputs(noise={"*": ["centre"]}), "last parts of a state"),
    (MotionInputs(read={"ball": ["centre"]}), "inputs name slot 'ball'"),
    (MotionInputs(read={"*": ["extent"]}), "do not hold"),
])
def test_what_cannot_be_read_is_one_line(inputs, message):
    with pytest.raises(ValueError, match=message):
        resolve_inputs(inputs, SceneModelConfig(anchored=True, anchor_shape=True), ["object", "bowl"])


def test_unknown_parts_and_empty_reads_are_refused():
    with pytest.raises(ValueError, match=r"unknown state part 'anchor' \(the parts: latent, centre"):
        MotionInputs(read={"*": ["anchor"]})
    with pytest.raises(ValueError, match="names no part"):
        MotionInputs(read={"*": []})
    with pytest.raises(TypeError, match="read"):
        MotionInputs(read=["centre"])


def test_numbers_by_hand_are_refused_in_every_layer(monkeypatch):
    with pytest.raises(ValueError, match=r"motion.model.read_from is derived from inputs"):
        pipeline_config("ball_in_box", {"motion": {"model": {"read_from": [8]}}})
    with pytest.raises(ValueError, match=r"motion.noise_from is derived from inputs"):
        pipeline_config("ball_in_box", {"motion": {"noise_from": [8]}})
    bad = Recipe("numbers", "spans by hand", layer={"motion": {"model": {"read_from": [8]}}})
    monkeypatch.setitem(RECIPES, "numbers", bad)
    with pytest.raises(TaskError, match=r"ball_in_box: recipe numbers: .*read_from is derived"):
        pipeline_config("ball_in_box", {}, recipe="numbers")


def test_entries_by_role_sit_between_a_slots_own_and_every_slots():
    """pick_moments reads the picked object's moments and the place's centre by role: pick_to_bowl's
    object and bowl alike as by their names."""
    full = SceneModelConfig(anchored=True, anchor_extent=True, anchor_shape=True)
    by_role = MotionInputs(read={"pick": ["centre", "extent", "shape"], "place": ["centre"]})
    by_name = MotionInputs(read={"object": ["centre", "extent", "shape"], "bowl": ["centre"]})
    slots, roles = ["object", "bowl"], ["pick", "place"]
    assert resolve_inputs(by_role, full, slots, roles) == resolve_inputs(by_name, full, slots)
    own = MotionInputs(read={"bowl": ["latent"], "place": ["centre"], "*": ["centre", "extent"]})
    resolved = resolve_inputs(own, full, slots, roles)
    assert resolved["read_from"] == (8, 0) and resolved["read_to"] == (11, 8)


def test_no_task_spec_or_sweep_names_a_number():
    for path in (ROOT / "tasks").rglob("*.yaml"):
        text = path.read_text()
        assert not any(key in text for key in ("read_from", "read_to", "noise_from")), path


def test_a_layers_read_and_noise_replace_the_specs_whole():
    """table1_anchored.yaml's ``noise: {}`` takes pick_to_bowl's noise on the shape moments away, and its
    ``read`` replaces the spec's per-slot one."""
    spec = pipeline_config("pick_to_bowl", {})
    assert spec.motion.noise_from == (11,) and spec.motion.model.read_to == (15, 10)
    pinned = pipeline_config("pick_to_bowl", {"inputs": {"read": {"*": ["centre", "extent", "shape"]},
                                                         "noise": {}}, "motion": {"input_noise": 0.0}})
    assert pinned.motion.noise_from == () and pinned.motion.model.read_to == ()


def test_finished_jobs_with_per_slot_spans_are_the_same_jobs():
    """pick_cube's jobs were written with read_from [8, 8] and noise_from [11, 11]; named inputs resolve
    to [8] and [11], which the motion model reads alike."""
    def job(read_from, noise_from):
        return {"job": {"task": "pick_cube"}, "ours": {"x": 1}, "resolved_config": {
            "seed": 0, "motion": {"noise_from": noise_from,
                                  "model": {"read_from": read_from, "hidden": 128}}}}

    assert _same_job(job([8, 8], [11, 11]), job([8], [11]))
    assert not _same_job(job([8, 0], [11, 11]), job([8], [11]))
    assert not _same_job(job([8, 8], [11, 11]), job([8], [12]))
