"""The whole chain at CI size: collect, train a small model, generate, execute, bad input."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from tiny_run import TINY

from langcompo.data.dataset import load_dataset
from langcompo.errors import CheckpointError, LangcompoError
from langcompo.pipeline import (
    PipelineConfig,
    Run,
    RunPlanner,
    demo_oracle,
    load_image,
    make_task_env,
    observe_scene,
    reset_episode,
    run_episode,
    train,
    write_generation,
)
from langcompo.sim.collect import collect

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]

@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("e2e")
    data = tmp / "bib.h5"
    collect("ball_in_box", 4, "train", 0, data)
    run = train("ball_in_box", data, tmp / "run", TINY)
    return tmp, data, run


def test_run_folder_is_complete_and_reloads(trained):
    tmp, data, run = trained
    folder = tmp / "run"
    header = json.loads((folder / "run.json").read_text())
    assert header["complete"] and header["task"] == "ball_in_box" and header["demos"] == 4
    for name in ("scene/config.json", "motion/config.json", "relabel.safetensors", "figures/gating.png",
                 "figures/scene.png"):
        assert (folder / name).is_file(), name
    again = train("ball_in_box", data, folder, TINY)  # finished with the same settings: reloaded
    assert again.latents.z.shape == run.latents.z.shape and again.latents.z.shape[:1] == (4,)
    with pytest.raises(LangcompoError, match="other settings"):
        train("ball_in_box", data, folder, PipelineConfig.from_dict({**TINY.to_dict(), "seed": 3}))


def test_generate_writes_trajectory_and_figures(trained, tmp_path):
    tmp, data, run = trained
    d = load_dataset(data).demos[0]
    result = run.generate(d.image, ["ball", "box"], demo_oracle(d, ["ball", "box"]))
    T = run.spec.T
    assert result.trajectory.mu.shape == (T, 7) and (result.trajectory.sigma > 0).all()
    np.testing.assert_allclose(result.trajectory.gating.sum(1), 1.0, atol=1e-5)
    paths = write_generation(tmp_path / "gen", result, run.spec, d.image, ["ball", "box"])
    payload = json.loads(paths["trajectory.json"].read_text())
    assert len(payload["position"]) == T and payload["segments"][0]["start"] == 0
    assert sum(s["stop"] - s["start"] for s in payload["segments"]) == T
    assert cv2.imread(str(paths["panel.png"])) is not None


def test_execute_tracks_the_generated_trajectory(trained):
    _, _, run = trained
    env = make_task_env(run.spec, "unseen")
    try:
        layout = reset_episode(env, run.spec, 7, "unseen")
        ep = run_episode(env, run.spec, RunPlanner(run, "oracle"), observe_scene(env, run.spec, layout))
    finally:
        env.close()
    assert set(ep.info) >= {"success", "is_grasped"} and ep.success == bool(ep.info["success"])
    assert ep.not_found is None and ep.seconds > 0 and ep.row()["success"] == ep.success
    pos, _, _ = ep.result.poses()
    # the robot went where the trajectory said: every predicted point lies near the executed path
    gaps = np.linalg.norm(pos[:, None, :] - ep.tcp_pos[None, :, :], axis=-1).min(axis=1)  # [T]
    assert gaps.mean() < 0.02 and len(ep.tcp_pos) >= len(pos)


def test_bad_images_are_rejected_or_resized(tmp_path):
    gray = tmp_path / "gray.png"
    cv2.imwrite(str(gray), np.zeros((128, 128), np.uint8))
    with pytest.raises(LangcompoError, match="not an RGB image"):
        load_image(gray, (128, 128))
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"no image here")
    with pytest.raises(LangcompoError, match="cannot read an image"):
        load_image(junk, (128, 128))
    big = tmp_path / "big.png"
    cv2.imwrite(str(big), np.full((256, 200, 3), 90, np.uint8))
    rgb, warning = load_image(big, (128, 128))
    assert rgb.shape == (128, 128, 3) and "resized" in warning


def test_model_checks_on_load(trained, tmp_path):
    tmp, _, _ = trained
    with pytest.raises(CheckpointError, match="model of task ball_in_box, not cup_on_paper"):
        Run.load(tmp / "run", task="cup_on_paper")
    with pytest.raises(CheckpointError, match="no trained model"):
        Run.load(tmp_path / "nothing")


def test_generate_cli_bad_input_exit_2_and_no_output(trained, tmp_path):
    tmp, data, _ = trained
    img = tmp_path / "scene.png"
    cv2.imwrite(str(img), load_dataset(data).demos[0].image[..., ::-1])
    out = tmp_path / "out"
    for args, message in [
        (["generate", str(img), "--model", str(tmp_path / "missing"), "--out", str(out)], "no trained model"),
        (["generate", str(tmp_path / "none.png"), "--model", str(tmp / "run"), "--out", str(out)],
         "no image at"),
        (["generate", str(img), "--model", str(tmp / "run"), "--segmenter", "oracle", "--out",
          str(out)], "oracle"),
    ]:
        r = subprocess.run([sys.executable, str(ROOT / "cli.py"), *args], capture_output=True, text=True,
                           timeout=300)
        assert r.returncode == 2, r.stderr
        assert message in r.stderr and r.stderr.strip().count("\n") == 0
        assert not out.exists()


def test_shipped_model_runs_the_demo(tmp_path):
    from langcompo.pipeline import SHIPPED, run_demo

    run = Run.load(SHIPPED, task="ball_in_box")
    assert run.header["demos"] == 20 and run.latents.z.shape[:2] == (20, 8)  # relabeled with the default L
    report = run_demo(tmp_path / "demo")
    for name in ("panel.png", "trajectory.json", "trajectory.npz", "colorized.png"):
        assert (tmp_path / "demo" / name).is_file()
    assert report["success"], report


def test_unmatched_prompt_fails_its_episode_in_a_batch_and_raises_alone(trained):
    from langcompo.pipeline import execute_many
    from langcompo.segment.base import PromptNotFoundError

    _, _, run = trained
    report = execute_many(run, [0, 1], "unseen", ["purple ball", "box"], "oracle")  # no purple ball is unseen
    assert report["successes"] == 0 and all("purple ball" in r["not_found"] for r in report["episodes"])
    with pytest.raises(PromptNotFoundError, match="purple ball"):
        execute_many(run, [0], "unseen", ["purple ball", "box"], "oracle")


def test_generate_cli_on_the_shipped_model_uses_the_text_segmenter(tmp_path):
    from langcompo.pipeline import EXAMPLE, SHIPPED

    out = tmp_path / "gen"
    r = subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), "generate", str(EXAMPLE / "scene.png"), "--prompt", "ball",
         "--prompt", "box",
         "--model", str(SHIPPED), "--out", str(out), "--json"],
        capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    payload = json.loads(r.stdout)
    assert payload["prompts"] == ["ball", "box"] and len(payload["position"]) == Run.load(SHIPPED).spec.T
    assert (out / "panel.png").is_file() and (out / "mask_0_ball.png").is_file()
