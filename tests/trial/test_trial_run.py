"""`langcompo trial` on a live ManiSkill scene with a tiny trained model (oracle segmenter)."""

import io
import json

import pytest
import yaml
from rich.console import Console

from langcompo.trial import trial_command

pytestmark = pytest.mark.sim

SCRIPT = {
    "task": "ball_in_box",
    "segmenter": "oracle",
    "seed": 5,
    "scenes": [{
        "objects": [{"instance": "red_ball"}, {"instance": "blue_ball"}, {"instance": "blue_box"},
                    {"instance": "green_box"}],
        "steps": [["red ball", "blue box"], ["purple ball", "green box"], ["blue ball", "green box"]],
    }],
}


def _write(path, data):
    path.write_text(yaml.safe_dump(data))
    return path


def test_trial_records_every_step_and_the_scene_carries_on(tiny, tmp_path):
    script = _write(tmp_path / "t.yaml", SCRIPT)
    out = tmp_path / "out"
    buffer = io.StringIO()
    code = trial_command(script, tiny.folder, out_dir=out, console=Console(file=buffer, width=200))
    report = json.loads((out / "results.json").read_text())
    rows = report["steps"]
    assert [(r["scene"], r["step"]) for r in rows] == [(1, 1), (1, 2), (1, 3)]
    assert [r["found"] for r in rows] == [[True, True], [False, True], [True, True]]
    assert "purple ball" in rows[1]["error"] and not rows[1]["success"]
    # the scene carries on: each step starts where the previous one left the objects
    assert rows[0]["poses_after"] == rows[1]["poses_before"]
    assert rows[1]["poses_before"] == rows[1]["poses_after"] == rows[2]["poses_before"]
    assert set(rows[0]["poses_before"]) == {"red_ball", "blue_ball", "blue_box", "green_box"}
    # a step that matched nothing moved nothing and wrote nothing; executed ones wrote their panel
    assert (out / "scene_01" / "step_01" / "panel.png").is_file()
    assert (out / "scene_01" / "step_03" / "panel.png").is_file()
    assert not (out / "scene_01" / "step_02").exists()
    summary = report["summary"]
    assert summary["steps"] == 3 and summary["not_found"] == 1
    assert summary["successes"] == sum(r["success"] for r in rows)
    assert code == (0 if summary["successes"] == 3 else 1)
    table = buffer.getvalue()
    assert "not found: purple ball" in table and "red ball, blue box" in table
    assert f"all: {summary['successes']}/3" in table


def test_bad_input_is_one_line_exit_2_and_writes_nothing(tiny, tmp_path, capsys):
    out = tmp_path / "out"
    cases = [
        (tmp_path / "missing.yaml", tiny.folder, "no trial script"),
        (_write(tmp_path / "t.yaml", SCRIPT), tmp_path / "nothing", "no trained model"),
        (_write(tmp_path / "cup.yaml", {**SCRIPT, "task": "cup_on_paper", "scenes": [{
            "objects": [{"instance": "red_mug"}, {"instance": "red_paper"}],
            "steps": [["red mug", "red paper"]]}]}),
         tiny.folder, "model of task ball_in_box, not cup_on_paper"),
        (_write(tmp_path / "nomodel.yaml", SCRIPT), None, "names no model"),
        (_write(tmp_path / "crowded.yaml", {**SCRIPT, "scenes": [{
            "objects": [{"category": "ball", "count": 9}, {"instance": "blue_box"}],
            "steps": [["ball", "box"]]}]}),
         tiny.folder, "instances of 'ball'"),
    ]
    for script, model, message in cases:
        assert trial_command(script, model, out_dir=out) == 2
        err = capsys.readouterr().err
        assert message in err and err.startswith("error: ") and err.count("\n") == 1, err
        assert not out.exists()
