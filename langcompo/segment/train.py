"""Training and evaluation of the embedded segmenter on any source of labelled scenes.

A *source* is either a sequence of :class:`SegmentationSample` (e.g. ManiSkill renders) or a
callable ``index -> SegmentationSample`` (e.g. :class:`~langcompo.segment.synthetic.SyntheticScenes`).
Each step draws ``batch_images`` scenes and, per scene, ``prompts_per_image`` prompts from the
vocabulary's *train* phrasings: prompts for objects in the scene (sometimes colour-qualified, which
restricts the target to that colour) and negatives, prompts for a category or colour absent from
the scene, whose target is empty; with ``hard_negative_prob`` an absent category is drawn from
those the vocabulary groups as confusable with a present one (a box's "paper", a ball's "cube"),
which the fine-tuning stage uses. ``init_from`` starts from another checkpoint's weights. Loss: binary
cross-entropy on every prompt plus soft Dice on the
positive ones, plus BCE on each prompt's presence logit (is the prompted object in the image).

Step ``t`` draws its scenes and prompts from ``np.random.default_rng([seed, t])``, so a run
resumed from its saved state (model, optimiser, step) continues exactly as it would have.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar

import cv2
import numpy as np
import torch
from torch.nn import functional as F

from langcompo.config import Config, check
from langcompo.errors import CheckpointError
from langcompo.io import load_checkpoint, save_checkpoint, write_json
from langcompo.progress import progress_bar
from langcompo.segment.augment import camouflage
from langcompo.segment.base import SegmentationSample, Segmenter
from langcompo.segment.embedded import (
    CHECKPOINT_KIND,
    EmbeddedConfig,
    EmbeddedSegmenter,
    FilmUNet,
    build_model,
    image_tensor,
    load_embedded,
    save_embedded,
)
from langcompo.segment.text_encoder import SentenceEncoder, file_sha256, shared_encoder
from langcompo.segment.vocabulary import PromptSpec, Vocabulary, load_vocabulary
from langcompo.types import mask_iou

SampleSource = Sequence[SegmentationSample] | Callable[[int], SegmentationSample]
RESUME_KIND = "segmenter-embedded-resume"


@dataclass
class TrainConfig(Config):
    """Optimisation of the embedded segmenter."""

    ADDED: ClassVar[dict[str, Any]] = {"camouflage_prob": 0.0}

    model: EmbeddedConfig = field(default_factory=EmbeddedConfig)  # the network trained
    steps: int = 3000  # optimiser steps
    batch_images: int = 8  # scenes per step
    prompts_per_image: int = 4  # prompts drawn per scene (positives and negatives)
    negative_fraction: float = 0.3  # share of prompts that name something absent from the scene
    colour_prompt_prob: float = 0.35  # chance a positive prompt carries a colour word
    hard_negative_prob: float = 0.0  # chance an absent-category prompt names a look-alike of a present one
    lr: float = 2e-3  # AdamW's base learning rate
    weight_decay: float = 1e-4  # AdamW's weight decay
    warmup_steps: int = 100  # steps of linear warm-up before the cosine decay
    dice_weight: float = 1.0  # weight of the soft Dice term beside the pixel and presence BCE
    threads: int = 1  # torch threads while training (the speed, not the result)
    # bf16 autocast for forward/backward; None: where the CPU computes bf16 natively (AVX512-BF16 or
    # AMX: about 2x faster than fp32), fp32 elsewhere (an AVX2 CPU emulates it about 10x slower)
    bf16: bool | None = None
    checkpoint_every: int = 250  # steps between resumable states
    # chance each object of a drawn scene is recoloured like the background around it
    # (:func:`langcompo.segment.augment.camouflage`)
    camouflage_prob: float = 0.0

    def validate(self) -> None:
        check(self.steps > 0 and self.batch_images > 0 and self.prompts_per_image > 0, "sizes must be > 0")
        check(0.0 <= self.negative_fraction < 1.0, "negative_fraction must be in [0, 1)")
        check(0.0 <= self.colour_prompt_prob <= 1.0, "colour_prompt_prob must be in [0, 1]")
        check(0.0 <= self.hard_negative_prob <= 1.0, "hard_negative_prob must be in [0, 1]")
        check(self.lr > 0 and self.weight_decay >= 0, "lr must be > 0 and weight_decay >= 0")
        check(self.warmup_steps >= 0 and self.checkpoint_every > 0, "warmup_steps >= 0, checkpoint_every > 0")
        check(self.threads >= 1, "threads must be >= 1")
        check(0.0 <= self.camouflage_prob <= 1.0, "camouflage_prob must be in [0, 1]")


def native_bf16() -> bool:
    """Whether this CPU computes bf16 natively (the ``avx512_bf16`` or ``amx_bf16`` flag on Linux)."""
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return " avx512_bf16" in flags or " amx_bf16" in flags


def draw_sample(source: SampleSource, rng: np.random.Generator, counter: int) -> SegmentationSample:
    """A scene from ``source``: a random element of a sequence, or scene ``counter`` of a stream."""
    if callable(source) and not isinstance(source, Sequence):
        return source(counter)
    return source[int(rng.integers(len(source)))]


def draw_prompts(
    sample: SegmentationSample, vocab: Vocabulary, n: int, rng: np.random.Generator, negative_fraction: float,
    colour_prob: float, split: str = "train", hard_negative_prob: float = 0.0,
) -> list[tuple[PromptSpec, np.ndarray]]:
    """``n`` (prompt, target [H, W] bool) pairs for one scene: positives and absent-object negatives."""
    present = sorted(set(sample.categories))
    absent = [c for c in vocab.categories if c not in present]
    lookalikes = sorted(vocab.confusable_with(present) & set(absent))
    out = []
    for _ in range(n):
        negative = not present or (rng.random() < negative_fraction)
        if negative and absent and (rng.random() < 0.7 or not present):
            hard = hard_negative_prob > 0 and lookalikes and rng.random() < hard_negative_prob
            pool = lookalikes if hard else absent
            spec = vocab.sample(pool[int(rng.integers(len(pool)))], rng, split)  # absent category
        elif negative and present:  # present category, absent colour
            category = present[int(rng.integers(len(present)))]
            have = {k for c, k in zip(sample.categories, sample.colours) if c == category}
            other = [k for k in vocab.colours if k not in have]
            spec = vocab.sample(category, rng, split, colour=other[int(rng.integers(len(other)))])
        else:
            k = int(rng.integers(len(sample.categories)))
            colour = sample.colours[k] if rng.random() < colour_prob else None
            spec = vocab.sample(sample.categories[k], rng, split, colour=colour)
        out.append((spec, sample.target(spec.category, spec.colour)))
    return out


def segmentation_loss(
    logits: torch.Tensor, presence: torch.Tensor, target: torch.Tensor, dice_weight: float
) -> torch.Tensor:
    """Pixel BCE over all prompts + soft Dice over prompts with a non-empty target + presence BCE.

    logits, target: [P, S, S]; presence: [P] logits of "the prompted object is in the image".
    """
    positive = target.flatten(1).sum(1) > 0  # [P]
    loss = F.binary_cross_entropy_with_logits(logits, target)
    loss = loss + F.binary_cross_entropy_with_logits(presence, positive.float())
    if positive.any():
        prob, tgt = torch.sigmoid(logits[positive]).flatten(1), target[positive].flatten(1)
        dice = 1.0 - (2.0 * (prob * tgt).sum(1) + 1.0) / (prob.sum(1) + tgt.sum(1) + 1.0)
        loss = loss + dice_weight * dice.mean()
    return loss


def _batch(
    source: SampleSource, vocab: Vocabulary, encoder: SentenceEncoder, cfg: TrainConfig, seed: int, step: int
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """(images [B, 3, S, S], index [B*Q], embeddings [B*Q, 384], targets [B*Q, S, S]) for ``step``."""
    rng = np.random.default_rng([seed, step])
    size = cfg.model.input_size
    images, index, texts, targets = [], [], [], []
    for b in range(cfg.batch_images):
        sample = camouflage(draw_sample(source, rng, step * cfg.batch_images + b), rng, cfg.camouflage_prob,
                            vocab.colours)
        images.append(sample.image)
        for spec, target in draw_prompts(sample, vocab, cfg.prompts_per_image, rng, cfg.negative_fraction,
                                         cfg.colour_prompt_prob, hard_negative_prob=cfg.hard_negative_prob):
            index.append(b)
            texts.append(spec.text)
            targets.append(target)
    masks = np.stack(targets)  # [B*Q, H, W]
    if masks.shape[1:] != (size, size):
        masks = np.stack([cv2.resize(m.astype(np.uint8), (size, size), interpolation=cv2.INTER_NEAREST) > 0
                          for m in masks])
    return (
        image_tensor(np.stack(images), size),
        torch.tensor(index, dtype=torch.long),
        torch.from_numpy(encoder.encode(texts)),
        torch.from_numpy(masks.astype(np.float32)),
    )


def _lr_factor(step: int, cfg: TrainConfig) -> float:
    """Linear warm-up then cosine decay to 5% of the base rate."""
    if step < cfg.warmup_steps:
        return (step + 1) / cfg.warmup_steps
    progress = (step - cfg.warmup_steps) / max(1, cfg.steps - cfg.warmup_steps)
    return 0.05 + 0.95 * 0.5 * (1.0 + np.cos(np.pi * min(1.0, progress)))


def _resume_dir(out_dir: Path) -> Path:
    return out_dir.parent / f".{out_dir.name}.resume"


def _save_resume(path: Path, model: FilmUNet, opt: torch.optim.Optimizer, cfg: TrainConfig, step: int,
                 seed: int, history: list[dict], init: str | None) -> None:
    state = {f"model.{k}": v for k, v in model.state_dict().items()}
    names = dict(model.named_parameters())
    for name, param in names.items():
        for key, value in opt.state.get(param, {}).items():
            state[f"opt.{name}.{key}"] = torch.as_tensor(value, dtype=torch.float32)
    save_checkpoint(path, RESUME_KIND, TrainConfig.VERSION, cfg.to_dict(), state,
                    {"step": step, "seed": seed, "history": history, "init_sha256": init})


def _load_resume(path: Path, model: FilmUNet, opt: torch.optim.Optimizer, cfg: TrainConfig,
                 seed: int, init: str | None) -> tuple[int, list[dict]]:
    config, state, meta = load_checkpoint(path, RESUME_KIND, TrainConfig.VERSION)
    if not _same_config(config, cfg) or meta.get("seed") != seed or meta.get("init_sha256") != init:
        return 0, []  # another run's state: start afresh rather than mix runs
    model.load_state_dict({k[6:]: v for k, v in state.items() if k.startswith("model.")})
    for name, param in model.named_parameters():
        entry = {key.rsplit(".", 1)[1]: state[key] for key in state if key.startswith(f"opt.{name}.")
                 and key.count(".") == name.count(".") + 2}
        if entry:
            opt.state[param] = entry
    return int(meta["step"]), list(meta.get("history", []))


def _finished(out_dir: Path, cfg: TrainConfig, seed: int, init: str | None) -> bool:
    """Whether ``out_dir`` holds the finished checkpoint of this exact run (and starting weights)."""
    try:
        _, _, meta = load_checkpoint(out_dir, CHECKPOINT_KIND, EmbeddedConfig.VERSION)
    except CheckpointError:
        return False
    return _same_config(meta.get("train_config"),
                        cfg) and meta.get("seed") == seed and meta.get("init_sha256") == init


def _weights_digest(folder: str | Path | None) -> str | None:
    """SHA256 of a checkpoint folder's weights (what a fine-tuning run started from)."""
    return None if folder is None else file_sha256(Path(folder) / "weights.safetensors")


def _initial_weights(model: FilmUNet, cfg: TrainConfig, folder: str | Path) -> None:
    """Load a finished checkpoint's weights into ``model``; its architecture must be ``cfg.model``'s."""
    config, state, _ = load_checkpoint(folder, CHECKPOINT_KIND, EmbeddedConfig.VERSION)
    if EmbeddedConfig.from_dict(config) != cfg.model:
        raise CheckpointError(f"{folder}: its network config differs from the one to fine-tune")
    model.load_state_dict(state)


def _same_config(data: dict | None, cfg: TrainConfig) -> bool:
    """Whether a stored (JSON) train config equals ``cfg`` (JSON turns tuples into lists), whatever
    thread count either ran with: threads set the speed, so a run may resume on more of them."""
    try:
        return data is not None and replace(TrainConfig.from_dict(data), threads=cfg.threads) == cfg
    except (TypeError, ValueError):
        return False


def train_embedded(
    source: SampleSource,
    config: TrainConfig | None = None,
    out_dir: str | Path = "runs/segmenter",
    seed: int = 0,
    resume: bool = True,
    vocabulary: Vocabulary | None = None,
    encoder: SentenceEncoder | None = None,
    evaluate_on: SampleSource | None = None,
    init_from: str | Path | None = None,
) -> EmbeddedSegmenter:
    """Train the embedded segmenter and write its checkpoint folder to ``out_dir``.

    Saves a resumable state every ``checkpoint_every`` steps beside ``out_dir`` (hidden folder
    ``.<name>.resume``); with ``resume`` an interrupted run continues from it, and a finished run
    of the same config and seed in ``out_dir`` is loaded instead of retrained. ``metrics.json`` in
    ``out_dir`` holds the loss history, seconds per step and, if ``evaluate_on`` is given,
    :func:`evaluate_segmenter` on it. ``init_from``: a finished checkpoint to fine-tune (a fresh
    optimiser; its weights' digest is part of what makes a finished run reusable). Deterministic
    for ``seed``.
    """
    cfg = config or TrainConfig()
    out_dir = Path(out_dir)
    vocab = vocabulary or load_vocabulary()
    encoder = encoder or shared_encoder()
    init = _weights_digest(init_from)
    if resume and _finished(out_dir, cfg, seed, init):
        return load_embedded(out_dir, encoder, vocab)
    threads = torch.get_num_threads()
    torch.set_num_threads(cfg.threads)
    try:
        model = build_model(cfg.model, seed)
        opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        resume_dir = _resume_dir(out_dir)
        start, history = (0, [])
        if resume and resume_dir.is_dir():
            start, history = _load_resume(resume_dir, model, opt, cfg, seed, init)
        if start == 0 and init_from is not None:
            _initial_weights(model, cfg, init_from)
        model.train()
        bf16 = native_bf16() if cfg.bf16 is None else cfg.bf16
        t0, running = time.perf_counter(), []
        with progress_bar("train segmenter", cfg.steps) as advance:
            advance(start)
            for step in range(start, cfg.steps):
                images, index, emb, target = _batch(source, vocab, encoder, cfg, seed, step)
                for group in opt.param_groups:
                    group["lr"] = cfg.lr * _lr_factor(step, cfg)
                with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                    logits, presence = model.decode(model.encode(images), index, emb)  # [B*Q, S, S], [B*Q]
                loss = segmentation_loss(logits.float(), presence.float(), target, cfg.dice_weight)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                running.append(float(loss.detach()))
                advance(loss=running[-1])
                if (step + 1) % cfg.checkpoint_every == 0 or step + 1 == cfg.steps:
                    history.append({"step": step + 1, "loss": float(np.mean(running))})
                    running = []
                    if step + 1 < cfg.steps:
                        _save_resume(resume_dir, model, opt, cfg, step + 1, seed, history, init)
        seconds_per_step = (time.perf_counter() - t0) / max(1, cfg.steps - start)
        model.eval()
        segmenter = EmbeddedSegmenter(model, cfg.model, encoder, vocabulary=vocab)
        metrics: dict = {"steps": cfg.steps, "seed": seed, "seconds_per_step": seconds_per_step,
                         "history": history}
        if evaluate_on is not None:
            metrics["evaluation"] = evaluate_segmenter(segmenter, evaluate_on, vocab, seed=seed)
        save_embedded(out_dir, model, cfg.model,
                      {"train_config": cfg.to_dict(), "seed": seed, "init_sha256": init})
        write_json(out_dir / "metrics.json", metrics)
        shutil.rmtree(resume_dir, ignore_errors=True)
        return segmenter
    finally:
        torch.set_num_threads(threads)


def evaluate_segmenter(
    segmenter: Segmenter,
    samples: SampleSource,
    vocabulary: Vocabulary | None = None,
    num_scenes: int = 100,
    seed: int = 0,
) -> dict[str, float]:
    """The issue's acceptance numbers on ``num_scenes`` scenes.

    - ``miou_default``: mean IoU over every present category, prompted by its default phrasing
      ("ball"; the target is every object of the category);
    - ``miou_held_out``: the same with a random held-out phrasing per category ("baseball");
    - ``miou_colour``: a random present object's colour + default phrasing ("red ball");
    - ``absent_rejection``: share of prompts for absent categories that return no mask;
    - ``per_category``: per category, the default prompt's mIoU where present and the share of
      absent-category prompts that found something (where the errors are);
    - ``per_held_out``: per held-out phrasing, its mIoU over the scenes it was drawn for.
    """
    vocab = vocabulary or load_vocabulary()
    rng = np.random.default_rng([seed, 7])
    if isinstance(samples, Sequence):
        num_scenes = min(num_scenes, len(samples))
    scores: dict[str, list[float]] = {"default": [], "held_out": [], "colour": [], "absent": []}
    per_category = {c: {"iou": [], "false_found": []} for c in vocab.categories}
    per_held_out: dict[str, list[float]] = {}
    for i in range(num_scenes):
        sample = samples[i % len(samples)] if isinstance(samples, Sequence) else samples(i)
        present = sorted(set(sample.categories))
        absent = [c for c in vocab.categories if c not in present]
        specs: list[tuple[str, PromptSpec]] = []
        for category in present:
            specs.append(("default", PromptSpec(vocab.default_prompt(category), category)))
            if vocab.held_out[category]:
                specs.append(("held_out", vocab.sample(category, rng, "held_out")))
        if present:
            k = int(rng.integers(len(sample.categories)))
            specs.append(("colour",
                          PromptSpec(f"{sample.colours[k]} {vocab.default_prompt(sample.categories[k])}",
                                               sample.categories[k], sample.colours[k])))
        for j in rng.permutation(len(absent))[:3]:
            specs.append(("absent", PromptSpec(vocab.default_prompt(absent[j]), absent[j])))
        result = segmenter.segment(sample.image, [s.text for _, s in specs])
        for (kind, spec), mask, found in zip(specs, result.masks, result.found):
            if kind == "absent":
                scores[kind].append(float(not found))
                per_category[spec.category]["false_found"].append(float(found))
            else:
                scores[kind].append(mask_iou(mask, sample.target(spec.category, spec.colour)))
                if kind == "default":
                    per_category[spec.category]["iou"].append(scores[kind][-1])
                elif kind == "held_out":
                    per_held_out.setdefault(spec.text, []).append(scores[kind][-1])
    return {
        "miou_default": float(np.mean(scores["default"])) if scores["default"] else float("nan"),
        "miou_held_out": float(np.mean(scores["held_out"])) if scores["held_out"] else float("nan"),
        "miou_colour": float(np.mean(scores["colour"])) if scores["colour"] else float("nan"),
        "absent_rejection": float(np.mean(scores["absent"])) if scores["absent"] else float("nan"),
        "num_scenes": num_scenes,
        "num_prompts": sum(len(v) for v in scores.values()),
        "per_category": {c: {k: round(float(np.mean(v)), 4) if v else None for k, v in d.items()}
                         for c, d in per_category.items()},
        "per_held_out": {p: round(float(np.mean(v)), 4) for p, v in sorted(per_held_out.items())},
    }

