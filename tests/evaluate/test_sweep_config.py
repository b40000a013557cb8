"""A sweep manifest's training sizes and pools, for every task or per task, and the job settings
they give (a finished job is found again only if its settings are byte for byte the same)."""

import json
from pathlib import Path

import pytest

from langcompo.errors import LangcompoError
from langcompo.evaluate.jobs import Job, SweepConfig, _job_settings, manifest

SWEEPS = Path(__file__).resolve().parents[2] / "tasks" / "sweeps"
PAPER = {"wall_avoidance": (10, 30), "incline_pick_place": (20, 50), "cup_stacking": (20, 50),
         "cube_stacking": (30, 100)}


def _settings_json(job: Job, config: SweepConfig) -> str:
    """The settings as ``job.json`` holds them (key order included)."""
    return json.dumps(_job_settings(job, config), indent=2)


def _load(tmp_path: Path, text: str) -> SweepConfig:
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return SweepConfig.load(path)


def test_the_paper_manifest_runs_each_task_at_its_own_sizes_and_pool():
    config = SweepConfig.load(SWEEPS / "paper_table1.yaml")
    jobs = manifest(config)
    assert len(jobs) == 4 * 3 * 2 * 5 + 3 and len(set(jobs)) == len(jobs)  # + NFMP (Grid): 3 seeds
    for task, sizes in PAPER.items():
        assert config.sizes_for(task) == sizes and config.pool_for(task) == sizes[1]
        grid = {81} if task == "wall_avoidance" else set()  # NFMP's 3^4 grid, on Wall Avoidance only
        assert {j.train_size for j in jobs if j.task == task} == set(sizes) | grid
        settings = _job_settings(next(j for j in jobs if j.task == task), config)
        assert settings["pool"] == sizes[1] and isinstance(settings["pool"], int)


@pytest.mark.parametrize("task", list(PAPER))
def test_a_per_task_manifests_jobs_have_the_single_manifests_settings(tmp_path, task):
    """The jobs run with one manifest per paper task (sizes and pool as plain values) are the jobs
    of ``paper_table1.yaml``: their ``job.json`` is the same text, so they are found finished."""
    low, high = PAPER[task]
    per_task = _load(tmp_path, f"""name: paper_table1_{task}
baseline_passes: 960
tasks: [{task}]
methods: [ours, ours_no_gating, cnn_film, cnn_cnmp, diffusion_policy]
train_sizes: [{low}, {high}]
pool: {high}
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle]
""")
    single = SweepConfig.load(SWEEPS / "paper_table1.yaml")
    jobs = manifest(per_task)
    assert jobs == [j for j in manifest(single) if j.task == task and j.method != "nfmp"]
    for job in jobs:
        assert _settings_json(job, per_task) == _settings_json(job, single)


def test_list_form_manifests_keep_their_job_settings():
    """A manifest with one size list and one pool gives the settings it gave before sizes and pools
    could be per task: the same keys in the same order, the pool an integer, and the same text as
    the equivalent per-task mapping."""
    config = SweepConfig.load(SWEEPS / "ci.yaml")
    job = manifest(config)[-1]
    settings = _job_settings(job, config)
    assert list(settings) == ["job", "episodes", "episode_seed", "heldout", "segmenters", "ours", "data_dir",
                              "pool", "incomplete_k", "warp_strength", "distractors", "baseline",
                              "resolved_config"]
    assert {k: v for k, v in settings.items() if k not in ("ours", "baseline", "resolved_config")} == {
        "job": {"task": "ball_in_box", "method": "diffusion_policy", "train_size": 3, "seed": 0,
                "variant": "distractors"},
        "episodes": 1, "episode_seed": 100, "heldout": 2, "segmenters": ("oracle",), "data_dir": "data",
        "pool": 3, "incomplete_k": 5, "warp_strength": 0.5, "distractors": 2,
    }
    for name in ("ci", "table1", "data_efficiency", "robustness", "table1_relabel8"):
        listed = SweepConfig.load(SWEEPS / f"{name}.yaml")
        data = listed.to_dict()
        mapped = SweepConfig.from_dict({**data, "train_sizes": {t: list(listed.sizes_for(t)) for t in
                                                                 listed.tasks},
                                        "pool": {t: listed.pool_for(t) for t in listed.tasks}})
        assert manifest(mapped) == manifest(listed)
        for job in manifest(listed)[:3]:
            assert _settings_json(job, listed) == _settings_json(job, mapped)


@pytest.mark.parametrize(("body", "message"), [
    ("train_sizes: {wall_avoidance: [10], stack_cube: [5]}\npool: 30",
     r"train_sizes names tasks \['stack_cube'\] the sweep does not run"),
    ("train_sizes: {wall_avoidance: [10]}\npool: 30",
     r"train_sizes names no value for the sweep's tasks \['cup_stacking'\]"),
    ("train_sizes: [10]\npool: {wall_avoidance: 30, cup_stacking: 30, pick_cube: 5}",
     r"pool names tasks \['pick_cube'\] the sweep does not run"),
    ("train_sizes: {wall_avoidance: [10, 30], cup_stacking: [20, 50]}\n"
     "pool: {wall_avoidance: 30, cup_stacking: 40}",
     r"pool of cup_stacking \(40\) must hold the largest training size \(50\)"),
    ("train_sizes: {wall_avoidance: [10], cup_stacking: [20]}\npool: 20\nvariants: [none, temporal_warp]\n"
     "robustness_size: 25", r"pool of wall_avoidance \(20\) must hold the largest training size \(25\)"),
    ("train_sizes: {wall_avoidance: [10], cup_stacking: 20}", "train_sizes must be a list of integers"),
    ("pool: {wall_avoidance: 50, cup_stacking: many}", "pool must be an integer"),
])
def test_per_task_sizes_and_pools_are_checked(tmp_path, body, message):
    with pytest.raises(LangcompoError, match=message) as caught:
        _load(tmp_path, f"name: x\ntasks: [wall_avoidance, cup_stacking]\n{body}\n")
    assert "\n" not in str(caught.value)


def test_a_mapping_round_trips_through_the_reports_json():
    config = SweepConfig.load(SWEEPS / "paper_table1.yaml")
    again = SweepConfig.from_dict(json.loads(json.dumps(config.to_dict())))
    assert again == config and again.sizes_for("cube_stacking") == (30, 100)


def test_the_paper_manifest_needs_the_grid_of_wall_avoidance_only():
    """NFMP runs on Wall Avoidance alone, so the sweep collects (and Ray ships) no other task's grid."""
    config = SweepConfig.load(SWEEPS / "paper_table1.yaml")
    assert config.runs_pool()
    assert [t for t in config.tasks if config.runs_grid(t)] == ["wall_avoidance"]


def test_baseline_passes_raise_the_step_count_of_large_training_sets_only():
    """A baseline job trains at least ``baseline_passes`` passes over its data; a job that
    ``max_steps`` already covers keeps the settings of a sweep without the field, so its finished
    result is found again."""
    plain = SweepConfig(tasks=("cube_stacking",), methods=("cnn_film", "diffusion_policy", "ours"),
                        train_sizes=(10, 100), pool=100)
    passes = SweepConfig(tasks=("cube_stacking",), methods=("cnn_film", "diffusion_policy", "ours"),
                         train_sizes=(10, 100), pool=100, baseline_passes=960)
    for job in manifest(plain):
        before, after = _job_settings(job, plain), _job_settings(job, passes)
        steps = before["resolved_config"].get("max_steps")
        if job.method == "ours" or job.train_size == 10:  # 960 * 10 / 10 = 960 < max_steps
            assert before == after
        else:  # 960 passes over 100 demonstrations in batches of 16: 6000 steps
            assert (steps, after["resolved_config"]["max_steps"]) in ((1500, 6000), (1000, 6000))
            assert {k: v for k, v in after["resolved_config"].items() if k != "max_steps"} == {
                k: v for k, v in before["resolved_config"].items() if k != "max_steps"}
    with pytest.raises(ValueError, match="baseline_passes must be >= 0"):
        SweepConfig(baseline_passes=-1)


@pytest.mark.parametrize("path", sorted(SWEEPS.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_manifest_loads_and_names_real_tasks_and_methods(path, monkeypatch):
    """A shipped manifest that names a task without a spec, or a method without a registry entry,
    would fail only when its sweep starts; every one is loaded here, and its jobs enumerated. The
    example tasks are a user's, found by LANGCOMPO_TASKS_PATH as the manifests that name them say."""
    from langcompo.evaluate.methods import METHODS
    from langcompo.sim.spec import TASKS_PATH_ENV, load_task

    monkeypatch.setenv(TASKS_PATH_ENV, str(SWEEPS.parent / "examples"))

    config = SweepConfig.load(path)
    assert config.name == path.stem
    jobs = manifest(config)
    assert jobs and len(set(jobs)) == len(jobs)
    for task in config.tasks:
        assert load_task(task).name == task
    assert {j.method for j in jobs} <= set(METHODS)


def test_a_task_scanned_in_3d_trains_ours_on_its_scans_and_runs_no_baseline(tmp_path):
    """Ours on a 3-D task resolves the volume config (perception scan, the sweep's overrides and seed
    on top); a baseline would see images where ours sees scans, so the sweep refuses it."""
    from langcompo.evaluate.jobs import _method_config
    from langcompo.pipeline import VolumePipelineConfig

    config = _load(tmp_path, "name: s\ntasks: [pick_cube_3d, pick_cube]\nmethods: [ours]\ntrain_sizes: [20]\n"
                             "seeds: [1]\nours: {motion: {max_steps: 77}}\n")
    volume, image = (_method_config(Job(t, "ours", 20, 1), config) for t in ("pick_cube_3d", "pick_cube"))
    assert isinstance(volume, VolumePipelineConfig) and (volume.perception, volume.seed) == ("scan", 1)
    assert volume.motion.max_steps == image.motion.max_steps == 77 and volume.scene_model.coord_dim == 3
    assert (image.perception, image.segmenter, image.scene_model.coord_dim) == ("segmenter", "oracle", 2)
    refused = _load(tmp_path, "name: s\ntasks: [pick_cube_3d]\nmethods: [ours, cnn_film]\n")
    with pytest.raises(LangcompoError, match=r"pick_cube_3d is scanned in 3-D.*\['cnn_film'\]"):
        manifest(refused)
