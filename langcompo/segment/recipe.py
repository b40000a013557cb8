"""The embedded segmenter's training recipe on ManiSkill renders: render (cached), train from
scratch, fine-tune with hard negatives, fit the colour model, evaluate on unseen instances.

``langcompo segmenter train`` runs :func:`train_segmenter`; ``langcompo segmenter eval`` renders
:func:`segmenter_eval_scenes`. Imports the simulator's scene renderer (``sim.segscenes``) lazily.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

from langcompo.io import atomic_path, write_json
from langcompo.segment.base import SegmentationSample

SEGMENTER_EVAL_TASKS = ("ball_in_box", "cup_on_paper", "pick_to_bowl")


# The segmenter's fine-tuning stage: a quarter of the base rate, short warm-up, and 60% of the
# absent-object prompts naming a look-alike of a present category (prompts/vocabulary.yaml).
SEGMENTER_FINETUNE = {"lr": 5e-4, "warmup_steps": 50, "hard_negative_prob": 0.6}


def segmenter_eval_scenes(per_task: int, seed: int = 1,
                          cache: Path | None = None) -> list[SegmentationSample]:
    """Renders of the tasks' own layouts with *unseen* instances (never trained on)."""
    from itertools import islice

    from langcompo.sim.segscenes import cache_scenes, task_scenes

    def scenes(start: int) -> Iterator[SegmentationSample]:
        def chain() -> Iterator[SegmentationSample]:
            for task in SEGMENTER_EVAL_TASKS:
                yield from task_scenes(task, per_task, "unseen", seed)
        return islice(chain(), start, None)

    n = per_task * len(SEGMENTER_EVAL_TASKS)
    if cache is None:
        return list(scenes(0))
    return cache_scenes(cache, scenes, n)


def train_segmenter(
    out_dir: Path,
    work_dir: Path = Path("runs/segmenter"),
    scenes: int = 2000,
    steps: int = 2500,
    seed: int = 0,
    eval_per_task: int = 30,
    finetune_steps: int = 1000,
    threads: int = 1,
) -> dict:
    """Render training scenes (cached, resumable), train the embedded segmenter, fit its colour
    model on the same renders, evaluate both on unseen instances; returns the evaluation numbers
    (also in ``out_dir/evaluation.json``).

    Two stages, each reused when finished with the same config: ``steps`` from scratch (into
    ``work_dir/embedded_<steps>_s<seed>_r<RENDERS_VERSION>``), then ``finetune_steps`` from those weights at
    a lower
    rate with hard negatives, look-alike categories of the present ones (:data:`SEGMENTER_FINETUNE`),
    into ``out_dir``.
    """
    from langcompo.segment.embedded import COLOURS_FILE
    from langcompo.segment.instances import colour_accuracy, fit_colour_model
    from langcompo.segment.train import TrainConfig, evaluate_segmenter, train_embedded
    from langcompo.segment.vocabulary import load_vocabulary
    from langcompo.sim.segscenes import RENDERS_VERSION, cache_scenes, training_scenes

    vocab = load_vocabulary()
    v = f"r{RENDERS_VERSION}"  # renders of another geometry are other data
    samples = cache_scenes(work_dir / f"train_{scenes}_s{seed}_{v}.h5",
                           lambda s: training_scenes(scenes, seed, vocab.colours, start=s), scenes)
    evaluation = segmenter_eval_scenes(eval_per_task, seed=seed + 1,
                                       cache=work_dir / f"eval_unseen_{eval_per_task}_s{seed + 1}_{v}.h5")
    first = work_dir / f"embedded_{steps}_s{seed}_{v}"
    segmenter = train_embedded(samples, TrainConfig(steps=steps, threads=threads), first, seed=seed,
                               resume=True, vocabulary=vocab)
    if finetune_steps:
        cfg = TrainConfig(steps=finetune_steps, threads=threads, **SEGMENTER_FINETUNE)
        segmenter = train_embedded(samples, cfg, out_dir, seed=seed, resume=True, vocabulary=vocab,
                                   init_from=first)
    else:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        for name in ("config.json", "weights.safetensors", "metrics.json"):
            with atomic_path(Path(out_dir) / name) as tmp:
                shutil.copy2(first / name, tmp)
    segmenter.colours = fit_colour_model(samples, vocab)
    write_json(out_dir / COLOURS_FILE, segmenter.colours.to_json())
    metrics = evaluate_segmenter(segmenter, evaluation, vocab, num_scenes=len(evaluation), seed=seed)
    metrics["colour_name_accuracy"] = colour_accuracy(segmenter.colours, evaluation)
    metrics.update(train_scenes=scenes, steps=steps, finetune_steps=finetune_steps, seed=seed,
                   eval_tasks=list(SEGMENTER_EVAL_TASKS), eval_split="unseen")
    write_json(out_dir / "evaluation.json", metrics)
    return metrics
