"""``langcompo diagnose``: the shared measures, one episode's record on made-up data, the summary, bad
input as one line, and the command on the shipped ball_in_box run."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from langcompo.app import main
from langcompo.evaluate.diagnose import SceneTruth, grasp_yaw, measure, quat_yaw, summarize, wrap_angle
from langcompo.evaluate.metrics import first_closed_step, mask_iou
from langcompo.pipeline import Episode, Perceived

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "tasks" / "models" / "ball_in_box"


def _wxyz(r: Rotation) -> np.ndarray:
    x, y, z, w = r.as_quat()
    return np.array([w, x, y, z])


def test_mask_iou_counts_overlap_over_union_and_empty_masks_agree():
    a = np.zeros((4, 6), bool)
    b = np.zeros((4, 6), bool)
    a[:2, :3] = True  # 6 pixels
    b[1:3, :3] = True  # 6 pixels, 3 shared
    assert mask_iou(a, b) == pytest.approx(3 / 9)
    assert mask_iou(a, a) == 1.0 and mask_iou(a, ~a) == 0.0
    assert mask_iou(np.zeros((2, 2, 2), bool), np.zeros((2, 2, 2), bool)) == 1.0  # volumes too
    with pytest.raises(ValueError, match="different shapes"):
        mask_iou(a, b[:, :5])


def test_first_closed_step_is_where_the_gripper_first_closes():
    assert first_closed_step(np.array([1.0, 0.7, 0.2, -0.3, -1.0, 1.0])) == 3
    assert first_closed_step(np.array([-1.0, -1.0, 1.0])) == 0  # closed from the start (wall_avoidance)
    assert first_closed_step(np.ones(5)) is None
    assert first_closed_step(np.array([1.0, 0.0])) == 1  # at the threshold counts as closed
    assert first_closed_step(np.array([0.9, 0.6, 0.4]), threshold=0.5) == 2
    assert first_closed_step(np.zeros(0)) is None


def test_yaws_of_a_turned_cube_and_a_top_down_grasp_agree_modulo_90():
    for deg in (-44.0, -10.0, 0.0, 30.0, 44.0):
        cube = _wxyz(Rotation.from_euler("z", deg, degrees=True))
        assert quat_yaw(cube) == pytest.approx(deg)
        for extra in (0.0, 90.0, 180.0):  # a TCP pointing down, closing turned like the cube or more
            down = Rotation.from_euler("x", 180, degrees=True)
            tcp = _wxyz(Rotation.from_euler("z", deg + extra, degrees=True) * down)
            assert abs(wrap_angle(grasp_yaw(tcp) - quat_yaw(cube), 90.0)) < 1e-6
    assert wrap_angle(46.0, 90.0) == -44.0 and wrap_angle(-45.0, 90.0) == -45.0
    assert wrap_angle(89.0, 90.0) == -1.0


@dataclass
class _Generated:
    """A 2-D generation reduced to what :func:`measure` reads."""

    perceived: Perceived
    model_masks: np.ndarray  # float [N, H, W]
    pos: np.ndarray
    quat: np.ndarray
    grip: np.ndarray

    def poses(self):
        return self.pos, self.quat, self.grip


def _scene() -> tuple[SceneTruth, _Generated]:
    """A two-slot scene (a cube to pick, a box) and a generation that grasps 1 cm off in x, 2 cm high,
    turned 10 degrees from the cube, and ends 3 cm off the box in y."""
    truth_masks = np.zeros((2, 8, 8), bool)
    truth_masks[0, :4, :4] = True
    truth_masks[1, 4:, 4:] = True
    cube_yaw = 20.0
    truth = SceneTruth(["cube", "box"], truth_masks, np.array([[0.1, -0.1, 0.02], [0.0, 0.1, 0.0]]), 0,
                       cube_yaw, 90.0, np.array([0.0, 0.1, 0.0]))
    T = 6
    pos = np.zeros((T, 3))
    pos[2:] = [0.11, -0.1, 0.04]  # the grasp, from step 2 on
    pos[-1] = [0.0, 0.13, 0.2]
    down = _wxyz(Rotation.from_euler("z", cube_yaw + 10.0 + 90.0, degrees=True)
                 * Rotation.from_euler("x", 180, degrees=True))
    quat = np.repeat(down[None], T, axis=0)
    grip = np.array([1.0, 1.0, -1.0, -1.0, -1.0, 1.0])
    seg_masks = np.zeros((2, 4, 4), bool)  # at half the truth's size: measured after resizing
    seg_masks[0, :2, :2] = True  # the cube's quarter: IoU 1 once resized
    seg_masks[1, :, :] = True  # the whole image: IoU 16 / 64
    perceived = Perceived(np.zeros((4, 4, 3), np.float32), seg_masks, np.zeros((4, 4, 3), np.uint8))
    model = truth_masks.astype(np.float32) * 0.9
    model[1] = 0.0  # the search missed the box
    return truth, _Generated(perceived, model, pos, quat, grip)


def test_a_record_measures_masks_grasp_yaw_and_goal_against_the_scene():
    truth, generated = _scene()
    episode = Episode(7, ["cube", "box"], False, 1.5, info={"is_placed": False}, result=generated)
    record = measure(episode, truth, segmented=True)
    assert record["seed"] == 7 and record["success"] is False and record["is_placed"] is False
    assert record["segment_iou"] == {"cube": 1.0, "box": 0.25}
    assert record["model_iou"] == {"cube": 1.0, "box": 0.0}
    assert record["grasp_step"] == 2
    assert record["grasp_offset_cm"] == pytest.approx([1.0, 0.0, 2.0])
    assert record["grasp_xy_cm"] == pytest.approx(1.0) and record["grasp_z_cm"] == pytest.approx(2.0)
    assert record["grasp_yaw_error_deg"] == pytest.approx(10.0)
    assert record["goal_xy_cm"] == pytest.approx(3.0)
    assert measure(episode, truth, segmented=False)["segment_iou"] is None  # the oracle's masks are the truth
    json.dumps(record)  # what --json writes


def test_what_does_not_apply_is_none():
    truth, generated = _scene()
    ball = SceneTruth(truth.slots, truth.masks, truth.positions, truth.pick, None, None, truth.target)
    record = measure(Episode(1, [], True, 1.0, result=generated), ball, segmented=True)
    assert record["grasp_yaw_error_deg"] is None and record["grasp_xy_cm"] is not None  # a ball has no yaw
    walls = SceneTruth(truth.slots, truth.masks, truth.positions, None, None, None, truth.target)
    record = measure(Episode(1, [], True, 1.0, result=generated), walls, segmented=True)
    assert record["grasp_xy_cm"] is None and record["goal_xy_cm"] is not None  # nothing to pick
    record = measure(Episode(2, ["cube", "box"], False, 0.1, not_found="'box' matched nothing"), truth, True)
    assert record["not_found"] and record["segment_iou"] is None and record["goal_xy_cm"] is None


def test_the_summary_is_mean_and_std_over_the_episodes_that_have_each_measure():
    truth, generated = _scene()
    records = [measure(Episode(s, [], s == 0, 1.0, result=generated), truth, True) for s in range(2)]
    records.append(measure(Episode(2, [], False, 0.1, not_found="x"), truth, True))
    records[1]["grasp_xy_cm"] = 3.0
    summary = summarize(records)
    assert summary["episodes"] == 3 and summary["successes"] == 1 and summary["not_found"] == 1
    assert summary["success_rate"] == pytest.approx(1 / 3)
    assert summary["grasp_xy_cm"] == {"mean": pytest.approx(2.0), "std": pytest.approx(1.0), "n": 2}
    assert summary["segment_iou"]["box"]["mean"] == pytest.approx(0.25)
    assert summary["goal_xy_cm"]["n"] == 2


def _run(args: list[str], capsys) -> tuple[int, str]:
    with pytest.raises(SystemExit) as info:
        main(args)
    captured = capsys.readouterr()
    return info.value.code, captured.out + captured.err


@pytest.mark.parametrize(("extra", "message"), [
    (["--episodes", "0"], "--episodes must be at least 1"),
    (["--split", "test"], "unknown --split 'test'"),
    (["--segmenter", "nosuch"], "unknown segmenter 'nosuch'"),
    (["--instances", "missing.yaml"], "instance file missing.yaml not found"),
    (["--json", "."], "is a folder"),
])
def test_bad_options_are_one_line_and_exit_2(extra, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, output = _run(["diagnose", str(MODEL), *extra], capsys)
    assert code == 2 and output.startswith("error: ") and message in output, output
    assert len(output.strip().splitlines()) == 1
    assert not any(tmp_path.iterdir())


def test_a_missing_run_is_one_line_and_exit_2(capsys, tmp_path):
    code, output = _run(["diagnose", str(tmp_path / "nope"), "--episodes", "1"], capsys)
    assert code == 2 and output.startswith("error: no trained model at")
    assert len(output.strip().splitlines()) == 1


@pytest.mark.sim  # about 20 s on a 2-core CPU: ManiSkill renders the scene and runs the episode
def test_diagnose_the_shipped_run_with_the_embedded_segmenter(tmp_path, capsys):
    """One unseen scene of the shipped ball_in_box run: the table, the summary and the JSON records."""
    path = tmp_path / "diagnosis.json"
    code, output = _run(["diagnose", str(MODEL), "--episodes", "1", "--segmenter", "embedded",
                         "--json", str(path)], capsys)
    assert code in (0, None), output
    assert "success" in output and "grasp xy error (cm)" in output and "segmenter IoU ball" in output
    data = json.loads(path.read_text())
    assert data["task"] == "ball_in_box" and data["segmenter"] == "embedded"
    (record,) = data["episodes"]
    assert record["seed"] == 100 and set(record["segment_iou"]) == {"ball", "box"}
    assert record["segment_iou"]["ball"] > 0.5 and record["model_iou"]["box"] > 0.5
    assert record["grasp_xy_cm"] < 3.0 and record["goal_xy_cm"] < 5.0  # the shipped run grasps the ball
    assert record["grasp_yaw_error_deg"] is None  # a ball has no yaw
