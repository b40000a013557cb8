"""Every command answers a usage error (missing, unknown or mistyped option) with Typer's short usage
message and exit 2, and a user error with one ``error:`` line and exit 2; never a traceback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from langcompo.app import app, main

ROOT = Path(__file__).resolve().parents[2]

# Per command: its arguments with a required one left out (None: it has none), and the required ones present.
COMMANDS: dict[str, tuple[list[str] | None, list[str]]] = {
    "doctor": (None, []),
    "tasks": (None, []),
    "collect": (["ball_in_box"], ["ball_in_box", "--out", "x.h5"]),
    "replay": ([], ["d.h5"]),
    "demo": (None, []),
    "train": (["ball_in_box", "--out", "r"], ["ball_in_box", "--data", "d.h5", "--out", "r"]),
    "generate": (
        ["scene.png", "--prompt", "ball", "--out", "o"],
        ["scene.png", "--model", "m", "--out", "o"],
    ),
    "execute": ([], ["--model", "m"]),
    "diagnose": ([], ["m"]),
    "segment": (["img.png", "--out", "o"], ["img.png", "--prompt", "ball", "--out", "o"]),
    "trial": ([], ["script.yaml"]),
    "shell": (["ball_in_box"], ["ball_in_box", "--model", "m"]),
    "evaluate": ([], ["ball_in_box"]),
    "sweep": ([], ["manifest.yaml"]),
    "import maniskill": (["t.h5", "--task", "pick_cube"], ["t.h5", "--task", "pick_cube", "--out", "d.h5"]),
    "import folder": (["recs", "--out", "d.h5"], ["recs", "--task-spec", "cup_on_paper", "--out", "d.h5"]),
    "med": (["--model", "m"], ["--model", "m", "--data", "d.h5"]),
    "segmenter train": (None, []),
    "segmenter evaluate": (None, []),
    "segmenter extend": (["--task", "ball_in_box"], ["--task", "ball_in_box", "--out", "o"]),
}


def test_every_command_of_the_app_is_in_the_table() -> None:
    import typer

    group = typer.main.get_command(app)
    names = {n for n, c in group.commands.items() if not hasattr(c, "commands")}
    names |= {f"{n} {sub}" for n, c in group.commands.items() if hasattr(c, "commands") for sub in c.commands}
    assert names == set(COMMANDS)


def _run(args: list[str], capsys) -> tuple[int, str]:
    with pytest.raises(SystemExit) as info:
        main(args)
    captured = capsys.readouterr()
    return info.value.code, captured.out + captured.err


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_usage_errors_are_short_and_exit_2(command: str, capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    missing, present = COMMANDS[command]
    cases = [[*command.split(), *present, "--no-such-option", "1"]]
    if missing is not None:
        cases.append([*command.split(), *missing])
    for args in cases:
        code, output = _run(args, capsys)
        assert code == 2, (args, output)
        assert "Traceback" not in output and len(output.splitlines()) <= 12, output
        assert "Usage: langcompo" in output and ("No such option" in output or "Missing" in output), output
    assert not any(tmp_path.iterdir())  # nothing written


def test_a_mistyped_value_is_a_usage_error(capsys) -> None:
    code, output = _run(["collect", "ball_in_box", "--out", "x.h5", "--demos", "many"], capsys)
    assert code == 2 and "Invalid value" in output and "Traceback" not in output


def test_the_console_script_prints_the_usage_message_not_a_traceback(tmp_path) -> None:
    result = subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), "collect", "ball_in_box", "--demoz", "3"],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert result.returncode == 2 and "Traceback" not in result.stderr and "No such option" in result.stderr
    assert len(result.stderr.splitlines()) <= 12


def test_train_checks_every_input_before_writing(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    data = tmp_path / "d.h5"
    data.write_bytes(b"not checked before the config")
    (tmp_path / "bad.json").write_text('{"seed": 1,')
    (tmp_path / "keys.json").write_text(json.dumps({"no_such_key": 1}))
    (tmp_path / "list.json").write_text("[1, 2]")
    cases = {
        ("--config", "bad.json"): "bad.json is not valid JSON",
        ("--config", "keys.json"): "unknown config keys ['no_such_key']",
        ("--config", "list.json"): "must hold a JSON object",
        ("--config", "missing.json"): "config file missing.json not found",
        ("--segmenter", "nosuch"): "unknown segmenter 'nosuch'",
        ("--perception", "eyes"): "unknown --perception 'eyes'",
    }
    for extra, message in cases.items():
        code, output = _run(["train", "ball_in_box", "--data", "d.h5", "--out", "run", *extra], capsys)
        assert code == 2 and output.startswith("error: ") and message in output, output
        assert len(output.strip().splitlines()) == 1
    code, output = _run(["train", "ball_in_box", "--data", "nope.h5", "--out", "run"], capsys)
    assert code == 2 and "no dataset at nope.h5" in output
    assert not (tmp_path / "run").exists()


def test_execute_refuses_no_episodes_and_an_unknown_split(capsys) -> None:
    code, output = _run(["execute", "--model", "m", "--episodes", "0"], capsys)
    assert code == 2 and "--episodes must be at least 1" in output
    code, output = _run(["execute", "--model", "m", "--split", "test"], capsys)
    assert code == 2 and "unknown --split 'test'" in output


def test_a_bad_instance_file_is_one_line_naming_it(tmp_path, capsys) -> None:
    bad = tmp_path / "mine.yaml"
    for text, problem in [
        ("instances: [", "not valid YAML"),
        ("- 1", "top-level 'instances:' list"),
        (
            "instances:\n  - {id: m, category: spoon, split: train, color: [1, 0, 0], color_name: red}",
            "unknown category 'spoon'",
        ),
        (
            ("instances:\n  - {id: m, category: ball, split: train, color: red, color_name: red, "
            "radius: 0.02}"),
            "color",
        ),
        (
            ("instances:\n  - {id: m, category: cup, split: train, color: [1, 0, 0], color_name: red, "
            "mesh: gone.obj}"),
            "mesh file",
        ),
    ]:
        bad.write_text(text)
        code, output = _run(
            ["collect", "ball_in_box", "--out", str(tmp_path / "x.h5"), "--instances", str(bad)], capsys
        )
        assert code == 2 and str(bad) in output and problem in output, output
        assert len(output.strip().splitlines()) == 1 and "Traceback" not in output
    assert not (tmp_path / "x.h5").exists()


def test_instruction_and_prompt_together_are_refused(tmp_path, capsys) -> None:
    image = tmp_path / "scene.png"
    image.write_bytes(b"")
    code, output = _run(
        [
            "generate",
            str(image),
            "--model",
            str(ROOT / "tasks" / "models" / "ball_in_box"),
            "--out",
            str(tmp_path / "o"),
            "-p",
            "ball",
            "-p",
            "box",
            "-i",
            "put the ball in the box",
        ],
        capsys,
    )
    assert code == 2 and "--prompt or --instruction, not both" in output
    code, output = _run(
        [
            "generate",
            str(image),
            "--model",
            str(ROOT / "tasks" / "models" / "ball_in_box"),
            "--out",
            str(tmp_path / "o"),
            "-i",
            "put the banana in the box",
        ],
        capsys,
    )
    assert code == 2 and output.startswith("error: understood 'banana'")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("name", ["run.json", "scene/config.json", "motion/metrics.json"])
@pytest.mark.parametrize("content", [b'{"kind": "langcompo-run", ', b"\xff\xfe\x00", b"[1, 2]"])
def test_a_corrupted_run_folder_file_is_one_line(name: str, content: bytes, tmp_path, capsys) -> None:
    """A run folder whose JSON files are truncated, binary or of the wrong type: one line, exit 2."""
    import shutil

    run = tmp_path / "run"
    shutil.copytree(ROOT / "tasks" / "models" / "ball_in_box", run)
    (run / name).write_bytes(content)
    image = ROOT / "tasks" / "examples" / "ball_in_box" / "scene.png"
    code, output = _run(["generate", str(image), "--model", str(run), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and output.startswith("error: ") and name.split("/")[-1] in output, output
    assert len(output.strip().splitlines()) == 1 and "Traceback" not in output
    assert not (tmp_path / "o").exists()


def test_a_nested_config_that_is_not_a_mapping_is_one_line(tmp_path, capsys) -> None:
    """`{"motion": null}` (or a task spec's `training: {motion: null}`): one line, not an AttributeError."""
    data = tmp_path / "d.h5"
    data.write_bytes(b"")
    (tmp_path / "null.json").write_text('{"motion": null}')
    code, output = _run(["train", "ball_in_box", "--data", str(data), "--out", str(tmp_path / "run"),
                         "--config", str(tmp_path / "null.json")], capsys)
    assert code == 2 and "motion must be a mapping of MotionTrainConfig keys" in output, output
    assert len(output.strip().splitlines()) == 1 and not (tmp_path / "run").exists()


def test_an_unknown_or_mismatched_recipe_is_one_line(tmp_path, capsys) -> None:
    """`train --recipe` names one of langcompo.pipeline.recipes for the task's representation."""
    data = tmp_path / "d.h5"
    data.write_bytes(b"")
    for recipe, message in (("centers", "unknown recipe 'centers' (the recipes: paper, "),
                            ("scan_centres", "recipe 'scan_centres' is for 3-D (scanned) tasks")):
        code, output = _run(["train", "ball_in_box", "--data", str(data), "--out", str(tmp_path / "run"),
                             "--recipe", recipe], capsys)
        assert code == 2 and message in output, output
        assert len(output.strip().splitlines()) == 1 and not (tmp_path / "run").exists()


def test_a_bad_search_file_is_one_line_and_a_good_one_is_used(tmp_path, capsys) -> None:
    """`generate --search FILE`: unknown keys, bad values and malformed JSON are one line naming the file,
    with nothing written; valid settings replace the run's for this command only."""
    image = ROOT / "tasks" / "examples" / "ball_in_box" / "scene.png"
    model = ROOT / "tasks" / "models" / "ball_in_box"
    for content, message in (('{"windw": 1}', "unknown config keys ['windw']"),
                             ('{"window_margin": -1}', "window_margin must be >= 0"),
                             ('{"window_margin": ', "is not valid JSON")):
        (tmp_path / "s.json").write_text(content)
        code, output = _run(["generate", str(image), "--model", str(model), "--out", str(tmp_path / "o"),
                             "--search", str(tmp_path / "s.json")], capsys)
        assert code == 2 and message in output and "s.json" in output, output
        assert len(output.strip().splitlines()) == 1 and not (tmp_path / "o").exists()
    from langcompo.checks import run_folder, search_settings

    (tmp_path / "s.json").write_text('{"window_margin": null, "num_samples": 16}')
    run = search_settings(run_folder(model), tmp_path / "s.json")
    assert run.config.search.window_margin is None and run.config.search.num_samples == 16
    assert run.config.search.refine_steps == run_folder(model).config.search.refine_steps
