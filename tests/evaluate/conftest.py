"""The CI-size sweep (``tasks/sweeps/ci.yaml``) run once per session on the local backend, 1 worker:
the reference the other backends and the fault tests are compared with."""

import hashlib
from dataclasses import replace
from pathlib import Path

import pytest

from langcompo.evaluate.jobs import SweepConfig
from langcompo.evaluate.sweep import run_sweep
from langcompo.io import read_json

CI_MANIFEST = Path(__file__).resolve().parents[2] / "tasks" / "sweeps" / "ci.yaml"
# What a job's result holds besides its numbers: how long it took, where it ran.
UNTIMED = ("train_s", "seconds", "ran_on", "adopted_from", "embedded_remeasure_s")


@pytest.fixture(scope="session")
def tiny_dino(tmp_path_factory) -> Path:
    from transformers import Dinov2Config, Dinov2Model

    path = tmp_path_factory.mktemp("dino") / "dinov2-tiny"
    config = Dinov2Config(
        hidden_size=32,
        num_hidden_layers=2,
        num_attention_heads=2,
        intermediate_size=64,
        patch_size=8,
        image_size=32,
    )
    Dinov2Model(config).save_pretrained(path)
    return path


@pytest.fixture(scope="session")
def ci_config(tmp_path_factory, tiny_dino) -> SweepConfig:
    """ci.yaml with its data (collected once by the ``sweep`` fixture) and DINO weights in temporary
    folders."""
    data = tmp_path_factory.mktemp("ci-data")
    return replace(SweepConfig.load(CI_MANIFEST), data_dir=str(data), dino_path=str(tiny_dino))


@pytest.fixture(scope="session")
def sweep(tmp_path_factory, ci_config):
    """ci.yaml run from nothing on the local backend, 1 worker: (config, sweep folder, report folder)."""
    root = tmp_path_factory.mktemp("sweep") / "out"
    return ci_config, root, run_sweep(ci_config, root)


def numbers(result):
    """A job's result without its timings (an executed episode's ``seconds`` too) and where it ran."""
    if isinstance(result, dict):
        return {k: numbers(v) for k, v in result.items() if k not in UNTIMED}
    return [numbers(v) for v in result] if isinstance(result, list) else result


def weight_digests(root: Path, key: str) -> dict[str, str]:
    """SHA256 of each weights file of the job's model folder (relative path -> digest)."""
    model = root / "jobs" / key / "model"
    return {
        str(p.relative_to(model)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(model.rglob("*.safetensors"))
    }


def report_jobs(report: Path) -> dict[str, dict]:
    """The report's jobs by key; fails if a job is reported twice."""
    jobs = read_json(report / "results.json")["jobs"]
    keys = [
        f"{j['job']['task']}/{j['job']['method']}/{j['job']['variant']}/n{j['job']['train_size']}_s{j['job']['seed']}"
        for j in jobs
    ]
    assert len(keys) == len(set(keys)), f"a job is reported twice: {keys}"
    return dict(zip(keys, jobs, strict=True))
