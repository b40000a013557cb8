"""The 2-D pipeline's defaults, and partial overrides (``train --config``, a sweep's ``ours:``)."""

import os
import platform
from dataclasses import replace

import pytest
import yaml

from langcompo.config import deep_update
from langcompo.errors import LangcompoError, TaskError
from langcompo.evaluate.jobs import Job, SweepConfig, _method_config
from langcompo.pipeline import PipelineConfig, VolumePipelineConfig, pipeline_config, train
from langcompo.resources import tasks_dir
from langcompo.sim.spec import load_task


def test_task_defaults_are_pinned():
    """The values the README's end-to-end numbers were measured with (BENCHMARKS.md)."""
    c = PipelineConfig()
    assert c.scene_model.image_size == (96, 96)
    assert (c.search.score_stride, c.search.refine_stride) == (3, 3)
    assert (c.search.max_candidates, c.search.relabel_candidates, c.search.relabel_threshold) == (2, 8, 2.0)
    assert c.search.window_margin is None  # the paper's design: unanchored, every pixel scored
    assert VolumePipelineConfig().search.relabel_candidates is None  # 3-D relabeling keeps its L = 2


def test_partial_overrides_keep_the_task_defaults_they_do_not_name():
    data = {"search": {"refine_steps": 60}, "motion": {"model": {"gating": False}}, "seed": 3}
    c = pipeline_config("ball_in_box", data)
    assert c.search.refine_steps == 60 and c.seed == 3 and c.motion.model.gating is False
    assert (c.search.score_stride, c.search.relabel_candidates) == (3, 8)  # the task's, not SearchConfig's
    assert c.motion.model.hidden == PipelineConfig().motion.model.hidden
    assert PipelineConfig.from_dict(data).search.score_stride == 2  # what a plain from_dict would have given
    # not mutated
    assert data == {"search": {"refine_steps": 60}, "motion": {"model": {"gating": False}}, "seed": 3}


def test_search_windows_come_with_anchored_recipes_and_are_refused_without_anchors():
    """The anchored recipes window their objects' search; an unanchored scene model refuses a window (its
    latent could move an object out of it), in the config and in the scene-level search alike."""
    from langcompo.errors import LangcompoError as SceneError
    from langcompo.scene import SceneModelConfig, SearchConfig, build_scene_model
    from langcompo.scene.targets import windowed

    assert pipeline_config("ball_in_box").search.window_margin == 0.5  # the centres recipe
    assert pipeline_config("cube_stacking").search.window_margin is None  # the paper's design
    with pytest.raises(ValueError, match="window_margin windows the objects of an anchored scene model only"):
        unanchor = {"scene_model": {"anchored": False}, "inputs": {"read": {"*": ["latent"]}}}
        pipeline_config("ball_in_box", unanchor)
    unanchored = build_scene_model(SceneModelConfig(image_size=(16, 16)), 2, 2, seed=0)
    with pytest.raises(SceneError, match="need an anchored scene model"):
        windowed(unanchored, SearchConfig(window_margin=0.5))
    assert not windowed(unanchored, SearchConfig())


def test_deep_update_merges_dicts_and_replaces_everything_else():
    base = {"a": {"b": 1, "c": [1, 2]}, "d": 4}
    assert deep_update(base, {"a": {"c": [3]}, "e": None}) == {"a": {"b": 1, "c": [3]}, "d": 4, "e": None}
    assert deep_update(base, {"a": 5}) == {"a": 5, "d": 4}
    assert base == {"a": {"b": 1, "c": [1, 2]}, "d": 4}


def test_a_task_spec_recipe_sets_defaults_that_a_run_overrides(tmp_path):
    """A spec's ``recipe:`` sits between PipelineConfig's defaults and a run's own overrides, for
    ``langcompo train`` and a sweep's jobs alike, and leaves the spec's digest (datasets) alone."""
    data = yaml.safe_load((tasks_dir() / "cup_on_paper.yaml").read_text())
    data.update(name="cop_trained_alike", recipe="paper_all_demos")
    path = tmp_path / "cop_trained_alike.yaml"
    path.write_text(yaml.safe_dump(data))
    spec = load_task(str(path))
    assert replace(spec, recipe="paper").digest == spec.digest
    c = pipeline_config(spec.name, {"motion": {"max_steps": 500}})
    assert (c.motion.val_fraction, c.motion.max_steps) == (0.0, 500)  # the recipe's, then the run's override
    assert c.motion.batch_size == PipelineConfig().motion.batch_size  # fields neither names: defaults
    sweep = SweepConfig(tasks=(spec.name,), methods=("ours",), ours={"motion": {"batch_size": 8}})
    job = _method_config(Job(spec.name, "ours", 10, 0), sweep)
    assert (job.motion.val_fraction, job.motion.batch_size) == (0.0, 8)
    assert pipeline_config("cup_on_paper", {}).motion.val_fraction == PipelineConfig().motion.val_fraction
    # another recipe for one run: the spec's is replaced whole
    centred = pipeline_config("cup_on_paper", {}, recipe="centres")
    assert centred.scene_model.anchored and centred.motion.model.read_from == (8,)
    assert pipeline_config("ball_in_box", {}, recipe="paper") == PipelineConfig()

    data.update(name="cop_typo_recipe", recipe="centers")
    (tmp_path / "typo.yaml").write_text(yaml.safe_dump(data))
    typo = load_task(str(tmp_path / "typo.yaml"))  # the name is the pipeline's to check
    with pytest.raises(TaskError, match=r"task cop_typo_recipe: unknown recipe 'centers' \(the recipes: pap"):
        pipeline_config(typo.name, {})
    with pytest.raises(TaskError, match="recipe 'scan_centres' is for 3-D"):
        pipeline_config("cup_on_paper", {}, recipe="scan_centres")
    with pytest.raises(TaskError, match="recipe 'centres' is for 2-D"):
        pipeline_config("pick_cube_3d", {}, recipe="centres")
    data.pop("recipe")
    data.update(name="cop_old_training", training={"motion": {"val_fraction": 0.0}})
    (tmp_path / "old.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(TaskError, match="training: is not a task field: a task names a recipe"):
        load_task(str(tmp_path / "old.yaml"))


def test_no_task_spec_sets_method_settings():
    """tasks/*.yaml describe the environment: no ``training:`` block (what the motion model reads is
    named in recipes, test_inputs.py)."""
    for path in sorted(tasks_dir().glob("*.yaml")):
        assert not any(line.startswith("training:") for line in path.read_text().splitlines()), path.name


def test_later_fields_stay_out_of_the_json_form_until_used():
    """Configs that do not use a later field (anchored, read_from) keep the JSON form their run
    folders and sweep jobs were keyed by; a used one is written and read back."""
    plain = PipelineConfig().to_dict()
    assert "read_from" not in plain["motion"]["model"] and "anchored" not in plain["scene_model"]
    c = PipelineConfig().with_overrides({"motion": {"model": {"read_from": [8]}},
                                         "scene_model": {"anchored": True}})
    assert c.to_dict()["motion"]["model"]["read_from"] == (8,) and c.to_dict()["scene_model"]["anchored"]
    assert PipelineConfig.from_dict(c.to_dict()) == c
    with pytest.raises(ValueError, match="below the scene model's state size 8"):
        PipelineConfig().with_overrides({"motion": {"model": {"read_from": [8]}}})  # not anchored: z_i only


def test_stock_tasks_read_their_anchors_and_pick_cube_its_mask_features_too():
    """The stock tasks' defaults chosen on validation scenes (BENCHMARKS.md, "Stock tasks")."""
    stack = pipeline_config("stack_cube", {})
    assert stack.scene_model.anchored and stack.motion.model.read_from == (8,)
    assert not stack.scene_model.anchor_extent
    pick = pipeline_config("pick_cube", {})
    assert pick.scene_model.anchor_extent and pick.motion.model.read_from == (8,)
    assert pick.scene_model.anchor_shape and pick.scene_model.state_dim == 15  # z 8, a 2, e 1, shape 4
    assert pick.motion.input_noise == 0.5 and pick.motion.noise_from == (11,)  # on the shape moments
    assert pick.motion.members == 2 and stack.motion.members == 1  # PickCube averages two motion models
    with pytest.raises(ValueError, match="not consecutive numbers of the state"):
        pipeline_config("pick_cube", {"inputs": {"read": {"*": ["centre", "shape"]}}})
    sphere = pipeline_config("place_sphere", {})
    assert sphere.scene_model.anchored and sphere.motion.model.read_from == (8,)
    bowl = pipeline_config("pick_to_bowl", {})
    assert bowl.scene_model.anchored and bowl.motion.model.read_from == (8,)
    assert bowl.motion.val_fraction == 0.0
    assert bowl.scene_model.anchor_extent and bowl.scene_model.anchor_shape  # grasp height by category
    assert bowl.motion.input_noise == 0.5 and bowl.motion.noise_from == (11,)
    assert bowl.motion.model.read_to == (15, 10)  # the bowl by its box centre alone
    ball = pipeline_config("ball_in_box", {})
    assert ball.scene_model.anchored and ball.motion.model.read_from == (8,)
    assert not pipeline_config("cup_on_paper", {}).scene_model.anchored


def test_relabeling_is_skipped_only_where_no_slot_reads_its_latent():
    """``pipeline.train.reads_latents``: the anchored specs read from d_z = 8 on every slot (their
    relabeling is the trained states); the paper's reading, or one slot read from 0, reads latents."""
    from langcompo.pipeline.train import reads_latents

    for task in ("pick_cube", "stack_cube", "place_sphere", "pick_to_bowl", "ball_in_box"):
        assert not reads_latents(pipeline_config(task, {}), 2)
    assert reads_latents(pipeline_config("cup_on_paper", {}), 2)
    reads = {"cube": ["centre"], "goal": ["latent", "centre"]}
    pick = pipeline_config("pick_cube", {"inputs": {"read": reads}})
    assert pick.motion.model.read_from == (8, 0) and reads_latents(pick, 2)
    assert reads_latents(pipeline_config("pick_cube", {"inputs": {"read": {"*": ["latent"]}}}), 2)


@pytest.mark.parametrize("option", [{"model": {"read_from": [8, 8, 8]}}, {"noise_from": [8, 8, 8]}])
def test_training_refuses_a_read_from_of_another_slot_count_before_it_writes(tmp_path, option):
    config = pipeline_config("pick_cube", {}).with_overrides({"motion": option})  # numbers set by hand
    name = "read_from" if "model" in option else "noise_from"
    with pytest.raises(LangcompoError, match=rf"{name} needs 1 or 2 entries .*pick_cube has 2 slots"):
        train("pick_cube", tmp_path / "none.h5", tmp_path / "run", config)
    assert not (tmp_path / "run").exists()


def test_noise_from_must_fall_inside_the_states():
    with pytest.raises(ValueError, match=r"motion.noise_from must be below the scene model's state size 8"):
        PipelineConfig().with_overrides({"motion": {"input_noise": 0.5, "noise_from": [8]}})


def test_the_representation_alone_tells_2d_from_3d_and_refuses_what_does_not_apply(tmp_path):
    """A 3-D task's config is a VolumePipelineConfig; a 2-D field given to it (the CLI's --perception or
    --segmenter, a config file's key) is a one-line error rather than dropped, and so is a 2-D
    config handed to its training."""
    from langcompo import checks
    from langcompo.pipeline import IMAGE, VOLUME, representation_for

    assert representation_for(load_task("box_in_drawer")) is VOLUME
    assert representation_for(load_task("ball_in_box")) is IMAGE
    assert isinstance(pipeline_config("box_in_drawer", {"seed": 2}), VolumePipelineConfig)
    assert (VOLUME.compares_with_baselines, IMAGE.compares_with_baselines) == (False, True)
    with pytest.raises(ValueError, match="perception is scan"):
        pipeline_config("box_in_drawer", {"perception": "segmenter"})
    with pytest.raises(ValueError, match="unknown config keys"):
        pipeline_config("box_in_drawer", {"sarch": {}})
    data = tmp_path / "d.h5"
    data.write_bytes(b"")
    for perception, segmenter in (("rgb", None), (None, "oracle")):
        with pytest.raises(LangcompoError, match="a 3-D run"):
            checks.train_config("box_in_drawer", data, None, perception, segmenter, 0)
    with pytest.raises(LangcompoError, match="trains with a VolumePipelineConfig, got a PipelineConfig"):
        train("box_in_drawer", tmp_path / "none.h5", tmp_path / "run", PipelineConfig())
    assert not (tmp_path / "run").exists()


def test_a_config_files_segmenter_is_kept_where_the_options_name_none(tmp_path):
    """``train --config`` with ``segmenter: oracle`` and no ``--segmenter``: the file's, not the CLI's
    default, which used to override it."""
    from langcompo import checks

    data, config = tmp_path / "d.h5", tmp_path / "c.json"
    data.write_bytes(b"")
    config.write_text('{"segmenter": "oracle", "perception": "rgb"}')
    built = checks.train_config("ball_in_box", data, config, None, None, 1)
    assert (built.segmenter, built.perception, built.seed) == ("oracle", "rgb", 1)
    built = checks.train_config("ball_in_box", data, config, "segmenter", "embedded", 1)
    assert (built.segmenter, built.perception) == ("embedded", "segmenter")  # the options win
    assert checks.train_config("ball_in_box", data, None, None, None, 0) == pipeline_config("ball_in_box", {})


def test_inference_threads_follow_the_environment_and_refuse_nonsense(monkeypatch):
    from langcompo.pipeline.config import AUTO_THREADS, THREADS_ENV, inference_threads, torch_threads

    monkeypatch.setenv(THREADS_ENV, "3")
    assert inference_threads() == 3
    monkeypatch.setenv(THREADS_ENV, "auto")
    monkeypatch.setattr("os.getloadavg", lambda: (0.0, 0.0, 0.0))
    assert inference_threads() == min(AUTO_THREADS, len(os.sched_getaffinity(0)))
    assert inference_threads(training=True) == 1  # training's weights do not depend on the load
    monkeypatch.setattr("os.getloadavg", lambda: (50.0, 50.0, 50.0))
    assert inference_threads() == 1  # a loaded machine: one thread
    for bad in ("0", "two", "-1", "1.5"):
        monkeypatch.setenv(THREADS_ENV, bad)
        with pytest.raises(LangcompoError, match=THREADS_ENV):
            inference_threads()
    import torch

    before = torch.get_num_threads()
    monkeypatch.setenv(THREADS_ENV, "1")
    with torch_threads():
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == before


def test_freed_memory_is_kept_under_glibc():
    from langcompo.allocator import keep_freed_memory

    assert keep_freed_memory() is (platform.libc_ver()[0] == "glibc")


@pytest.mark.parametrize("sweep", ["data_efficiency", "robustness"])
def test_the_paper_design_sweeps_pin_it_against_ball_in_box_spec_defaults(sweep):
    """Fig. 7's and the robustness study's ours is the paper's design (unanchored, reading the latents,
    relabeling at L = 2, every pixel scored), which ball_in_box's spec defaults are not: the sweeps pin
    it."""
    from pathlib import Path

    from langcompo.evaluate.jobs import _job_settings, manifest

    config = SweepConfig.load(Path(f"tasks/sweeps/{sweep}.yaml"))
    job = next(j for j in manifest(config) if j.method == "ours")
    resolved = _job_settings(job, config)["resolved_config"]
    paper = PipelineConfig(segmenter="oracle").to_dict()
    for key in ("relabel_candidates", "relabel_threshold"):
        paper["search"].pop(key)
    assert resolved == paper
    from langcompo.pipeline.representation import task_config

    assert task_config(load_task("ball_in_box")).scene_model.anchored  # what the pin overrides
