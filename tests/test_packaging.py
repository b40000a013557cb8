"""The wheel carries everything the toolkit needs and works installed (not editable) in a fresh venv."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "setup.py", "README.md", "cli.py", "langcompo", "tasks", "prompts")


def _build_wheel(tmp_path: Path) -> Path:
    """Build from a copy of the sources, so the checkout gets no build/ folder."""
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        copy = shutil.copytree if (ROOT / name).is_dir() else shutil.copy2
        copy(
            ROOT / name,
            src / name,
            **({"ignore": shutil.ignore_patterns("__pycache__")} if (ROOT / name).is_dir() else {}),
        )
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(src),
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path / "dist"),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    return next((tmp_path / "dist").glob("langcompo-*.whl"))


def _expected_files() -> set[str]:
    """Every package module and every file of tasks/, prompts/ and the shipped weights (wheel paths)."""
    names = {str(p.relative_to(ROOT)) for p in (ROOT / "langcompo").rglob("*.py")}
    names |= {
        str(p.relative_to(ROOT))
        for p in (ROOT / "langcompo" / "segment" / "weights").rglob("*")
        if p.is_file()
    }
    for folder in ("tasks", "prompts"):
        names |= {f"langcompo/{p.relative_to(ROOT)}" for p in (ROOT / folder).rglob("*") if p.is_file()}
    return names | {"cli.py"}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    return _build_wheel(tmp_path_factory.mktemp("wheel"))


def test_the_wheel_holds_every_module_the_data_and_the_entry_point(wheel: Path) -> None:
    contents = set(zipfile.ZipFile(wheel).namelist())
    missing = _expected_files() - contents
    assert not missing, sorted(missing)
    assert not [n for n in contents if "__pycache__" in n or n.startswith(("tests/", "bench/", "build/"))]
    entry = zipfile.ZipFile(wheel).read(next(n for n in contents if n.endswith("entry_points.txt"))).decode()
    assert "langcompo = langcompo.app:main" in entry


@dataclass
class Installed:
    """A fresh virtualenv holding the wheel, and a directory outside the checkout to run it from."""

    venv: Path
    site: Path
    elsewhere: Path
    env: dict

    def run(self, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [str(self.venv / "bin" / "langcompo"), *args],
            cwd=self.elsewhere,
            env=self.env,
            check=False,
            capture_output=True,
            text=True,
            timeout=300,
        )


@pytest.fixture(scope="module")
def installed(wheel: Path, tmp_path_factory) -> Installed:
    # The virtualenv sees the shared venv's dependencies (torch, ManiSkill) through a .pth line,
    # which adds the folder without running its .pth files (so not the editable langcompo).
    tmp = tmp_path_factory.mktemp("installed")
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    site = Path(
        subprocess.run(
            [str(venv / "bin" / "python"), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    (site / "shared_deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    # --ignore-installed: the shared venv's editable langcompo is visible, and must neither count as installed
    # nor be uninstalled.
    subprocess.run(
        [
            str(venv / "bin" / "python"),
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-index",
            "--ignore-installed",
            "-q",
            "--prefix",
            str(venv),
            str(wheel),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    (tmp / "elsewhere").mkdir()
    return Installed(venv, site, tmp / "elsewhere", env)


@pytest.mark.slow
def test_the_installed_wheel_runs_from_another_directory(installed: Installed) -> None:
    code = "import langcompo.resources as r; print(r.__file__); print(r.example_dir())"
    where = subprocess.run(
        [str(installed.venv / "bin" / "python"), "-c", code],
        cwd=installed.elsewhere,
        env=installed.env,
        check=True,
        capture_output=True,
        text=True,
    )
    module, example = where.stdout.split()
    assert module.startswith(str(installed.site)) and example.startswith(str(installed.site))
    tasks = installed.run("tasks")
    assert tasks.returncode == 0, tasks.stderr
    assert all(t in tasks.stdout for t in ("ball_in_box", "pick_to_bowl", "box_in_drawer"))
    seg = installed.run(
        "segment", str(Path(example) / "scene.png"), "-p", "ball", "-p", "box", "--out", "seg"
    )
    assert seg.returncode == 0 and seg.stderr == "", seg.stderr  # the shipped weights, the vocabulary; quiet
    assert (installed.elsewhere / "seg" / "overlay.png").is_file()
    gen = installed.run(
        "generate",
        str(Path(example) / "scene.png"),
        "--model",
        str(Path(example).parents[1] / "models" / "ball_in_box"),
        "-i",
        "put the ball in the box",
        "--out",
        "gen",
    )
    assert gen.returncode == 0, gen.stderr
    assert (installed.elsewhere / "gen" / "trajectory.json").is_file()


@pytest.mark.slow
def test_the_demo_runs_from_the_installed_wheel(installed: Installed) -> None:
    demo = installed.run("demo", "--out", "demo")
    assert demo.returncode == 0 and "success" in demo.stdout, demo.stdout + demo.stderr
    assert (installed.elsewhere / "demo" / "panel.png").is_file()
