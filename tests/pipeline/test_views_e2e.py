"""A task with a second scene camera through the whole pipeline at CI size, and through the CLI.

The task is a user's copy of ball_in_box's spec with a top view (96 x 96, the front view's 128 x
128): its demonstrations keep both views in the documented HDF5 layout, the scene model reconstructs
both from one latent per object, the states carry both views' anchors, and generation needs an
image per view (a wrong count is a one-line error, exit 2, nothing written).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
import yaml

from langcompo.data.dataset import load_dataset
from langcompo.pipeline import demo_oracle, train, with_recipe
from langcompo.pipeline.perception import ViewImage, perceive, training_masks
from langcompo.scene.data import box_centres, resize_masks
from langcompo.segment.colorize import write_png
from langcompo.sim.collect import collect
from langcompo.sim.spec import TASKS_DIR, load_task
from tests.tiny_run import TINY

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
TASK = "ball_in_box_views"
TOP = {"width": 96, "height": 96, "eye": [0.04, 0.0, 0.62], "target": [-0.01, 0.0, 0.0], "fov": 46.0}
PROMPTS = ["ball", "box"]


@pytest.fixture(scope="module")
def tasks_dir(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("tasks")
    spec = yaml.safe_load((TASKS_DIR / "ball_in_box.yaml").read_text())
    spec.update(name=TASK, views=[TOP])
    (folder / f"{TASK}.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    return folder


@pytest.fixture(scope="module")
def env_path(tasks_dir):
    old = os.environ.get("LANGCOMPO_TASKS_PATH")
    os.environ["LANGCOMPO_TASKS_PATH"] = str(tasks_dir)
    yield tasks_dir
    if old is None:
        del os.environ["LANGCOMPO_TASKS_PATH"]
    else:
        os.environ["LANGCOMPO_TASKS_PATH"] = old


@pytest.fixture(scope="module")
def trained(env_path, tmp_path_factory):
    torch.set_num_threads(1)
    tmp = tmp_path_factory.mktemp("views")
    data = tmp / "bibv.h5"
    collect(TASK, 3, "train", 0, data)
    return data, train(TASK, data, tmp / "run", with_recipe(TINY, load_task(TASK)))


def cli(*args: str, tasks: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "LANGCOMPO_TASKS_PATH": str(tasks)}
    return subprocess.run([sys.executable, str(ROOT / "cli.py"), *args], capture_output=True, text=True,
                          env=env, cwd=ROOT)


def test_the_dataset_keeps_both_views_in_its_layout(trained):
    data, _ = trained
    dataset = load_dataset(data, task=TASK)
    assert dataset.num_views == 2
    demo = dataset.demos[0]
    assert demo.image.shape == (128, 128, 3) and demo.views[0].image.shape == (96, 96, 3)
    assert demo.views[0].coarse_masks.shape == (2, 96, 96) and demo.true_masks(1).any(axis=(1, 2)).all()
    with h5py.File(data) as f:
        assert json.loads(f.attrs["views"]) == [TOP]
        assert f["demos/demo_00000/views/view_1/image"].shape == (96, 96, 3)


def test_one_latent_per_object_and_both_views_anchors_reach_the_motion_model(trained):
    data, run = trained
    scene, d_z = run.scene, run.scene.config.latent_dim
    assert scene.num_views == 2 and run.config.scene_model.num_views == 2
    assert scene.latents.shape == (3, 2, d_z)  # shared by the views
    assert run.latents.z.shape[2:] == (2, d_z + 4) and run.motion.latent_dim == d_z + 4
    size = tuple(scene.config.image_size)
    demo = load_dataset(data).demos[0]
    for v in range(2):
        view = demo.view(v)
        perceived = perceive(view.image, PROMPTS, "segmenter", demo_oracle(demo, PROMPTS, v))
        coarse = training_masks(perceived.masks)
        centres = box_centres(resize_masks(coarse, size))  # [N, 2]
        np.testing.assert_allclose(scene.train_anchors[0, :, 2 * v : 2 * v + 2].numpy(), centres, atol=1e-6)
    assert not np.allclose(scene.train_anchors[0, :, :2], scene.train_anchors[0, :, 2:])


def test_generation_searches_every_view(trained):
    data, run = trained
    demo = load_dataset(data).demos[1]
    result = run.generate(demo.image, PROMPTS, demo_oracle(demo, PROMPTS),
                          views=[ViewImage(demo.views[0].image, demo_oracle(demo, PROMPTS, 1))])
    d_z = run.scene.config.latent_dim
    assert result.trajectory.mu.shape == (run.spec.T, 7) and result.latents.shape[1:] == (2, d_z + 4)
    # a training image: the search's anchors (both views') are those the model was trained with
    np.testing.assert_allclose(result.latents[0, :, d_z:], run.scene.train_anchors[1].numpy(), atol=1e-6)
    assert len(result.views) == 1 and result.views[0][2].shape == (2, 96, 96)


def test_the_cli_generates_from_every_view_and_refuses_a_wrong_count(trained, env_path, tmp_path):
    data, run = trained
    demo = load_dataset(data).demos[0]
    front, top = tmp_path / "front.png", tmp_path / "top.png"
    write_png(front, demo.image)
    write_png(top, demo.views[0].image)
    model = str(run.folder)
    one = cli("generate", str(front), "--model", model, "--segmenter", "embedded", "--out",
              str(tmp_path / "one"), tasks=env_path)
    assert one.returncode == 2 and "trained on 2 view(s)" in one.stderr and "got 1 image" in one.stderr
    assert len(one.stderr.strip().splitlines()) == 1 and not (tmp_path / "one").exists()
    three = cli("generate", str(front), "--view", str(top), "--view", str(top), "--model", model,
                "--segmenter", "embedded", "--out", str(tmp_path / "three"), tasks=env_path)
    assert three.returncode == 2 and "got 3 image" in three.stderr and not (tmp_path / "three").exists()
    ok = cli("generate", str(front), "--view", str(top), "--model", model, "--segmenter", "embedded",
             "--out", str(tmp_path / "ok"), tasks=env_path)
    assert ok.returncode == 0, ok.stderr
    position = json.loads((tmp_path / "ok" / "trajectory.json").read_text())["position"]
    assert np.asarray(position).shape == (run.spec.T, 3)


def test_a_single_view_model_refuses_a_second_image(tmp_path):
    """The shipped ball_in_box model sees one camera: a further view is a one-line error, exit 2."""
    image = TASKS_DIR / "examples" / "ball_in_box" / "scene.png"
    model = TASKS_DIR / "models" / "ball_in_box"
    done = cli("generate", str(image), "--view", str(image), "--model", str(model), "--out",
               str(tmp_path / "out"), tasks=TASKS_DIR)
    assert done.returncode == 2 and "trained on 1 view(s)" in done.stderr and "got 2 image" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and not (tmp_path / "out").exists()


def test_execute_observes_every_view(trained, env_path):
    _, run = trained
    done = cli("execute", "--model", str(run.folder), "--seed", "100", "--segmenter", "oracle",
               tasks=env_path)
    assert done.returncode in (0, 1), done.stderr  # 1: the tiny model's episode failed
    assert f"{TASK} seed 100 (unseen):" in done.stdout
