"""The embedded backend: FiLM U-Net shape, decision rule, checkpoints, training and resume."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch

from langcompo.errors import CheckpointError
from langcompo.segment import build_segmenter, segment_to_dir
from langcompo.segment.embedded import (
    EmbeddedConfig,
    EmbeddedSegmenter,
    anchor_embeddings,
    build_model,
    load_embedded,
    save_embedded,
)
from langcompo.segment.synthetic import SyntheticConfig, SyntheticScenes
from langcompo.segment.text_encoder import shared_encoder
from langcompo.segment.train import (
    TrainConfig,
    draw_prompts,
    evaluate_segmenter,
    segmentation_loss,
    train_embedded,
)
from langcompo.segment.vocabulary import load_vocabulary

torch.set_num_threads(1)


def test_defaults_are_pinned():
    cfg = EmbeddedConfig()
    assert (cfg.input_size, cfg.widths, cfg.head_channels, cfg.film_hidden) == (128,
                                                                                (16, 32, 64, 96), 32, 128)
    assert (cfg.threshold, cfg.presence_threshold, cfg.min_area, cfg.anchor_temperature) == (0.5, 0.5,
                                                                                             0.0015, 0.02)
    t = TrainConfig()
    assert (t.steps, t.batch_images, t.prompts_per_image, t.lr, t.threads, t.bf16) == (3000, 8, 4,
                                                                                       2e-3, 1, None)
    from langcompo.segment.train import native_bf16

    flags = open("/proc/cpuinfo").read() if os.path.exists("/proc/cpuinfo") else ""
    assert native_bf16() == (" avx512_bf16" in flags or " amx_bf16" in flags)  # bf16 only where native
    with pytest.raises(ValueError, match="input_size"):
        EmbeddedConfig(input_size=100)
    with pytest.raises(ValueError, match="negative_fraction"):
        TrainConfig(negative_fraction=1.0)
    assert TrainConfig.from_dict(TrainConfig().to_dict()) == TrainConfig()


def test_weights_fit_the_10_mb_budget():
    params = sum(p.numel() for p in build_model(EmbeddedConfig()).parameters())
    assert params * 4 < 10 * 2**20


def test_decoder_batches_prompts_over_shared_image_features(tiny_config):
    model = build_model(tiny_config, seed=0)
    torch.nn.init.normal_(model.film[-1].weight, std=0.1, generator=torch.Generator().manual_seed(1))
    images = torch.rand(2, 3, 64, 64, generator=torch.Generator().manual_seed(2))
    emb = torch.nn.functional.normalize(torch.randn(3, 384,
                                                    generator=torch.Generator().manual_seed(3)), dim=1)
    with torch.no_grad():
        feats = model.encode(images)
        joint, presence = model.decode(feats, torch.tensor([0, 1, 1]), emb)
        alone, alone_presence = model.decode(model.encode(images[1:]), torch.tensor([0]), emb[2:])
    assert feats.shape == (2, tiny_config.head_channels, 64, 64)
    assert joint.shape == (3, 64, 64) and presence.shape == (3,)
    torch.testing.assert_close(joint[2:], alone, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(presence[2:], alone_presence, atol=1e-5, rtol=1e-5)
    assert not torch.allclose(joint[1], joint[2])  # the prompt changes the mask


def test_zero_film_init_and_seeded_determinism(tiny_config):
    a, b, c = build_model(tiny_config, 5), build_model(tiny_config, 5), build_model(tiny_config, 6)
    for (name, pa), pb in zip(a.state_dict().items(), b.state_dict().values()):
        torch.testing.assert_close(pa, pb, msg=name)
    assert not torch.equal(a.down[0].conv1.weight, c.down[0].conv1.weight)
    seg = EmbeddedSegmenter(a, tiny_config)
    image = SyntheticScenes(seed=0)(0).image
    p, presence = seg.probabilities(image, ["ball", "paper"])
    np.testing.assert_allclose(p[0], p[1], atol=1e-6)  # gamma = beta = 0 before training
    assert presence[0] == pytest.approx(presence[1], abs=1e-6)


def test_anchoring_keeps_trained_prompts_and_pulls_new_wordings_to_their_neighbours():
    vocab, encoder = load_vocabulary(), shared_encoder()
    trained = vocab.all_prompts("train", with_colours=True)
    anchors = encoder.encode(trained)  # [K, 384]
    own = anchor_embeddings(encoder.encode(["ball", "red ball", "paper"]), anchors, 0.02)
    assert np.all(np.sum(own * encoder.encode(["ball", "red ball", "paper"]), axis=1) > 0.99)
    assert np.allclose(np.linalg.norm(own, axis=1), 1.0, atol=1e-5)
    raw = encoder.encode(["baseball", "rubber ball"])  # held-out phrasings of "ball"
    pulled = anchor_embeddings(raw, anchors, 0.02)
    balls = anchors[[i for i, p in enumerate(trained) if p in vocab.train["ball"]]]  # bare ball phrasings
    assert np.all((pulled @ balls.T).max(axis=1) > (raw @ balls.T).max(axis=1))  # closer to what was trained
    soft = anchor_embeddings(raw, anchors, 10.0)  # a hot softmax averages every anchor
    assert np.all(np.sum(soft * raw, axis=1) < np.sum(pulled * raw, axis=1))


def test_segmenter_anchors_prompts_unless_turned_off(tiny_config):
    model = build_model(tiny_config, 0)
    torch.nn.init.normal_(model.film[-1].weight, std=0.1, generator=torch.Generator().manual_seed(1))
    image = SyntheticScenes(seed=0)(0).image
    on = EmbeddedSegmenter(model, tiny_config)
    off = EmbeddedSegmenter(model, EmbeddedConfig(**{**tiny_config.to_dict(), "anchor_temperature": 0.0}))
    np.testing.assert_allclose(on.probabilities(image, ["ball"])[0],
                               off.probabilities(image, ["ball"])[0], atol=1e-3)
    assert np.abs(on.probabilities(image, ["baseball"])[0] - off.probabilities(image,
                                                                               ["baseball"])[0]).max() > 1e-3
    np.testing.assert_allclose(on.embed(["baseball"]),
                               anchor_embeddings(on.encoder.encode(["baseball"]), on.anchors(), 0.02))
    with pytest.raises(ValueError, match="anchor_temperature"):
        EmbeddedConfig(anchor_temperature=-1.0)


def test_found_rule_and_output_size(tiny_config):
    model = build_model(tiny_config, 0)
    seg = EmbeddedSegmenter(model, tiny_config)
    image = np.zeros((96, 80, 3), np.uint8)
    with torch.no_grad():
        model.mask_out.bias.fill_(-20.0)
        model.presence_out.bias.fill_(20.0)
    result = seg.segment(image, ["ball", "cup"])  # present, but an empty mask
    assert result.masks.shape == (2, 96, 80) and not result.found.any() and not result.masks.any()
    with torch.no_grad():
        model.mask_out.bias.fill_(20.0)
    result = seg.segment(image, ["ball"])
    assert result.found.all() and result.masks.all() and result.scores[0] > 0.99
    with torch.no_grad():
        model.presence_out.bias.fill_(-20.0)
    result = seg.segment(image, ["ball"])  # a full mask, but judged absent
    assert not result.found.any() and not result.masks.any() and result.scores[0] == 0.0


def test_checkpoint_round_trip_and_mismatch(tiny_config, tmp_path):
    model = build_model(tiny_config, 3)
    torch.nn.init.normal_(model.film[-1].weight, std=0.1, generator=torch.Generator().manual_seed(1))
    save_embedded(tmp_path / "seg", model, tiny_config)
    loaded = load_embedded(tmp_path / "seg")
    image = SyntheticScenes(seed=0)(1).image
    np.testing.assert_allclose(loaded.probabilities(image, ["cup"])[0],
                               EmbeddedSegmenter(model, tiny_config).probabilities(image,
                                                                                   ["cup"])[0], atol=1e-6)
    assert isinstance(build_segmenter("embedded", weights=tmp_path / "seg"), EmbeddedSegmenter)
    header = json.loads((tmp_path / "seg" / "config.json").read_text())
    header["meta"]["encoder_sha256"] = "feed"
    (tmp_path / "seg" / "config.json").write_text(json.dumps(header))
    with pytest.raises(CheckpointError, match="sentence encoder"):
        load_embedded(tmp_path / "seg")
    header["kind"] = "scene"
    (tmp_path / "seg" / "config.json").write_text(json.dumps(header))
    with pytest.raises(CheckpointError, match="expected 'segmenter-embedded'"):
        load_embedded(tmp_path / "seg")


def test_prompts_include_absent_negatives_with_empty_targets():
    vocab = load_vocabulary()
    sample = SyntheticScenes(SyntheticConfig(min_objects=2, max_objects=3), seed=0)(0)
    pairs = draw_prompts(sample, vocab, 200, np.random.default_rng(0), negative_fraction=0.3, colour_prob=0.5)
    held = set(vocab.all_prompts("held_out"))
    negatives = 0
    for spec, target in pairs:
        assert spec.text not in held
        present = any(spec.matches(c, k) for c, k in zip(sample.categories, sample.colours))
        assert target.any() == present
        negatives += not present
    assert 30 < negatives < 100


def test_hard_negatives_name_look_alikes_of_present_categories():
    """With hard_negative_prob 1, an absent-category prompt names a look-alike of a present one."""
    from langcompo.segment.base import SegmentationSample

    vocab = load_vocabulary().restricted(("ball", "box", "cup", "paper", "bowl", "cube", "cylinder"))
    sample = SegmentationSample(image=np.zeros((8, 8, 3), np.uint8), masks=np.ones((1, 8, 8), bool),
                                categories=["box"], colours=["green"], instances=["b"])
    def negatives(p: float) -> set[str]:
        pairs = draw_prompts(sample, vocab, 300, np.random.default_rng(0), 0.9, 0.0, hard_negative_prob=p)
        return {spec.category for spec, target in pairs if spec.category != "box"}
    assert negatives(1.0) == {"paper"}
    assert negatives(0.0) == set(vocab.categories) - {"box"}
    plain = draw_prompts(sample, vocab, 50, np.random.default_rng(3), 0.3, 0.5)
    same = draw_prompts(sample, vocab, 50, np.random.default_rng(3), 0.3, 0.5, hard_negative_prob=0.0)
    assert [s.text for s, _ in plain] == [s.text for s, _ in same]  # off: the random stream is unchanged


def test_fine_tuning_starts_from_the_given_weights(tiny_config, tmp_path):
    cfg = TrainConfig(model=tiny_config, steps=2, batch_images=2, prompts_per_image=2,
                      warmup_steps=1, bf16=False)
    scenes = SyntheticScenes(SyntheticConfig(size=64), seed=0)
    base = train_embedded(scenes, cfg, tmp_path / "base", seed=0)
    tune = TrainConfig(**{**cfg.__dict__, "steps": 1, "lr": 1e-12, "warmup_steps": 0,
                          "hard_negative_prob": 0.5})
    tuned = train_embedded(scenes, tune, tmp_path / "tuned", seed=0, init_from=tmp_path / "base")
    scratch = train_embedded(scenes, tune, tmp_path / "scratch", seed=0)
    torch.testing.assert_close(tuned.model.mask_out.weight, base.model.mask_out.weight)  # lr ~0: kept
    assert not torch.allclose(scratch.model.mask_out.weight, base.model.mask_out.weight)
    meta = json.loads((tmp_path / "tuned" / "config.json").read_text())["meta"]
    assert len(meta["init_sha256"]) == 64
    other = EmbeddedConfig(**{**tiny_config.__dict__, "head_channels": tiny_config.head_channels + 8})
    with pytest.raises(CheckpointError, match="differs"):
        train_embedded(scenes, TrainConfig(**{**tune.__dict__, "model": other}), tmp_path / "bad", seed=0,
                       init_from=tmp_path / "base")


def test_loss_prefers_the_target_and_handles_negatives():
    target = torch.zeros(2, 8, 8)
    target[0, 2:5, 2:5] = 1.0
    good, bad = (target * 2 - 1) * 8, -(target * 2 - 1) * 8
    present = torch.tensor([8.0, -8.0])
    assert segmentation_loss(good, present, target, 1.0) < 0.05 < segmentation_loss(bad, present, target, 1.0)
    assert segmentation_loss(good, -present, target, 1.0) > 5.0  # wrong presence costs
    neg = torch.zeros(1, 8, 8)
    zero = torch.zeros(1)
    torch.testing.assert_close(segmentation_loss(torch.zeros(1, 8, 8), zero, neg, 1.0),
                               torch.tensor(2 * np.log(2.0)).float())


class _Interrupt(Exception):
    pass


def test_resumed_training_equals_uninterrupted(tiny_config, tmp_path):
    cfg = TrainConfig(model=tiny_config, steps=4, batch_images=2, prompts_per_image=2, checkpoint_every=2,
                      warmup_steps=1, bf16=False)
    scenes = SyntheticScenes(SyntheticConfig(size=64), seed=0)
    straight = train_embedded(scenes, cfg, tmp_path / "a", seed=1)

    def flaky(i: int):
        if i >= 2 * cfg.batch_images:  # dies during step 3, after the step-2 resume state
            raise _Interrupt
        return scenes(i)

    with pytest.raises(_Interrupt):
        train_embedded(flaky, cfg, tmp_path / "b", seed=1)
    assert (tmp_path / ".b.resume" / "config.json").is_file()
    asked: list[int] = []

    def recording(i: int):
        asked.append(i)
        return scenes(i)

    resumed = train_embedded(recording, cfg, tmp_path / "b", seed=1)
    assert min(asked) == 2 * cfg.batch_images  # continued at step 3, did not start over
    for (name, pa), pb in zip(straight.model.state_dict().items(), resumed.model.state_dict().values()):
        torch.testing.assert_close(pa, pb, msg=name)
    assert not (tmp_path / ".b.resume").exists()
    history = json.loads((tmp_path / "b" / "metrics.json").read_text())["history"]
    assert [h["step"] for h in history] == [2, 4]
    asked.clear()
    again = train_embedded(recording, cfg, tmp_path / "b", seed=1)  # finished: loaded, not retrained
    assert asked == []
    torch.testing.assert_close(again.model.mask_out.weight, resumed.model.mask_out.weight)
    train_embedded(recording, TrainConfig(**{**cfg.__dict__, "threads": 2}), tmp_path / "b", seed=1)
    assert asked == []  # the thread count is not part of what was trained
    train_embedded(recording, TrainConfig(**{**cfg.__dict__, "steps": 5}), tmp_path / "b", seed=1)
    assert min(asked) == 0  # another config trains afresh


def test_short_training_uses_the_prompt(tiny_config, tmp_path):
    """A small but real run: 150 steps take unseen-instance mIoU well above the untrained network.

    Prompt selectivity and absent-object rejection need longer training: see bench/segment.py.
    """
    cfg = TrainConfig(model=tiny_config, steps=150, batch_images=4, prompts_per_image=3, lr=3e-3,
                      warmup_steps=10, checkpoint_every=1000, bf16=False)
    data = SyntheticConfig(size=64, min_objects=1, max_objects=3, max_clutter=0, scale=(0.1, 0.14))
    seg = train_embedded(SyntheticScenes(data, seed=0), cfg, tmp_path / "s", seed=0)
    unseen = SyntheticScenes(SyntheticConfig(size=64, split="unseen", min_objects=1, max_objects=3,
                                             max_clutter=0,
                                             scale=(0.1, 0.14)), seed=5)
    trained = evaluate_segmenter(seg, unseen, num_scenes=30, seed=0)
    untrained = evaluate_segmenter(EmbeddedSegmenter(build_model(tiny_config, 0), tiny_config,
                                                     shared_encoder()),
                                   unseen, num_scenes=30, seed=0)
    assert trained["miou_default"] > untrained["miou_default"] + 0.15
    assert trained["miou_default"] > 0.25 and trained["miou_held_out"] > 0.25  # measured 0.33, 0.34


def test_segment_to_dir_writes_everything_and_names_a_missing_prompt(tiny_config, tmp_path):
    model = build_model(tiny_config, 0)
    with torch.no_grad():
        model.mask_out.bias.fill_(20.0)
        model.presence_out.bias.fill_(20.0)
    save_embedded(tmp_path / "w", model, tiny_config)
    image = SyntheticScenes(seed=0)(0).image
    result, paths = segment_to_dir(image, ["ball", "box"], tmp_path / "out", weights=tmp_path / "w")
    assert result.found.all() and paths["mask_1"].name == "mask_1_box.png"
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "colorized.png", "mask_0_ball.png", "mask_1_box.png", "overlay.png"]
    with torch.no_grad():
        model.presence_out.bias.fill_(-20.0)
    save_embedded(tmp_path / "w", model, tiny_config)
    from langcompo.segment import PromptNotFoundError

    with pytest.raises(PromptNotFoundError, match="'ball'"):
        segment_to_dir(image, ["ball"], tmp_path / "out2", weights=tmp_path / "w")
    assert not (tmp_path / "out2").exists()


def test_evaluation_reports_each_held_out_phrasing():
    """A segmenter that answers every prompt but "baseball" with a full mask: the per-phrasing
    numbers single out "baseball", and the held-out mIoU is their draw-weighted mean."""
    from langcompo.segment.base import SegmentationResult

    class AllButBaseball:
        def segment(self, image, prompts):
            found = np.array([p != "baseball" for p in prompts])
            masks = np.broadcast_to(found[:, None, None], (len(prompts), *image.shape[:2])).copy()
            return SegmentationResult(masks, found.astype(np.float32), found)

    vocab = load_vocabulary()
    metrics = evaluate_segmenter(AllButBaseball(), SyntheticScenes(seed=0), vocab, num_scenes=40, seed=0)
    per = metrics["per_held_out"]
    assert set(per) <= {p for c in vocab.categories for p in vocab.held_out[c]}
    assert per["baseball"] == 0.0 and all(v > 0 for k, v in per.items() if k != "baseball")
    assert metrics["miou_held_out"] < np.mean([v for k, v in per.items() if k != "baseball"])
