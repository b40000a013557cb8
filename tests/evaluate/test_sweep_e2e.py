"""The evaluation end to end at CI size: collect, train every method, MED, execute, report.

A tiny version of ``tasks/sweeps/table1.yaml`` (``tasks/sweeps/ci.yaml``): ball_in_box, 3 training
demonstrations, 2 unseen held-out demonstrations, 1 executed scene per job, every method (DINO-FiLM
on a tiny random DINOv2 saved locally), plus the distractor test. Such models rarely succeed: the
test asserts what does not depend on a good model.
"""

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from langcompo.errors import LangcompoError
from langcompo.evaluate.jobs import (
    Job,
    SweepConfig,
    _job_settings,
    _same_job,
    _same_settings,
    manifest,
    read_json_roundtrip,
    run_job,
)
from langcompo.evaluate.sweep import run_sweep


def test_every_method_is_trained_measured_and_executed(sweep):
    config, _, report = sweep
    data = json.loads((report / "results.json").read_text())
    assert data["missing"] == []
    jobs = {(j["job"]["method"], j["job"]["variant"]): j for j in data["jobs"]}
    assert {m for m, _ in jobs} == {"ours", "ours_no_gating", "cnn_film", "cnn_cnmp", "diffusion_policy",
                                    "dino_film"}
    for (method, variant), job in jobs.items():
        segmenters = ["oracle"] if method.startswith("ours") else ["rgb"]
        if variant == "distractors":
            assert job["med_cm"] == {}  # the held-out demonstrations hold no distractors
        else:
            assert list(job["med_cm"]) == segmenters
            med = job["med_cm"][segmenters[0]]
            assert len(med["per_demo"]) == config.heldout and min(med["per_demo"]) > 0
            assert med["mean"] == pytest.approx(np.mean(med["per_demo"])) and med["n"] == config.heldout
        success = job["success"][segmenters[0]]
        episodes = success["episodes"]
        assert [e["seed"] for e in episodes] == list(range(config.episode_seed,
                                                           config.episode_seed + config.episodes))
        # every episode was executed (the slot prompts always resolve) and the rate is their mean
        assert all("not_found" not in e and e["seconds"] > 0 for e in episodes)
        assert success["rate"] == pytest.approx(np.mean([e["success"] for e in episodes]))
    text = (report / "report.md").read_text()
    for label in ("Ours (oracle)", "Ours w/o gating (oracle)", "CNN-FiLM", "CNN-CNMP", "Diffusion Policy",
                  "DINO-FiLM"):
        assert f"| {label} |" in text
    assert "robustness at 3 demonstrations" in text
    assert (report / "ball_in_box_data_efficiency.png").stat().st_size > 5000


def test_no_gating_reuses_the_scene_model_and_distractor_jobs_reuse_models(sweep):
    _, root, _ = sweep
    ours = root / "jobs" / "ball_in_box/ours/none/n3_s0/model"
    plain = root / "jobs" / "ball_in_box/ours_no_gating/none/n3_s0/model"
    weights = "scene/weights.safetensors"
    assert (ours / weights).read_bytes() == (plain / weights).read_bytes()
    assert json.loads((plain / "run.json").read_text())["config"]["motion"]["model"]["gating"] is False
    assert not (root / "jobs" / "ball_in_box/cnn_film/distractors/n3_s0/model").exists()


def test_a_finished_sweep_is_not_run_again_and_changed_settings_are_refused(sweep):
    config, root, _ = sweep
    stamps = {p: p.stat().st_mtime_ns for p in root.glob("jobs/**/result.json")}
    run_sweep(config, root)
    assert {p: p.stat().st_mtime_ns for p in root.glob("jobs/**/result.json")} == stamps
    with pytest.raises(LangcompoError, match="other settings"):
        run_job(Job("ball_in_box", "cnn_film", 3, 0), replace(config, episodes=config.episodes + 1), root)


def test_another_sweep_adopts_finished_jobs_by_hard_link(sweep, tmp_path):
    config, root, _ = sweep
    sources = {p: p.read_bytes() for p in root.glob("jobs/**/*.json")}
    other = replace(config, name="reuser", reuse=(str(root),))
    report = run_sweep(other, tmp_path / "reuser")
    data = json.loads((report / "results.json").read_text())
    assert data["missing"] == [] and all(j["adopted_from"].startswith(str(root)) for j in data["jobs"])
    weights = "jobs/ball_in_box/ours/none/n3_s0/model/scene/weights.safetensors"
    # linked, not retrained
    assert (tmp_path / "reuser" / weights).stat().st_ino == (root / weights).stat().st_ino
    assert {p: p.read_bytes() for p in root.glob("jobs/**/*.json")} == sources  # the source is untouched


def test_adoption_needs_equal_settings_and_covers_fewer_segmenters():
    base = {"job": {"task": "t"}, "episodes": 20, "segmenters": ["oracle", "embedded"]}
    assert _same_settings(base, {**base, "segmenters": ["oracle"]})
    assert not _same_settings({**base, "segmenters": ["oracle"]}, base)
    assert not _same_settings(base, {**base, "episodes": 21})


def test_pinning_an_older_default_keeps_the_finished_jobs():
    """Table I pins relabeling at L = 2 (``ours: search: relabel_candidates: null``): the resolved
    config is the one its jobs were measured with, so they are the same jobs; the default is not."""
    table1 = SweepConfig.load(Path("tasks/sweeps/table1.yaml"))
    job = next(j for j in manifest(table1) if j.method == "ours")
    pinned = read_json_roundtrip(_job_settings(job, table1))
    assert "relabel_candidates" not in pinned["resolved_config"]["search"]  # L = 2, as before the default
    unpinned = read_json_roundtrip(_job_settings(job,
                                                 SweepConfig.from_dict({**table1.to_dict(), "ours": {}})))
    assert unpinned["resolved_config"]["search"]["relabel_candidates"] == 8
    assert _same_job({**pinned, "ours": {}}, pinned)  # the override as written is not the job
    assert not _same_job(unpinned, pinned)


def test_a_baseline_override_keeps_the_defaults_it_does_not_name():
    """A partial ``baselines:`` entry changes what it names only: CNN-FiLM's motion head stays ungated."""
    config = SweepConfig.from_dict({"name": "t", "tasks": ["ball_in_box"], "methods": ["cnn_film"],
                                    "baselines": {"cnn_film": {"motion": {"hidden": 32}}}})
    resolved = _job_settings(manifest(config)[0], config)["resolved_config"]
    assert resolved["motion"]["hidden"] == 32 and resolved["motion"]["gating"] is False


def test_bad_backend_and_unknown_task_are_one_line_errors(sweep):
    config, root, _ = sweep
    with pytest.raises(LangcompoError, match="unknown backend"):
        run_sweep(config, root, backend="slurm")
    with pytest.raises(LangcompoError, match="not in the sweep"):
        run_sweep(config, root, tasks=("stack_cube",))
    with pytest.raises(LangcompoError, match=r"methods \['nfmp'\] are not in the sweep ci"):
        run_sweep(config, root, methods=("nfmp",))
    with pytest.raises(LangcompoError, match=r"seeds \[5\] are not in the sweep ci \(0\)"):
        run_sweep(config, root, seeds=(5,))


def test_a_sweep_invocation_runs_only_the_methods_and_seeds_it_names(sweep, tmp_path):
    """``--method`` / ``--seed``: one job of a sweep run again on its own, in a fresh folder; the
    report still lists the manifest's other jobs as missing."""
    config, _, _ = sweep
    run_sweep(config, tmp_path, methods=("cnn_film",), seeds=(0,))
    done = sorted(p.parent.relative_to(tmp_path / "jobs").as_posix()
                  for p in (tmp_path / "jobs").rglob("result.json"))
    assert done == sorted(j.key for j in manifest(config) if j.method == "cnn_film" and j.seed == 0)
    missing = json.loads((tmp_path / "report" / "results.json").read_text())["missing"]
    assert len(missing) == len(manifest(config)) - len(done)


def test_the_ray_backend_without_ray_says_how_to_get_it(sweep, monkeypatch):
    config, root, _ = sweep
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(LangcompoError, match="needs Ray: pip install"):
        run_sweep(config, root, backend="ray")


def test_embedded_numbers_are_measured_again_for_other_segmenter_weights(sweep, tmp_path, monkeypatch):
    """A job of ours measured with earlier embedded weights: only its embedded numbers are redone,
    the earlier ones kept; with the current weights nothing is redone."""
    import shutil

    from langcompo.evaluate import jobs
    from langcompo.io import read_json, write_json
    from langcompo.segment.instances import SELECTION_VERSION

    config, root, _ = sweep
    job = Job("ball_in_box", "ours", 3, 0)
    wanted = replace(config, segmenters=("oracle", "embedded"))
    folder = tmp_path / "jobs" / job.key
    shutil.copytree(root / "jobs" / job.key, folder)
    write_json(folder / "job.json", jobs._job_settings(job, wanted))
    old = read_json(folder / "result.json")
    stale = {**old, "embedded_weights_sha256": "0" * 64,
             "med_cm": {**old["med_cm"], "embedded": {"mean": -1.0}},
             "success": {**old["success"], "embedded": {"rate": -1.0}}}
    write_json(folder / "result.json", stale)
    result = run_job(job, wanted, tmp_path)
    assert result["embedded_weights_sha256"] == jobs._embedded_marks()["embedded_weights_sha256"]
    assert result["embedded_before"] == [{"embedded_weights_sha256": "0" * 64, "instance_selection": None,
                                          "med_cm": {"mean": -1.0}, "success": {"rate": -1.0}}]
    assert result["instance_selection"] == SELECTION_VERSION
    assert result["med_cm"]["oracle"] == old["med_cm"]["oracle"]  # the oracle's numbers stay
    med = result["med_cm"]["embedded"]
    assert len(med["per_demo"]) == config.heldout and med["mean"] == pytest.approx(np.mean(med["per_demo"]))
    assert len(result["success"]["embedded"]["episodes"]) == config.episodes
    assert read_json(folder / "result.json") == jobs.read_json_roundtrip(result)
    monkeypatch.setattr(jobs, "_measure", lambda *a, **k: pytest.fail("measured again with the same weights"))
    assert run_job(job, wanted, tmp_path) == read_json(folder / "result.json")
    # the same weights, an earlier rule of instance selection: measured again
    measured = []
    monkeypatch.setattr(jobs, "_measure", lambda *a, **k: measured.append(a[3]))
    write_json(folder / "result.json", {**read_json(folder / "result.json"), "instance_selection": 1})
    again = run_job(job, wanted, tmp_path)
    assert measured == [["embedded"]] and again["instance_selection"] == SELECTION_VERSION
    assert again["embedded_before"][-1]["instance_selection"] == 1


@pytest.mark.slow
def test_a_grid_method_trains_on_the_grid_pool_and_not_on_the_training_pool(sweep, tmp_path, monkeypatch):
    """nfmp's job reads ``<task>_grid_s0.h5`` (here a copy of the 3-demonstration pool, the grid's size
    patched to 3 for CI), at the grid's size; without that file it fails naming it."""
    import shutil

    from langcompo.evaluate import jobs
    from langcompo.evaluate.data import grid_path, heldout_path, train_path

    config, _, _ = sweep
    source, data = Path(config.data_dir), tmp_path / "data"
    data.mkdir()
    shutil.copy(heldout_path("ball_in_box", config.heldout, source), data)
    shutil.copy(train_path("ball_in_box", config.pool, source), data)
    monkeypatch.setattr(jobs, "grid_size", lambda task: 3)
    tiny = {"max_steps": 10, "encoder": {"image_size": 32, "channels": [8, 8, 16], "feature_dim": 16}}
    grid_config = replace(config, methods=("nfmp",), variants=("none",), data_dir=str(data),
                          baselines={"nfmp": tiny})
    (job,) = manifest(grid_config)
    assert job == Job("ball_in_box", "nfmp", 3, 0)
    with pytest.raises(LangcompoError, match="no dataset at .*ball_in_box_grid_s0.h5"):
        run_job(job, grid_config, tmp_path / "without")
    shutil.copy(train_path("ball_in_box", config.pool, source), grid_path("ball_in_box", data))
    (data / train_path("ball_in_box", config.pool, source).name).unlink()  # the pool is not read
    result = run_job(job, grid_config, tmp_path / "with")
    model = tmp_path / "with" / "jobs" / job.key / "model"
    assert json.loads((model / "metrics.json").read_text())["num_train_demos"] == 3
    assert json.loads((model / "config.json").read_text())["kind"] == "baseline_nfmp"
    assert len(result["med_cm"]["rgb"]["per_demo"]) == config.heldout
