"""The image-conditioned baselines (Sec. V-A): configs, fitting an image-dependent task, checkpoints."""

from dataclasses import replace
from functools import cache

import numpy as np
import pytest
import torch
from diffusers import DDIMScheduler, DDPMScheduler

from langcompo.errors import CheckpointError, LangcompoError
from langcompo.evaluate.baselines import (
    BASELINES,
    BaselinePolicy,
    CNMPConfig,
    CNNEncoderConfig,
    CNNFiLMConfig,
    DiffusionConfig,
    DINOFiLMConfig,
    NFMPConfig,
    baseline_config,
    train_baseline,
)
from langcompo.evaluate.baselines.cnn_film import CNNFiLMNet
from langcompo.evaluate.baselines.encoders import random_shift
from langcompo.motion import MotionConfig, MotionModel, TemporalMoE, med_cm, trajectory_poses
from langcompo.types import Trajectory

SIZE, T, K = 32, 16, 12
TINY_ENCODER = CNNEncoderConfig(image_size=SIZE, shift=2, channels=(8, 16, 16), groups=4, feature_dim=16)
TINY_MOTION = MotionConfig(gating=False, hidden=32, num_layers=2, num_frequencies=4, cond_hidden=32)
COMMON = {"batch_size": 12, "lr": 3e-3}


def tiny_config(method: str, dino_path: str = "") -> object:
    """Small, fast configs; enough steps that each method fits the 12 demonstrations below."""
    if method == "cnn_film":
        return baseline_config(method, encoder=TINY_ENCODER, motion=TINY_MOTION, max_steps=250, **COMMON)
    if method == "nfmp":  # CNN-FiLM's network on the raw scalar t
        return baseline_config(method, encoder=TINY_ENCODER, motion=replace(TINY_MOTION, num_frequencies=0),
                               max_steps=250, **COMMON)
    if method == "cnn_cnmp":
        return baseline_config(method, encoder=TINY_ENCODER, hidden=32, num_layers=2, rep_dim=32,
                               num_frequencies=4, max_steps=300, **COMMON)
    if method == "diffusion_policy":
        return baseline_config(method, encoder=TINY_ENCODER, unet_channels=(16, 32), step_embed_dim=16,
                               num_train_timesteps=50, num_inference_steps=10, max_steps=1000, **COMMON)
    return baseline_config(method, dino_path=dino_path, dino_image_size=SIZE, head_hidden=32, feature_dim=16,
                           motion=TINY_MOTION, max_steps=600, **COMMON)


def square_images(x: np.ndarray) -> np.ndarray:
    """uint8 [n, SIZE, SIZE, 3]: a bright square on a dark background, centred at x (fraction of width)."""
    images = np.full((len(x), SIZE, SIZE, 3), 30, np.uint8)
    for i, xi in enumerate(x):
        cx = round(xi * SIZE)
        images[i, 13:19, cx - 3 : cx + 3] = (230, 200, 60)
    return images


def demos(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Straight lines from a home pose to an end point whose x is set by the square's x (+- 20 cm),
    turning about z by an x-dependent angle and closing the gripper at 70 % of the way."""
    s = np.linspace(0.0, 1.0, T)[None, :, None]  # [1, T, 1]
    home = np.array([0.0, 0.0, 0.3])
    end = np.stack([-0.2 + 0.4 * x, np.full_like(x, 0.1), np.full_like(x, 0.05)], axis=-1)  # [n, 3]
    pos = home + s * (end[:, None] - home)  # [n, T, 3]
    angle = 0.5 * x[:, None] * s[..., 0]  # [n, T]
    zeros = np.zeros_like(angle)
    quat = np.stack([np.cos(angle / 2), zeros, zeros, np.sin(angle / 2)], axis=-1)
    gripper = np.where(s[..., 0] > 0.7, -1.0, 1.0) * np.ones((len(x), 1))
    return square_images(x), pos, quat, gripper


X_TRAIN = np.random.default_rng(0).permutation(np.linspace(0.15, 0.85, K))
DATA = demos(X_TRAIN)


@pytest.fixture(scope="module")
def dino_path(tmp_path_factory) -> str:
    """A tiny random DINOv2 saved like a downloaded checkpoint (no weights are fetched)."""
    from transformers import Dinov2Config, Dinov2Model

    torch.manual_seed(0)  # transformers initialises from the global RNG; only this fixture uses it
    config = Dinov2Config(hidden_size=32, num_hidden_layers=2, num_attention_heads=2, intermediate_size=64,
                          patch_size=4, image_size=SIZE)
    folder = tmp_path_factory.mktemp("dino")
    Dinov2Model(config).save_pretrained(folder)
    return str(folder)


@cache
def _trained(method: str, dino_path: str) -> BaselinePolicy:
    return train_baseline(method, *DATA, tiny_config(method, dino_path), seed=0)


@pytest.fixture(params=BASELINES)
def trained(request, dino_path) -> BaselinePolicy:
    return _trained(request.param, dino_path if request.param == "dino_film" else "")


# --- configs -------------------------------------------------------------------------------------


def test_defaults_are_pinned():
    film = baseline_config("cnn_film")
    assert isinstance(film, CNNFiLMConfig) and film.METHOD == "cnn_film"
    assert (film.encoder.image_size, film.encoder.shift, film.motion.gating, film.num_threads) == (
        64, 4, False, 1)
    assert film.motion.hidden == MotionConfig().hidden  # the proposed method's generator
    cnmp = baseline_config("cnn_cnmp")
    assert isinstance(cnmp, CNMPConfig) and (cnmp.max_context, cnmp.encoder.image_size) == (5, 64)
    dp = baseline_config("diffusion_policy")
    assert isinstance(dp, DiffusionConfig)
    assert (dp.num_train_timesteps, dp.beta_schedule, dp.num_inference_steps, dp.num_samples) == (
        100, "squaredcos_cap_v2", 10, 4)
    # epsilon-prediction ignored the image on ball_in_box (config docstring)
    assert dp.prediction_type == "sample"
    nfmp = baseline_config("nfmp")
    assert isinstance(nfmp, NFMPConfig) and nfmp.METHOD == "nfmp"
    assert nfmp.motion == replace(film.motion, num_frequencies=0)  # CNN-FiLM without the encoding of t
    assert (nfmp.encoder, nfmp.nll_beta, nfmp.max_steps) == (film.encoder, film.nll_beta, 4000)  # 81 demos
    dino = baseline_config("dino_film")
    assert isinstance(dino, DINOFiLMConfig) and (dino.dino_path, dino.dino_image_size) == ("", 224)
    assert baseline_config("cnn_film", max_steps=7).max_steps == 7


@pytest.mark.parametrize(
    "method, overrides",
    [
        ("cnn_film", {"motion": MotionConfig(gating=True)}),
        ("cnn_film", {"max_steps": 0}),
        ("nfmp", {"motion": MotionConfig(gating=False)}),  # Fourier features of t: not NFMP's field
        ("nfmp", {"motion": MotionConfig(gating=True, num_frequencies=0)}),
        ("cnn_film", {"lr": 0.0}),
        ("cnn_cnmp", {"max_context": 0}),
        ("cnn_cnmp", {"sigma_floor": 0.0}),
        ("diffusion_policy", {"num_inference_steps": 200}),
        ("diffusion_policy", {"num_samples": 1}),
        ("diffusion_policy", {"beta_schedule": "cosine"}),
        ("diffusion_policy", {"kernel_size": 4}),
        ("diffusion_policy", {"prediction_type": "v_prediction"}),
        ("dino_film", {"dino_image_size": 4}),
        ("cnn_film", {"no_such_field": 1}),
    ],
)
def test_validation_rejects_bad_values(method, overrides):
    with pytest.raises(ValueError):
        baseline_config(method, **overrides)


def test_encoder_validation_and_unknown_method():
    with pytest.raises(ValueError, match="shift"):
        CNNEncoderConfig(image_size=32, shift=16)
    with pytest.raises(ValueError, match="too small"):
        CNNEncoderConfig(image_size=8, shift=0, channels=(4, 4, 4, 4, 4))
    with pytest.raises(ValueError, match="unknown baseline"):
        baseline_config("resnet")


def test_config_round_trips_through_json_form():
    cfg = tiny_config("diffusion_policy")
    again = DiffusionConfig.from_dict(cfg.to_dict())
    assert again == cfg and isinstance(again.encoder.channels, tuple)


def test_train_rejects_another_methods_config():
    with pytest.raises(TypeError, match="CNMPConfig"):
        train_baseline("cnn_cnmp", *DATA, tiny_config("cnn_film"))
    with pytest.raises(TypeError, match="needs a CNNFiLMConfig, got NFMPConfig"):  # a subclass is not it
        train_baseline("cnn_film", *DATA, tiny_config("nfmp"))


def test_nfmp_is_a_field_over_the_raw_time_only():
    """NFMP (Grid): the CNN-FiLM network whose generator input is t alone ([T, 1], no sin / cos)."""
    net = _trained("nfmp", "")
    film = net.net.generator.moe
    assert isinstance(net.net, CNNFiLMNet) and net.name == "nfmp"
    assert film.features.shape == (T, 1) and torch.equal(film.features[:, 0], net.net.t)
    assert film.layers[0].in_features == 1


# --- fitting ----------------------------------------------------------------------------------------


def test_each_method_fits_an_image_dependent_task(trained):
    """MED on the training images well below the mean trajectory's; end x follows the square.

    The CNN methods must order two new scenes (square at 0.2 / 0.8 of the width, 0.24 m apart at
    the end). DINO-FiLM's test backbone is random, its features not smooth in the square's
    position, so it is only asked to order the two extreme training scenes (0.15 / 0.85).
    """
    images, pos, _, _ = DATA
    trajs = trained.generate_batch(images, seed=0)
    med = np.mean([med_cm(t.mu[:, :3], p) for t, p in zip(trajs, pos)])
    const = np.mean([med_cm(pos.mean(0), p) for p in pos])
    assert med < 0.5 * const, (trained.name, med, const)
    sides = np.array([0.15, 0.85]) if trained.name == "dino_film" else np.array([0.2, 0.8])
    left, right = trained.generate_batch(square_images(sides), seed=0)
    assert right.mu[-1, 0] - left.mu[-1, 0] > 0.1, (trained.name, left.mu[-1, 0], right.mu[-1, 0])


def test_outputs_are_trajectories(trained):
    traj = trained.generate(DATA[0][0], seed=3)
    assert isinstance(traj, Trajectory)
    assert traj.t.shape == (T,) and traj.mu.shape == traj.sigma.shape == (T, 7)
    assert traj.gating.shape == (T, 1) and np.all(traj.gating == 1)
    assert (traj.sigma > 0).all() and np.isfinite(traj.mu).all()
    assert np.allclose(traj.quat0, DATA[2][0, 0])
    pos, quat, grip = trajectory_poses(traj)
    assert pos.shape == (T, 3) and grip.shape == (T,)
    assert np.allclose(np.linalg.norm(quat, axis=-1), 1.0)
    assert grip[0] > 0 > grip[-1]  # opens, then closes as in the demonstrations
    assert len(trained.generate_batch(DATA[0][:3], seed=3)) == 3


def test_save_load_round_trip(trained, tmp_path):
    trained.save(tmp_path / "ckpt")
    loaded = BaselinePolicy.load(tmp_path / "ckpt")
    assert loaded.name == trained.name and loaded.config == trained.config
    a, b = trained.generate(DATA[0][1], seed=5), loaded.generate(DATA[0][1], seed=5)
    assert np.array_equal(a.mu, b.mu) and np.array_equal(a.sigma, b.sigma)


def test_out_dir_holds_metrics(tmp_path):
    policy = train_baseline("cnn_film", *DATA,
                            baseline_config("cnn_film", encoder=TINY_ENCODER, motion=TINY_MOTION,
                                                               max_steps=3), out_dir=tmp_path / "run")
    from langcompo import io

    metrics = io.read_json(tmp_path / "run" / "metrics.json")
    assert metrics["steps"] == 3 and metrics["train_seconds"] > 0 and np.isfinite(metrics["final_loss"])
    assert (tmp_path / "run" / "weights.safetensors").is_file()
    assert BaselinePolicy.load(tmp_path / "run").metrics == policy.metrics


def test_load_refuses_missing_and_foreign_folders(tmp_path):
    with pytest.raises(CheckpointError, match="no baseline checkpoint"):
        BaselinePolicy.load(tmp_path / "missing")
    module = TemporalMoE(TINY_MOTION, 1, 4, T)
    MotionModel(module).save(tmp_path / "motion")
    with pytest.raises(CheckpointError, match="'motion' checkpoint"):
        BaselinePolicy.load(tmp_path / "motion")
    # a cnn_film folder relabelled as cnn_cnmp: the kind reads fine, the config/weights do not match
    policy = train_baseline("cnn_film", *DATA,
                            baseline_config("cnn_film", encoder=TINY_ENCODER, motion=TINY_MOTION,
                                                               max_steps=1))
    policy.save(tmp_path / "film")
    config_file = tmp_path / "film" / "config.json"
    config_file.write_text(config_file.read_text().replace('"baseline_cnn_film"', '"baseline_cnn_cnmp"'))
    with pytest.raises(CheckpointError, match="does not match"):
        BaselinePolicy.load(tmp_path / "film")


# --- determinism, threads, augmentation ----------------------------------------------------------------


def test_same_seed_same_weights():
    cfg = baseline_config("cnn_film", encoder=TINY_ENCODER, motion=TINY_MOTION, max_steps=5)
    a, b, c = (train_baseline("cnn_film", *DATA, cfg, seed=s).net.state_dict() for s in (1, 1, 2))
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_training_restores_the_thread_count():
    before = torch.get_num_threads()
    train_baseline("cnn_film", *DATA, baseline_config("cnn_film", encoder=TINY_ENCODER, motion=TINY_MOTION,
                                                      max_steps=1, num_threads=1))
    assert torch.get_num_threads() == before


def test_random_shift_moves_images_by_at_most_shift():
    x = torch.zeros(64, 1, 16, 16)
    x[:, :, 8, 8] = 1.0
    out = random_shift(x, 2, torch.Generator().manual_seed(0))
    assert out.shape == x.shape
    ys, xs = np.nonzero(out[:, 0].numpy().sum(0))
    assert ys.min() >= 6 and ys.max() <= 10 and xs.min() >= 6 and xs.max() <= 10
    assert len(set(zip(ys.tolist(), xs.tolist()))) > 10  # many different offsets
    assert torch.equal(random_shift(x, 0, torch.Generator()), x)


# --- method specifics -----------------------------------------------------------------------------------


def test_diffusion_uses_diffusers_schedulers_and_seeded_sampling():
    policy = _trained("diffusion_policy", "")
    assert type(policy.net.train_scheduler) is DDPMScheduler
    assert type(policy.net.sample_scheduler) is DDIMScheduler
    assert policy.net.sample_scheduler.config.num_train_timesteps == 50
    image = DATA[0][0]
    a, b, c = policy.generate(image, seed=1), policy.generate(image, seed=1), policy.generate(image, seed=2)
    assert np.array_equal(a.mu, b.mu) and not np.array_equal(a.mu, c.mu)


def test_dino_missing_weights_say_how_to_provide_them(tmp_path):
    for path in ("", str(tmp_path / "nowhere"), str(tmp_path)):
        with pytest.raises(LangcompoError, match="save_pretrained"):
            train_baseline("dino_film", *DATA, tiny_config("dino_film", path))


def test_dino_checkpoint_rereads_the_backbone_from_its_path(dino_path, tmp_path):
    policy = _trained("dino_film", dino_path)
    assert policy.config.dino_path == dino_path
    policy.save(tmp_path / "ckpt")
    from safetensors.torch import load_file

    assert not any(k.startswith("backbone") for k in load_file(tmp_path / "ckpt" / "weights.safetensors"))
    loaded = BaselinePolicy.load(tmp_path / "ckpt")
    assert loaded.net.backbone.model is not policy.net.backbone.model
