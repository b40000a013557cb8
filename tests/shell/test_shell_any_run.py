"""`langcompo shell --model RUN` on a run of a task with no written prompt set whose env holds only
its own objects (cube_stacking): the run names the task, and each prompt runs on a fresh layout."""

import json
import os
import sys
from pathlib import Path

import pexpect
import pytest

from langcompo.shell import shell_command

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
PROMPT = r"cube_stacking>(?:\x1b\[[0-9;]*m)* "
SENTENCE = "stack the green cube on the red cube, then the blue cube on the green cube"


def test_a_task_argument_that_is_not_the_runs_is_one_line_exit_2(tiny_cube, tmp_path, capsys):
    assert shell_command("ball_in_box", tiny_cube.folder, out_dir=tmp_path / "o",
                         history_file=tmp_path / "h") == 2
    err = capsys.readouterr().err
    assert "is a model of task cube_stacking, not ball_in_box" in err and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists()


@pytest.mark.sim
def test_shell_opens_the_runs_own_scene_and_resets_it_for_each_prompt(tiny_cube, tmp_path):
    out, history = tmp_path / "shell", tmp_path / "history"
    env = {**os.environ, "NO_COLOR": "1", "TERM": "xterm", "COLUMNS": "200", "PYTHONPATH": str(ROOT)}
    args = [str(HERE / "run_shell.py"), str(tiny_cube.folder), str(out), str(history), "0", "-"]  # no task
    child = pexpect.spawn(sys.executable, args, cwd=str(ROOT), env=env, encoding="utf-8", timeout=180,
                          dimensions=(50, 200))
    try:
        child.expect(r"scene 1 \(seed 0\): (.+cube), (.+cube), (.+cube)\r?\n")
        child.expect(r"cube_stacking: .*Each prompt runs on a fresh scene of the task")
        child.expect(PROMPT)
        child.sendline(SENTENCE)  # one sentence, one prompt per slot
        child.expect(r"found red cube, green cube, blue cube; trajectory of 184 steps")
        child.expect(r"(success|failure) in [0-9.]+ s  panel \S+panel\.png")
        child.expect(PROMPT)
        child.sendline("blue cube, green cube, red cube")  # the next prompt: a fresh layout first
        child.expect(r"scene 2 \(seed 1\): ")
        child.expect(r"failure in [0-9.]+ s")  # the judge says why: the prompt names another cube
        child.expect(r"'blue cube' names [a-z ]+ cube, not the [a-z ]+ cube the task moves")
        child.expect(PROMPT)
        child.sendline("quit")
        child.expect(pexpect.EOF, timeout=120)
    finally:
        child.close()
    assert child.exitstatus == 0
    rows = json.loads((out / "session.json").read_text())["steps"]
    assert json.loads((out / "session.json").read_text())["task"] == "cube_stacking"
    assert [r["prompts"] for r in rows] == [["red cube", "green cube", "blue cube"],
                                            ["blue cube", "green cube", "red cube"]]
    assert [(r["scene"], r["step"]) for r in rows] == [(1, 1), (2, 1)]
    assert all(all(r["found"]) for r in rows) and not rows[1]["success"]
    assert len(rows[0]["poses_before"]) == len(rows[1]["poses_before"]) == 3  # the three cubes alone
    assert rows[0]["poses_before"] != rows[1]["poses_before"]  # another layout, not the one left
