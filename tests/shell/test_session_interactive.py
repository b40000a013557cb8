"""The shell's session on a live scene (tiny model): one env for every step and scene, the summary
before the robot moves, a complete video written in the background, the cheap video robot invisible
to perception, and generations equal to `generate`'s on the same image."""

import cv2
import imageio.v2 as imageio
import numpy as np
import pytest

import langcompo.trial.session as session_module
import langcompo.trial.video as video_module
from langcompo.pipeline import load_image
from langcompo.segment import build_segmenter
from langcompo.sim.envs import capture_scene
from langcompo.sim.lowpoly import simplify_robot_visuals
from langcompo.trial import TrialSession, VideoConfig, load_prompt_set
from langcompo.trial.video import sim_state

pytestmark = pytest.mark.sim
SEED = 3


def _names(layout, ball: bool) -> list[str]:
    placed = (*layout.slots, *layout.distractors)
    return [p.instance.replace("_", " ") for p in placed if p.instance.endswith("ball") == ball]


def test_one_env_across_steps_and_scenes_and_a_complete_background_video(tiny, tmp_path, monkeypatch):
    made = []
    real = session_module.make_task_env

    def counting(*args, **kwargs):
        made.append(kwargs.get("render_size"))
        return real(*args, **kwargs)

    monkeypatch.setattr(session_module, "make_task_env", counting)
    monkeypatch.setattr(video_module, "make_task_env", counting)
    scene = load_prompt_set("ball_in_box").scene
    session = TrialSession(tiny, "oracle", background=True,
                           video=VideoConfig(frame_stride=4, size=96, robot_cell=0.0))
    try:
        layout = session.reset(scene, SEED)
        # a recorded state replayed on the video env renders what the live env shows
        full = session.env.render()[0].cpu().numpy()
        replayed = session.renderer.frames(layout, SEED, [sim_state(session.env)])[0]
        assert replayed.shape == full.shape and np.abs(replayed.astype(int) - full).mean() < 1
        # the clustered robot meshes change nothing the scene camera sees (the robot is hidden there)
        rgb, seg = capture_scene(session.env)
        before, after = simplify_robot_visuals(session.env, 0.01)
        assert after < before / 4
        rgb2, seg2 = capture_scene(session.env)
        assert np.array_equal(rgb, rgb2) and np.array_equal(seg, seg2)
        cheap = session.env.render()[0].cpu().numpy()
        assert cheap.shape == full.shape == (96, 96, 3) and np.abs(cheap.astype(int) - full).mean() < 8

        seen = []

        def planned(row, generation):
            # called before the robot moves: nothing has moved yet and the video does not exist
            seen.append((session.object_poses() == row.poses_before, dict(row.files),
                         len(generation.trajectory.t)))

        balls, boxes = _names(layout, True), _names(layout, False)
        out = tmp_path / "step1"
        row = session.step([balls[0], boxes[0]], out_dir=out, video=True, on_plan=planned)
        assert seen and seen[0][0] and seen[0][1]["panel"] == str(out / "panel.png") and seen[0][2] > 1
        assert row.files["video"] == str(out / "rollout.mp4")
        assert set(row.timings) == {"plan_s", "execute_s", "frames_s"}
        session.flush()
        frames = imageio.mimread(out / "rollout.mp4")
        assert len(frames) >= 10 and frames[0].shape == (96, 96, 3)  # complete and readable
        assert imageio.get_reader(out / "rollout.mp4").get_meta_data()["fps"] == pytest.approx(7.5)
        assert (out / "panel.png").is_file() and (out / "trajectory.json").is_file()

        session.step([balls[1], boxes[1]], out_dir=tmp_path / "step2", video=False)
        session.reset(scene, SEED + 1)
        session.step(["ball", "box"], out_dir=None)
        session.flush()
        assert not (tmp_path / "step2" / "rollout.mp4").exists()
    finally:
        session.close()
    assert made == [96, 96]  # one live env and one video env for three steps on two scenes
    assert len(session.scenes) == 2 and [len(s.steps) for s in session.scenes] == [2, 1]


def test_the_shell_generation_equals_generate_on_the_same_image(tiny, tmp_path):
    """The session's step (observe, segment, search, generate) gives exactly what `langcompo generate`
    (Run.generate on the image read back from a PNG) gives for the same prompts, segmenter and seed."""
    session = TrialSession(tiny, "embedded")
    try:
        layout = session.reset(load_prompt_set("ball_in_box").scene, SEED)
        image, _ = session.observe()
        prompts = [_names(layout, True)[0], _names(layout, False)[0]]
        got = {}
        row = session.step(prompts, on_plan=lambda r, generation: got.update(generation=generation))
    finally:
        session.close()
    assert row.all_found, row.error
    path = tmp_path / "scene.png"
    cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    rgb, _ = load_image(path, tuple(tiny.header["image_size"]))
    assert np.array_equal(rgb, image)
    ref = tiny.generate(rgb, prompts, build_segmenter("embedded"), seed=row.seed)
    shell = got["generation"]
    assert np.array_equal(shell.latents, ref.latents)
    assert np.array_equal(shell.trajectory.mu, ref.trajectory.mu)
    assert np.array_equal(shell.trajectory.gating, ref.trajectory.gating)
