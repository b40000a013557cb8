"""The local backend under faults, on ``tasks/sweeps/ci.yaml``: the pool with 2 workers gives the
1-worker run's results; a job that raises is recorded as failed and the sweep goes on; a driver
interrupted (SIGINT, or SIGKILL of the process with its pool) resumes when run again: finished jobs
are adopted, half-written job folders redone, no result is duplicated."""

import shutil
import signal
from dataclasses import replace

import psutil
import pytest

from langcompo.evaluate.jobs import Job, manifest
from langcompo.evaluate.sweep import run_sweep
from langcompo.io import read_json
from tests.evaluate.conftest import numbers, report_jobs, weight_digests
from tests.evaluate.faults import interrupt_when, job_states, start_driver

# About 10 min together on the loaded 2-core machine (a whole ci.yaml sweep on the pool, 2- and 3-job
# sweeps): `make test-slow`, which `.ci/run` runs on every landing.
pytestmark = pytest.mark.slow


def test_two_local_workers_give_the_one_worker_results(sweep, tmp_path):
    config, local_root, local_report = sweep
    root = tmp_path / "pool"
    report = run_sweep(config, root, workers=2)
    one, two = report_jobs(local_report), report_jobs(report)
    assert set(two) == set(one) == {j.key for j in manifest(config)}
    for key, job in two.items():
        assert numbers(job) == numbers(one[key]), key
        assert weight_digests(root, key) == weight_digests(local_root, key), key
    assert read_json(report / "results.json")["rows"] == read_json(local_report / "results.json")["rows"]


def test_a_job_that_raises_is_recorded_and_the_sweep_goes_on(sweep, tmp_path):
    """dino_film with an empty DINO folder raises (plain and distractor jobs); cnn_film runs on."""
    config, _, local_report = sweep
    (tmp_path / "no-dino").mkdir()
    faulty = replace(config, methods=("cnn_film", "dino_film"), dino_path=str(tmp_path / "no-dino"))
    report = run_sweep(faulty, tmp_path / "faulty", workers=2)
    data, jobs, local = read_json(report / "results.json"), report_jobs(report), report_jobs(local_report)
    film = [j.key for j in manifest(faulty) if j.method == "cnn_film"]
    assert sorted(jobs) == sorted(film) and all(numbers(jobs[k]) == numbers(local[k]) for k in film)
    assert sorted(data["missing"]) == sorted(j.key for j in manifest(faulty) if j.method == "dino_film")
    assert [f["job"]["variant"] for f in data["failed"]] == ["none", "distractors"]
    assert all("DINO" in f["error"] and f["seconds"] > 0 for f in data["failed"])
    failed = read_json(
        tmp_path / "faulty" / "jobs" / Job("ball_in_box", "dino_film", 3, 0).key / "failed.json"
    )
    assert "Traceback" in failed["traceback"]
    # The weights put where the sweep looks, the same sweep again: the failed jobs run, their failure
    # records go.
    shutil.copytree(config.dino_path, tmp_path / "no-dino", dirs_exist_ok=True)
    data = read_json(run_sweep(faulty, tmp_path / "faulty", workers=2) / "results.json")
    assert data["missing"] == [] and data["failed"] == []
    assert not list((tmp_path / "faulty").glob("jobs/**/failed.json"))


def _some_jobs(config, methods):
    some = replace(config, methods=methods, variants=("none",))
    return some, [j.key for j in manifest(some)]


def _resumes(some, root, keys, local_report, workers: int) -> None:
    """Interrupted with jobs finished and one half-written: run again, the finished ones are
    adopted (their results untouched), the half-written one redone, each reported once."""
    finished, half = job_states(root, keys)
    assert finished and len(half) == 1, (finished, half)
    stamps = {k: (root / "jobs" / k / "result.json").stat().st_mtime_ns for k in finished}
    report = run_sweep(some, root, workers=workers)
    assert {k: (root / "jobs" / k / "result.json").stat().st_mtime_ns for k in finished} == stamps
    jobs, local = report_jobs(report), report_jobs(local_report)
    assert sorted(jobs) == sorted(keys) and all(numbers(jobs[k]) == numbers(local[k]) for k in keys)


def test_a_driver_stopped_with_sigint_resumes(sweep, tmp_path):
    config, _, local_report = sweep
    some, keys = _some_jobs(config, ("cnn_film", "cnn_cnmp"))
    root = tmp_path / "sigint"
    driver = start_driver(some, root, "--workers", "1")
    interrupt_when(driver, lambda: job_states(root, keys) == ([keys[0]], [keys[1]]), signal.SIGINT)
    # Stopped before the end. Its exit code is 130 (KeyboardInterrupt) at a Python frame, but 0, with
    # nothing printed, when the signal meets a handler outside Python (measured: SIGINT a few seconds
    # into the second job); the sweep folder tells either way.
    assert job_states(root, keys) == ([keys[0]], [keys[1]]) and not (root / "report").exists()
    _resumes(some, root, keys, local_report, workers=1)


def test_a_sigkilled_driver_and_its_pool_resume(sweep, tmp_path):
    """SIGKILL of the driver with 2 pool workers, once the third of three jobs has begun (the first
    two, of equal size, finish together): the workers die with it (none writes on), and the sweep
    run again resumes."""
    config, _, local_report = sweep
    some, keys = _some_jobs(config, ("cnn_film", "cnn_cnmp", "diffusion_policy"))
    root = tmp_path / "sigkill"
    driver = start_driver(some, root, "--workers", "2")
    pool = []

    def one_begun() -> bool:
        pool[:] = psutil.Process(driver.pid).children(recursive=True)
        finished, half = job_states(root, keys)
        return bool(finished) and len(half) == 1

    assert interrupt_when(driver, one_begun, signal.SIGKILL) == -signal.SIGKILL
    _, alive = psutil.wait_procs(pool, timeout=30)
    assert not alive, "pool workers outlived their driver"
    _resumes(some, root, keys, local_report, workers=2)
