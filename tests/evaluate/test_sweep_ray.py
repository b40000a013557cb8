"""The ``ray`` sweep backend on a real Ray instance started by the test (2 CPUs, no dashboard, a
temporary folder), on ``tasks/sweeps/ci.yaml``: from nothing its report equals the local backend's
job for job; a job that raises is recorded as failed; a worker killed mid-job has its job retried,
:data:`ray_backend.TRIES` tries at most; a driver killed with SIGKILL resumes when run again."""

import os
import signal
import tempfile
from dataclasses import replace

import pytest
import ray

from langcompo.evaluate.jobs import Job, manifest
from langcompo.evaluate.ray_backend import TRIES, task_name
from langcompo.evaluate.sweep import run_sweep
from langcompo.io import read_json
from tests.evaluate.conftest import numbers, report_jobs, weight_digests
from tests.evaluate.faults import interrupt_when, job_states, killing, start_driver


@pytest.fixture(scope="module")
def cluster():
    """A local Ray instance for this module; yields its address (what RAY_ADDRESS would name)."""
    with tempfile.TemporaryDirectory(
        prefix="ray", dir="/tmp"
    ) as tmp:  # short: Ray's socket paths are limited
        ray.init(
            num_cpus=2,
            include_dashboard=False,
            _temp_dir=tmp,
            object_store_memory=200 * 2**20,
            log_to_driver=False,
        )
        try:
            yield ray.get_runtime_context().gcs_address
        finally:
            ray.shutdown()


@pytest.mark.slow  # minutes: `make test-slow` (CI runs both passes)
def test_a_ray_sweep_from_nothing_equals_the_local_one(sweep, cluster, tmp_path):
    config, local_root, local_report = sweep
    root = tmp_path / "ray"
    report = run_sweep(config, root, backend="ray")
    local, remote = report_jobs(local_report), report_jobs(report)
    assert set(remote) == set(local) == {j.key for j in manifest(config)}
    for key, job in remote.items():
        assert job["ran_on"]["pid"] != os.getpid()  # run by a Ray worker, written here by the driver
        assert read_json(root / "jobs" / key / "job.json") == read_json(
            local_root / "jobs" / key / "job.json"
        )
        # Every method of ci.yaml is deterministic (seeded, one torch thread): same numbers, same weights.
        assert numbers(job) == numbers(local[key]), key
        if job["job"]["variant"] == "none":  # a distractor test measures the plain job's model
            assert weight_digests(root, key) and weight_digests(root, key) == weight_digests(
                local_root, key
            ), key
    assert read_json(report / "results.json")["rows"] == read_json(local_report / "results.json")["rows"]


def test_a_job_that_raises_is_recorded_and_a_killed_worker_is_retried(sweep, cluster, tmp_path):
    """dino_film with an empty DINO folder raises; cnn_film's worker is killed 2 s into the job."""
    config, _, local_report = sweep
    (tmp_path / "no-dino").mkdir()
    faulty = replace(
        config, methods=("cnn_film", "dino_film"), variants=("none",), dino_path=str(tmp_path / "no-dino")
    )
    film, dino = (Job("ball_in_box", m, 3, 0) for m in ("cnn_film", "dino_film"))
    with killing(task_name(film), times=1) as killer:
        report = run_sweep(faulty, tmp_path / "faulty", backend="ray")
    assert len(killer.killed) == 1
    jobs = report_jobs(report)
    assert list(jobs) == [film.key]  # retried once, reported once
    assert jobs[film.key]["ran_on"]["pid"] not in killer.killed
    assert numbers(jobs[film.key]) == numbers(report_jobs(local_report)[film.key])
    failed = read_json(report / "results.json")["failed"]
    assert (
        [f["job"]["method"] for f in failed] == ["dino_film"]
        and "DINO" in failed[0]["error"]
        and failed[0]["seconds"] > 0
    )
    assert read_json(report / "results.json")["missing"] == [dino.key]
    assert "## Failed jobs" in (report / "report.md").read_text()
    assert not (tmp_path / "faulty" / "jobs" / dino.key / "result.json").exists()


def test_a_job_whose_worker_dies_every_time_fails_after_the_bounded_tries(sweep, cluster, tmp_path):
    config, _, _ = sweep
    # trained long enough that the killer, 0.5 s into each try, always finds it running: a warm worker
    # runs the CI-size job in under a second
    slow = {**config.baselines, "cnn_cnmp": {**config.baselines["cnn_cnmp"], "max_steps": 3000}}
    doomed = replace(config, methods=("cnn_cnmp",), variants=("none",), baselines=slow)
    job = Job("ball_in_box", "cnn_cnmp", 3, 0)
    with killing(task_name(job), times=TRIES + 1, after=0.5) as killer:
        report = run_sweep(doomed, tmp_path / "doomed", backend="ray")
    assert len(killer.killed) == TRIES  # tried TRIES times, then given up
    data = read_json(report / "results.json")
    assert data["jobs"] == [] and data["missing"] == [job.key]
    assert [f["job"]["method"] for f in data["failed"]] == ["cnn_cnmp"] and data["failed"][0]["error"]
    assert (
        read_json(tmp_path / "doomed" / "jobs" / job.key / "failed.json")["error"]
        == data["failed"][0]["error"]
    )


@pytest.mark.slow  # minutes: `make test-slow` (CI runs both passes)
def test_a_sigkilled_ray_driver_resumes_without_rerunning_or_duplicating(sweep, cluster, tmp_path):
    """The driver (its own process, connected through RAY_ADDRESS) is killed once one job is written.

    The two jobs run side by side on the cluster's 2 CPUs; ours also trains a scene model and its
    corner sets, so it is still running when cnn_film is written (two baselines of about the same
    length once both finished within the 0.1 s the test polls at)."""
    config, _, local_report = sweep
    two = replace(config, methods=("cnn_film", "ours"), variants=("none",))
    root, keys = tmp_path / "killed", [j.key for j in manifest(two)]
    driver = start_driver(two, root, "--backend", "ray", env={"RAY_ADDRESS": cluster})
    assert interrupt_when(driver, lambda: job_states(root, keys)[0], signal.SIGKILL) == -signal.SIGKILL
    finished, _ = job_states(root, keys)
    assert len(finished) == 1, "both jobs finished before the driver was killed"
    stamp = (root / "jobs" / finished[0] / "result.json").stat().st_mtime_ns
    report = run_sweep(two, root, backend="ray")
    assert (root / "jobs" / finished[0] / "result.json").stat().st_mtime_ns == stamp  # adopted, not rerun
    jobs, local = report_jobs(report), report_jobs(local_report)
    assert sorted(jobs) == sorted(keys)
    assert all(numbers(jobs[k]) == numbers(local[k]) for k in keys)
