"""`langcompo shell` through a real pseudo-terminal, and its completer."""

import json
import os
import sys
from pathlib import Path

import pexpect
import pytest

from langcompo.shell import Completer, completion_words, shell_command
from langcompo.sim.objects import load_instances
from langcompo.sim.spec import load_task
from langcompo.trial import load_prompt_set, load_trial_script, scene_layout, trial_command

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SEED = 3
PROMPT = r"ball_in_box>(?:\x1b\[[0-9;]*m)* "  # rich styles the prompt (bold) even with NO_COLOR


def test_completer_completes_the_fragment_after_the_last_comma():
    words = completion_words(load_prompt_set("ball_in_box"), list(load_instances().instances))
    complete = Completer(words)
    first = [complete("grey tr", k) for k in range(3)]
    assert first[0] == "grey tray" and first[1] in (None, "grey trays")
    after_comma = {complete(" blue b", k) for k in range(20)} - {None}
    assert {" blue ball", " blue box", " blue bowl", " blue block"} <= after_comma  # leading space kept
    assert complete("hist", 0) == "history" and complete("zzz", 0) is None


def test_shell_refuses_to_start_on_a_missing_model(tmp_path, capsys):
    assert shell_command("ball_in_box", tmp_path / "nothing", out_dir=tmp_path / "o",
                         history_file=tmp_path / "h") == 2
    err = capsys.readouterr().err
    assert err.startswith("error: no trained model") and err.count("\n") == 1


@pytest.mark.sim
def test_shell_session_over_a_pty_saves_a_trial_that_replays_the_same(tiny, tmp_path):
    spec = load_task("ball_in_box")
    layout = scene_layout(spec, load_instances(), load_prompt_set("ball_in_box").scene, SEED)
    ball = [p.instance.replace("_", " ") for p in (*layout.slots,
                                                   *layout.distractors) if p.instance.endswith("ball")]
    box = [p.instance.replace("_", " ") for p in (*layout.slots,
                                                  *layout.distractors) if not p.instance.endswith("ball")]
    out, history, saved = tmp_path / "shell", tmp_path / "history", tmp_path / "session.yaml"
    env = {**os.environ, "NO_COLOR": "1", "TERM": "xterm", "COLUMNS": "200", "PYTHONPATH": str(ROOT)}
    child = pexpect.spawn(sys.executable,
                          [str(HERE / "run_shell.py"), str(tiny.folder), str(out), str(history), str(SEED)],
                          cwd=str(ROOT), env=env, encoding="utf-8", timeout=120, dimensions=(50, 200))
    try:
        child.expect(r"scene 1 \(seed 3\): ")
        child.expect(PROMPT)
        child.sendline(f"please put the {ball[0]} in the {box[0]}")  # a sentence, one prompt per slot
        child.expect(r"(success|failure) in [0-9.]+ s  panel \S+panel\.png")
        child.expect(PROMPT)
        child.sendline(f"purple ball, {box[1]}")
        child.expect(r"error: no object found for prompt 'purple ball' in the scene")
        child.expect(PROMPT)
        child.sendline("frobnicate")
        child.expect(r"error: understood 'frobnicate' .*\(or type help\)")
        child.expect(PROMPT)
        child.send(f"{ball[1][:-1]}\t")  # Tab completes the (unique) ball name
        child.expect(ball[1])
        child.sendline(f", {box[1]}")
        child.expect(r"(success|failure) in [0-9.]+ s")
        child.expect(PROMPT)
        child.sendline("scene")
        child.expect(r"wrote (\S+\.png): masks of")
        view = Path(child.match.group(1))
        child.expect(PROMPT)
        child.sendline(f"save {saved}")
        child.expect(r"saved \S+ \(3 steps\)")
        child.expect(PROMPT)
        child.sendeof()
        # A Ctrl-D sent while the prompt is printed but before the line editor reads is at times
        # lost (the shell then idles in Console.input, seen under py-spy): then type quit.
        if child.expect([pexpect.EOF, pexpect.TIMEOUT], timeout=30) == 1:
            child.sendline("quit")
            # exit first finishes the steps' background videos: over 120 s once at load average 4
            child.expect(pexpect.EOF, timeout=300)
    finally:
        child.close()
    assert child.exitstatus == 0
    assert view.is_file()
    # history kept for the next session
    assert f"please put the {ball[0]} in the {box[0]}" in history.read_text()
    shell_rows = json.loads((out / "session.json").read_text())["steps"]
    assert [r["found"] for r in shell_rows] == [[True, True], [False, True], [True, True]]
    assert shell_rows[0]["prompts"] == [ball[0], box[0]]
    script = load_trial_script(saved)
    assert [list(s.prompts) for s in script.scenes[0].steps] == [r["prompts"] for r in shell_rows]
    # replay with `langcompo trial`: the same per-step results on the same seeds
    # exit 1: the second step's prompt matched nothing, so not every step succeeded
    assert trial_command(saved, None, out_dir=tmp_path / "replay") == 1
    replay = json.loads((tmp_path / "replay" / "results.json").read_text())["steps"]
    for a, b in zip(shell_rows, replay):
        assert (a["found"], a["success"], a["seed"]) == (b["found"], b["success"], b["seed"])
        assert a["poses_before"] == b["poses_before"]
        for k, p in a["poses_after"].items():
            assert max(abs(x - y) for x, y in zip(p, b["poses_after"][k])) < 1e-3, k
