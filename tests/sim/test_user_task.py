"""A new pick-and-place task from YAML alone: a cup into a box (the shipped example spec, renamed),
written by the test into a user's folder."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from langcompo.errors import TaskError
from langcompo.sim import spec as spec_module
from langcompo.sim.spec import TABLETOP_ENV, available_tasks, load_task, spec_files

ROOT = Path(__file__).resolve().parents[2]
SPEC = (ROOT / "tasks" / "examples" / "cup_in_box.yaml").read_text().replace(
    "name: cup_in_box\n", "name: cup_in_box_test\n")


@pytest.fixture()
def spec_path(tmp_path: Path, monkeypatch) -> Path:
    # each test's spec is another file of the same name: forget the paths earlier tests loaded
    monkeypatch.setattr(spec_module, "_LOADED_BY_PATH", {})
    path = tmp_path / "my_tasks" / "cup_in_box_test.yaml"
    path.parent.mkdir()
    path.write_text(SPEC)
    return path


def test_a_spec_loads_by_path_and_by_folder(spec_path: Path, monkeypatch) -> None:
    spec = load_task(str(spec_path))
    assert spec.env_id == TABLETOP_ENV and spec.name == "cup_in_box_test"
    assert load_task("cup_in_box_test") == spec  # remembered by name for the rest of the process
    assert spec.instances_path() == (ROOT / "tasks" / "instances.yaml").resolve()
    assert "cup_in_box_test" in available_tasks()
    monkeypatch.setenv("LANGCOMPO_TASKS_PATH", str(spec_path.parent))
    assert "cup_in_box_test" in available_tasks()
    with pytest.raises(TaskError, match="no task spec at"):
        load_task(str(spec_path.parent / "nope.yaml"))


def test_langcompo_tasks_lists_a_folder(spec_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), "tasks", "--dir", str(spec_path.parent)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
        env={**os.environ, "COLUMNS": "250"},
    )
    assert out.returncode == 0, out.stderr
    assert "cup_in_box_test" in out.stdout and TABLETOP_ENV in out.stdout


@pytest.mark.sim
@pytest.mark.slow
def test_collect_and_replay_a_yaml_only_task(spec_path: Path, tmp_path: Path) -> None:
    data = tmp_path / "cib.h5"
    cli = [sys.executable, str(ROOT / "cli.py")]
    collected = subprocess.run([*cli, "collect", str(spec_path), "-n", "4", "--out", str(data)],
                               capture_output=True, text=True, cwd=ROOT, timeout=900)
    assert collected.returncode == 0, collected.stderr
    replayed = subprocess.run(
        [*cli, "replay", str(data)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=900,
        env={**os.environ, "LANGCOMPO_TASKS_PATH": str(spec_path.parent)},
    )
    assert replayed.returncode == 0, replayed.stderr
    success = int(replayed.stdout.split("success ")[1].split("/")[0])
    assert success >= 3


@pytest.mark.sim
@pytest.mark.slow
def test_train_generate_and_execute_a_yaml_only_task(spec_path: Path, tmp_path: Path) -> None:
    """A run of a task that exists only as a YAML file: trained (CI size), executed in the generic
    tabletop env through the CLI, where a later process finds the spec by the copy the run keeps."""
    from langcompo.pipeline import train
    from langcompo.sim.collect import collect
    from tests.tiny_run import TINY

    data = tmp_path / "cib.h5"
    collect(str(spec_path), 3, "train", 0, data)
    run = train(str(spec_path), data, tmp_path / "run", TINY)
    assert (run.folder / "task.yaml").is_file()
    out = tmp_path / "gen"
    done = subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), "execute", "--model", str(run.folder), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=900,
    )
    assert not done.stderr.strip(), done.stderr
    outcome = done.stdout.split("cup_in_box_test seed 0 (unseen): ")[1].split()[0]
    assert done.returncode == {"success": 0, "failure": 1}[outcome]
    payload = (out / "trajectory.json").read_text()
    assert '"task": "cup_in_box_test"' in payload and '"cup"' in payload and '"box"' in payload


EXAMPLES = spec_files(ROOT / "tasks" / "examples")


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_tasks_are_environment_only(path: Path, monkeypatch) -> None:
    """The example tasks are what a user writes: the generic env, no recipe (ours' default trains them)."""
    monkeypatch.setattr(spec_module, "_LOADED_BY_PATH", {})  # loaded by path for this test only
    spec = load_task(str(path))
    assert spec.env_id == TABLETOP_ENV and spec.recipe is None and spec.name == path.stem
    assert {s.role for s in spec.slots} == {"pick", "place"}


@pytest.mark.sim
@pytest.mark.slow
def test_a_cube_set_on_paper_is_placed(tmp_path: Path) -> None:
    """The paper rule measures from the object's lowest point: a cube (origin at its centre) set on the
    paper by the scripted demonstrator succeeds, on collection and on replay."""
    from langcompo.sim.collect import collect, replay

    data = tmp_path / "cop.h5"
    collect(str(ROOT / "tasks" / "examples" / "cube_on_paper.yaml"), 2, "train", 0, data)
    report = replay(data)
    assert report.successes == [True, True]
