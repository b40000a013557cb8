"""The temporal MoE module (Eq. (4)-(9)), training mechanics, and the checkpoint round trip."""

import json
import threading
import time
from dataclasses import replace

import numpy as np
import pytest
import torch
from torch.nn import functional as F

from langcompo.errors import CheckpointError
from langcompo.motion import (
    MotionConfig,
    MotionModel,
    MotionTrainConfig,
    TemporalMoE,
    convex_mixes,
    proximity_scores,
    train_motion_model,
)
from langcompo.motion.synthetic import SyntheticTask
from langcompo.motion.training import input_noise_scales

SMALL = MotionConfig(hidden=32, num_layers=2, num_frequencies=4, cond_hidden=16, num_score_basis=6)


@pytest.fixture(scope="module")
def data():
    return SyntheticTask.create(0).sample(6, 2, np.random.default_rng(0))


def make_module(config: MotionConfig = SMALL, seed: int = 0) -> TemporalMoE:
    module = TemporalMoE(config, num_objects=2, latent_dim=8, num_steps=20)
    module.reset_parameters(torch.Generator().manual_seed(seed))
    with torch.no_grad():  # non-trivial FiLM outputs and gating, so the checks below can fail
        for p in module.parameters():
            p.add_(0.3 * torch.randn(p.shape, generator=torch.Generator().manual_seed(seed + 1)))
    return module


def test_forward_shapes_and_gating_is_a_distribution():
    module = make_module()
    mu, sigma, w = module(torch.randn(5, 2, 8))
    assert mu.shape == sigma.shape == (5, 20, 7) and w.shape == (5, 20, 2)
    assert torch.allclose(w.sum(-1), torch.ones(5, 20))
    assert (sigma >= SMALL.sigma_floor).all()
    assert w.std(dim=1).max() > 1e-3  # varies over time


def test_generator_applies_film_to_weights_and_bias_as_eq_8():
    module = make_module()
    z = torch.randn(3, 2, 8)
    film, pool, w = module.conditioning(z)
    assert torch.equal(pool, w)  # with gating the objects are the sources, pooled by w
    h = module.features.expand(3, 20, -1)
    per_object = module.film_net(z).reshape(3, 2, 2, SMALL.num_layers, SMALL.hidden)
    for l, layer in enumerate(module.layers):
        gamma, beta = module.film_at(film, pool, l)  # [B, T, H]
        # Eq. (9): the pooled gamma and beta are the w-weighted sums of the per-object ones
        ref = (w[..., None, None] * per_object[:, None, :, :, l]).sum(2)  # [B, T, 2, H]
        assert torch.allclose(gamma, 1 + ref[:, :, 0], atol=1e-5)
        assert torch.allclose(beta, ref[:, :, 1], atol=1e-5)
        w_mod = gamma[..., None] * layer.weight  # [B, T, H, in]: gamma * w
        b_mod = gamma * layer.bias + beta  # gamma * b + beta
        h = F.silu(torch.einsum("btoi,bti->bto", w_mod, h) + b_mod)
    mu_ref = module.head(h)[..., :7]
    assert torch.allclose(module(z)[0], mu_ref, atol=1e-5)


def test_masked_object_gets_no_weight_and_no_influence():
    module = make_module(MotionConfig(**{**SMALL.to_dict(), "latent_scores": True}))
    z = torch.randn(4, 2, 8)
    z_other = z.clone()
    z_other[:, 1] = torch.randn(4, 8)
    keep = torch.tensor([[True, False]] * 4)
    mu, _, w = module(z, keep)
    assert torch.all(w[..., 1] == 0)
    assert torch.allclose(mu, module(z_other, keep)[0])
    assert not torch.allclose(mu, module(z_other)[0])  # without the mask object 1 does matter


def test_scene_independent_scores_give_the_same_gating_in_every_scene():
    module = make_module()
    _, _, w = module(torch.randn(4, 2, 8))
    assert torch.allclose(w, w[:1].expand_as(w))


def test_without_gating_film_is_constant_over_time():
    module = make_module(MotionConfig(**{**SMALL.to_dict(), "gating": False}))
    film, pool, w = module.conditioning(torch.randn(3, 2, 8))
    for l in range(SMALL.num_layers):
        gamma, beta = module.film_at(film, pool, l)
        assert torch.allclose(gamma, gamma[:, :1].expand_as(gamma))
        assert torch.allclose(beta, beta[:, :1].expand_as(beta))
        assert not torch.allclose(gamma, torch.ones_like(gamma))
    assert torch.allclose(w, torch.full_like(w, 0.5))
    assert not hasattr(module, "score_net") and not hasattr(module, "score_coeffs")


def test_training_lowers_the_nll_and_uses_a_validation_split(data):
    cfg = MotionTrainConfig(model=SMALL, max_steps=300, eval_every=50)
    model = train_motion_model(data.latents, data.tcp_pos, data.tcp_quat, data.gripper, cfg, seed=0)
    m = model.metrics
    assert m["train_nll"] < m["initial_train_nll"] - 1.0
    assert len(m["val_demos"]) == 1 and m["num_train_demos"] == 5
    assert m["val_nll"] == min(h["val_nll"] for h in m["history"] if h["step"] > 0.3 * 300)


def test_training_is_deterministic_for_a_seed(data):
    cfg = MotionTrainConfig(model=SMALL, max_steps=20, eval_every=10)
    args = (data.latents, data.tcp_pos, data.tcp_quat, data.gripper, cfg)
    z = data.latents.z[0, 0]
    a, b, c = (train_motion_model(*args, seed=s).generate(z).mu for s in (3, 3, 4))
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_training_rejects_misaligned_trajectories(data):
    with pytest.raises(ValueError, match="time-aligned"):
        train_motion_model(data.latents, data.tcp_pos, data.tcp_quat[:, :-1], data.gripper,
                           MotionTrainConfig(model=SMALL, max_steps=1))


def test_save_load_round_trip_gives_identical_outputs(tmp_path, data):
    cfg = MotionTrainConfig(model=SMALL, max_steps=20, eval_every=10)
    model = train_motion_model(data.latents, data.tcp_pos, data.tcp_quat, data.gripper, cfg,
                               tmp_path / "m", seed=1)
    loaded = MotionModel.load(tmp_path / "m")
    z = data.latents.z[2, 1]
    a, b = model.generate(z), loaded.generate(z)
    for name in ("t", "mu", "sigma", "gating", "quat0"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert loaded.config == SMALL and loaded.metrics["steps"] == model.metrics["steps"]
    assert json.loads((tmp_path / "m" / "config.json").read_text())["kind"] == "motion"


def test_load_reports_wrong_or_broken_checkpoints(tmp_path, data):
    with pytest.raises(CheckpointError, match="no checkpoint"):
        MotionModel.load(tmp_path / "missing")
    model = MotionModel(make_module())
    model.save(tmp_path / "m")
    header = json.loads((tmp_path / "m" / "config.json").read_text())
    (tmp_path / "m" / "config.json").write_text(json.dumps({**header, "kind": "scene"}))
    with pytest.raises(CheckpointError, match="expected 'motion'"):
        MotionModel.load(tmp_path / "m")
    (tmp_path / "m" / "config.json").write_text(json.dumps({**header,
                                                            "meta": {**header["meta"], "latent_dim": 5}}))
    with pytest.raises(CheckpointError, match="does not match"):
        MotionModel.load(tmp_path / "m")


def test_generate_checks_latent_shape():
    model = MotionModel(make_module())
    with pytest.raises(ValueError, match="latents must be"):
        model.generate(np.zeros((3, 8)))
    traj = model.generate(np.zeros((2, 8)))
    assert traj.mu.shape == (20, 7) and traj.gating.shape == (20, 2) and traj.t[-1] == 1.0


def test_latents_are_scaled_per_object_not_per_dimension():
    """A dimension the candidates barely move along keeps its small weight after normalisation."""
    module = TemporalMoE(SMALL, num_objects=2, latent_dim=8, num_steps=20)
    rng = np.random.default_rng(0)
    z = rng.normal(size=(50, 2, 8)) * np.r_[np.ones(7), 1e-4]  # last dimension: jitter only
    module.set_statistics(rng.normal(size=(100, 7)), z, np.array([1.0, 0, 0, 0]))
    zn = module.normalize_latents(torch.as_tensor(z, dtype=torch.float32)).numpy()
    assert np.allclose(zn.mean(0), 0, atol=1e-5)
    assert zn[..., 7].std() < 1e-3 and 0.5 < zn[..., :7].std() < 1.5


def test_proximity_scores_favour_the_object_the_gripper_is_near():
    object_pos = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])  # [K=1, N=2, 3]
    tcp = np.linspace([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 11)[None]  # [1, T=11, 3], from object 0 to 1
    scores = proximity_scores(tcp, object_pos, scale=0.5)
    assert scores.shape == (11, 2)
    assert scores[0, 0] > scores[0, 1] and scores[-1, 1] > scores[-1, 0]
    np.testing.assert_allclose(scores[0], [0.0, -2.0])


def test_init_scores_start_the_gating_at_the_prior_and_check_shapes():
    module = TemporalMoE(SMALL, num_objects=2, latent_dim=8, num_steps=20)
    module.reset_parameters(torch.Generator().manual_seed(0))
    prior = np.where(np.arange(20)[:, None] < 10, [4.0, -4.0], [-4.0, 4.0])  # object 0 first, then 1
    module.init_scores(prior)
    _, _, w = module(torch.zeros(1, 2, 8))
    assert (w[0, :7, 0] > 0.9).all() and (w[0, 13:, 1] > 0.9).all()
    with pytest.raises(ValueError, match=r"\[20, 2\]"):
        module.init_scores(prior[:5])
    with pytest.raises(ValueError, match="time-only scores"):
        TemporalMoE(MotionConfig(gating=False), 2, 8, 20).init_scores(prior)


def test_proximity_prior_breaks_the_tie_when_both_latents_identify_the_demo(data):
    """With as few demonstrations as latents per object, either object's latent can explain every
    phase; started at the proximity prior, the gating keeps the ball for the grasp and the box for
    the release (the synthetic task's phases)."""
    few = SyntheticTask.create(0).sample(4, 2, np.random.default_rng(1))
    cfg = MotionTrainConfig(model=SMALL, max_steps=300, val_fraction=0.0)
    prior = proximity_scores(few.tcp_pos, few.object_pos, 0.05)
    model = train_motion_model(few.latents, few.tcp_pos, few.tcp_quat, few.gripper, cfg, seed=0,
                               initial_scores=prior)
    w = model.generate(few.latents.z[0, 0]).gating  # [T, 2]
    grasp, release = int(few.phases[2]), int(few.phases[6])
    assert w[grasp, 0] > 0.9 and w[release, 1] > 0.9
    uniform = train_motion_model(few.latents, few.tcp_pos, few.tcp_quat, few.gripper, cfg, seed=0)
    assert uniform.generate(few.latents.z[0, 0]).gating[grasp, 0] < 0.9  # the tie, left to chance


def test_convex_mixes_keep_the_demos_and_add_convex_combinations(data):
    lat, pos, quat, grip = convex_mixes(data.latents, data.tcp_pos, data.tcp_quat, data.gripper,
                                        count=10, seed=0)
    K = len(data.tcp_pos)
    assert lat.z.shape == (K + 10, *data.latents.z.shape[1:]) and pos.shape == (K + 10,
                                                                                *data.tcp_pos.shape[1:])
    np.testing.assert_array_equal(lat.z[:K], data.latents.z)
    np.testing.assert_array_equal(pos[:K], data.tcp_pos)
    lo, hi = data.tcp_pos.min(axis=0), data.tcp_pos.max(axis=0)  # [T, 3]
    assert ((pos[K:] >= lo - 1e-9) & (pos[K:] <= hi + 1e-9)).all()
    assert not np.allclose(pos[K:], pos[K:].mean(axis=0))  # the mixes differ
    np.testing.assert_allclose(np.linalg.norm(quat, axis=-1), 1.0, atol=1e-9)
    agree = (data.gripper == data.gripper[:1]).all(axis=0)  # [T] steps where every demo agrees
    assert set(np.unique(grip)) <= {1.0, -1.0} and (grip[K:, agree] == data.gripper[0, agree]).all()
    again = convex_mixes(data.latents, data.tcp_pos, data.tcp_quat, data.gripper, count=10, seed=0)[1]
    other = convex_mixes(data.latents, data.tcp_pos, data.tcp_quat, data.gripper, count=10, seed=1)[1]
    assert np.array_equal(pos, again) and not np.allclose(pos, other)


@pytest.mark.parametrize(("read_from", "read_to"), [((6,), ()), ((6, 0), ()), ((6, 0), (8, 3))])
def test_read_from_ignores_the_skipped_numbers_of_each_state(tmp_path, data, read_from, read_to):
    """With read_from (and read_to) the skipped numbers of a state (an anchored model's z_i, an
    object's mask features) cannot move the trajectory, the read ones do, per slot; the choice
    survives the checkpoint."""
    model_config = replace(SMALL, read_from=read_from, read_to=read_to)
    cfg = MotionTrainConfig(model=model_config, max_steps=20, eval_every=10)
    train_motion_model(data.latents, data.tcp_pos, data.tcp_quat, data.gripper, cfg, tmp_path / "m")
    model = MotionModel.load(tmp_path / "m")
    assert (model.config.read_from, model.config.read_to) == (read_from, read_to)
    z = data.latents.z[0, 0]  # [N, 8]
    base = model.generate(z).mu

    def moved(slot: int, dims: slice) -> float:
        shifted = z.copy()
        shifted[slot, dims] += 5.0
        return float(np.abs(model.generate(shifted).mu - base).max())

    assert moved(0, slice(0, 6)) == 0.0  # slot 0 is read from number 6 on
    assert moved(0, slice(6, 8)) > 1e-3
    if read_to:  # slot 1 reads numbers 0-2 alone
        assert moved(1, slice(0, 3)) > 1e-3 and moved(1, slice(3, 8)) == 0.0
    elif read_from == (6, 0):
        assert moved(1, slice(0, 6)) > 1e-3  # slot 1 is read whole
    else:
        assert moved(1, slice(0, 6)) == 0.0


def test_training_on_other_skipped_numbers_gives_the_same_weights(data):
    """The pipeline trains a motion model that reads no latent on the anchors after zeros, beside the
    scene model, instead of on the trained states: the numbers it skips must not reach its weights,
    input noise on the read ones included."""
    cfg = MotionTrainConfig(model=replace(SMALL, read_from=(6,)), max_steps=30, eval_every=10,
                            input_noise=0.5, noise_from=(7,))
    zeroed = replace(data.latents, z=data.latents.z.copy())
    zeroed.z[..., :6] = 0.0
    a = train_motion_model(data.latents, data.tcp_pos, data.tcp_quat, data.gripper, cfg, seed=2)
    b = train_motion_model(zeroed, data.tcp_pos, data.tcp_quat, data.gripper, cfg, seed=2)
    weights = [k for k in a.module.state_dict() if k != "latent_mean"]
    assert all(torch.equal(a.module.state_dict()[k], b.module.state_dict()[k]) for k in weights)
    z = data.latents.z[3, 0]
    assert np.array_equal(a.generate(z).mu, b.generate(z).mu)


def test_motion_training_stops_when_asked_and_saves_nothing(tmp_path, data):
    stop = threading.Event()
    stop.set()
    with pytest.raises(InterruptedError):
        train_motion_model(data.latents, data.tcp_pos, data.tcp_quat, data.gripper,
                           MotionTrainConfig(model=SMALL, max_steps=30), tmp_path / "m", stop=stop)
    assert not (tmp_path / "m").exists()


def test_read_from_is_checked_and_absent_from_the_papers_config():
    assert not {"read_from", "read_to"} & set(MotionConfig().to_dict())  # earlier config.json load unchanged
    assert MotionConfig.from_dict({**MotionConfig().to_dict(), "read_from": [8]}).read_from == (8,)
    with pytest.raises(ValueError, match="read_from must be >= 0"):
        MotionConfig(read_from=(-1,))
    with pytest.raises(ValueError, match="leave nothing"):
        TemporalMoE(replace(SMALL, read_from=(8,)), num_objects=2, latent_dim=8, num_steps=20)
    with pytest.raises(ValueError, match="reach past it"):
        TemporalMoE(replace(SMALL, read_to=(9,)), num_objects=2, latent_dim=8, num_steps=20)
    with pytest.raises(ValueError, match=r"read_to must end after read_from, got \(6,\) .. \(8, 6\)"):
        MotionConfig(read_from=(6,), read_to=(8, 6))
    with pytest.raises(ValueError, match="read_to must be >= 1"):
        MotionConfig(read_to=(0,))
    with pytest.raises(ValueError, match="1 or 2 entries"):
        TemporalMoE(replace(SMALL, read_from=(1, 2, 3)), num_objects=2, latent_dim=8, num_steps=20)
    # the normalisation scale of an object comes from the numbers it reads
    module = TemporalMoE(replace(SMALL, read_from=(6,)), num_objects=2, latent_dim=8, num_steps=20)
    rng = np.random.default_rng(0)
    z = rng.normal(size=(50, 2, 8)) * np.r_[100 * np.ones(6), 1, 1]
    module.set_statistics(rng.normal(size=(100, 7)), z, np.array([1.0, 0, 0, 0]))
    zn = module.normalize_latents(torch.as_tensor(z, dtype=torch.float32)).numpy()
    assert np.all(zn[..., :6] == 0) and 0.5 < zn[..., 6:].std() < 1.5


def test_input_noise_falls_on_the_numbers_from_noise_from_on():
    """Its std is input_noise times each noised number's spread over the pairs, per slot."""
    z = torch.randn(40, 2, 8, generator=torch.Generator().manual_seed(0)) * torch.arange(1.0, 9.0)
    scales = input_noise_scales(MotionTrainConfig(input_noise=0.5, noise_from=(6, 3)), z)  # [N, d]
    assert scales.shape == (2, 8)
    assert torch.all(scales[0, :6] == 0) and torch.all(scales[1, :3] == 0)
    torch.testing.assert_close(scales[0, 6:], 0.5 * z[:, 0, 6:].std(dim=0, unbiased=False))
    torch.testing.assert_close(scales[1, 3:], 0.5 * z[:, 1, 3:].std(dim=0, unbiased=False))
    assert input_noise_scales(MotionTrainConfig(), z) is None


def test_input_noise_changes_training_only_when_asked(data):
    """Without noise a model trains as before (the seed's draws unchanged); with it, differently, and
    the option is checked and absent from older configs' JSON form."""
    cfg = MotionTrainConfig(model=SMALL, max_steps=20, eval_every=10, val_fraction=0.0)
    z = data.latents.z[0, 0]

    def trained(config: MotionTrainConfig) -> np.ndarray:
        model = train_motion_model(data.latents, data.tcp_pos, data.tcp_quat, data.gripper, config)
        return model.generate(z).mu

    plain = trained(cfg)
    np.testing.assert_array_equal(trained(replace(cfg, noise_from=(4,))), plain)  # no noise: from unused
    assert not np.allclose(trained(replace(cfg, input_noise=0.5, noise_from=(4,))), plain)
    assert "input_noise" not in cfg.to_dict() and "noise_from" not in cfg.to_dict()
    noisy = replace(cfg, input_noise=0.5, noise_from=(4,))
    assert MotionTrainConfig.from_dict(noisy.to_dict()) == noisy
    with pytest.raises(ValueError, match="input_noise needs noise_from"):
        MotionTrainConfig(input_noise=0.5)
    with pytest.raises(ValueError, match="input_noise must be >= 0"):
        MotionTrainConfig(input_noise=-1.0, noise_from=(4,))


def test_members_give_the_moments_of_their_mixture_and_round_trip(tmp_path, data):
    """Two members: member 0 is the single model of the same seed, the ensemble's mu and sigma are
    the mixture's moments of the members' own, and the checkpoint keeps both members."""
    cfg = MotionTrainConfig(model=SMALL, max_steps=20, eval_every=10)
    args = (data.latents, data.tcp_pos, data.tcp_quat, data.gripper)
    single = train_motion_model(*args, cfg, seed=2)
    pair = train_motion_model(*args, replace(cfg, members=2), tmp_path / "m", seed=2)
    assert len(pair.members) == 2 and len(pair.metrics["members"]) == 2
    assert pair.metrics["val_med_cm"] == pytest.approx(
        np.mean([m["val_med_cm"] for m in pair.metrics["members"]]))
    z = data.latents.z[:3, 0]  # [3, N, d_z]
    parts = [MotionModel(m).generate_batch(z) for m in pair.members]
    np.testing.assert_array_equal(parts[0][0], single.generate_batch(z)[0])
    assert not np.allclose(parts[0][0], parts[1][0])  # the second member has its own seed
    mu, sigma, w = pair.generate_batch(z)
    np.testing.assert_allclose(mu, (parts[0][0] + parts[1][0]) / 2, atol=1e-6)
    second = np.mean([p[1].astype(np.float64) ** 2 + p[0].astype(np.float64) ** 2 for p in parts], axis=0)
    np.testing.assert_allclose(sigma, np.sqrt(second - mu.astype(np.float64) ** 2), rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(w, (parts[0][2] + parts[1][2]) / 2, atol=1e-6)
    assert (sigma >= np.minimum(parts[0][1], parts[1][1]) - 1e-6).all()  # spread between members adds
    loaded = MotionModel.load(tmp_path / "m")
    assert len(loaded.members) == 2
    np.testing.assert_array_equal(loaded.generate(z[0]).mu, pair.generate(z[0]).mu)
    assert "members" not in cfg.to_dict() and MotionTrainConfig.from_dict(
        replace(cfg, members=2).to_dict()).members == 2
    with pytest.raises(ValueError, match="members must be >= 1"):
        MotionTrainConfig(members=0)


def test_load_rejects_an_ensemble_with_a_member_missing_or_extra(tmp_path):
    MotionModel([make_module(seed=0), make_module(seed=1)]).save(tmp_path / "m")
    header = json.loads((tmp_path / "m" / "config.json").read_text())
    for count in (1, 3):
        (tmp_path / "m" / "config.json").write_text(
            json.dumps({**header, "meta": {**header["meta"], "num_members": count}}))
        with pytest.raises(CheckpointError, match="does not match"):
            MotionModel.load(tmp_path / "m")
    with pytest.raises(ValueError, match="share configuration"):
        MotionModel([make_module(), make_module(replace(SMALL, hidden=16))])


def test_a_failing_member_stops_the_others_training(monkeypatch, data):
    """Members train on threads: when one fails, the others stop at their next step, and the error is
    raised (here the other member would run 100000 steps, several minutes)."""
    from langcompo.motion import training

    real = training._train_member

    def flaky(*args, **kwargs):
        if args[6] != 5:  # the seed: member 1's
            raise RuntimeError("member failed")
        return real(*args, **kwargs)

    monkeypatch.setattr(training, "_train_member", flaky)
    cfg = MotionTrainConfig(model=SMALL, max_steps=100_000, eval_every=100_000, members=2, val_fraction=0.0)
    start = time.perf_counter()
    with pytest.raises(RuntimeError, match="member failed"):
        train_motion_model(data.latents, data.tcp_pos, data.tcp_quat, data.gripper, cfg, seed=5)
    assert time.perf_counter() - start < 30
