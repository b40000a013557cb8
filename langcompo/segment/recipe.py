"""The embedded segmenter's training recipe on ManiSkill renders: render (cached), train from
scratch, fine-tune with hard negatives, extend to the tasks' envs, refine on the hardest of them,
fit the colour model, evaluate on unseen instances.

``langcompo segmenter train`` runs :func:`train_segmenter`; ``langcompo segmenter eval`` renders
:func:`segmenter_eval_scenes`. Imports the simulator's scene renderer (``sim.segscenes``) lazily.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from langcompo.io import write_json
from langcompo.segment.base import SegmentationSample

SEGMENTER_EVAL_TASKS = ("ball_in_box", "cup_on_paper", "pick_to_bowl")


# The segmenter's fine-tuning stage: a quarter of the base rate, short warm-up, and 60% of the
# absent-object prompts naming a look-alike of a present category (prompts/vocabulary.yaml).
SEGMENTER_FINETUNE = {"lr": 5e-4, "warmup_steps": 50, "hard_negative_prob": 0.6}
# The categories of the procedural training scenes (``sim.segscenes.RANGES``); the others are
# learnt from renders of the tasks' own envs.
PROCEDURAL_CATEGORIES = ("ball", "box", "cup", "paper", "bowl", "cube", "cylinder")
# The extension to the shipped tasks that makes the shipped weights (``langcompo segmenter train``); a
# quarter of the training objects recoloured like the table (segment/augment.py), which cube_stacking's
# unseen orange-red cube needs on the wood table.
SHIPPED_EXTENSION = {"scenes_per_task": 80, "replay_scenes": 600, "steps": 600, "camouflage": 0.25}
# The refinement after it: the extension again, from its weights, to the tasks whose categories it
# segments worst on their unseen-instance renders (mIoU below 0.9: Wall Avoidance's goal disc,
# Incline's cuboid, PlaceSphere's bin, box_in_drawer's box), every other shipped task replayed.
SHIPPED_REFINEMENT = {**SHIPPED_EXTENSION,
                      "tasks": ("wall_avoidance", "incline_pick_place", "place_sphere", "box_in_drawer")}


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
    eval_per_task: int = 20,
    finetune_steps: int = 1000,
    threads: int = 1,
    extend_tasks: list[str] | None = None,
    extend: dict | None = None,
    refine: dict | None = None,
) -> dict:
    """Render training scenes (cached, resumable), train the embedded segmenter, extend it to the
    shipped tasks' envs, refine it on the hardest of them, fit its colour model, evaluate on unseen
    instances; returns the evaluation numbers (also in ``out_dir/evaluation.json``).

    Four stages, each reused when finished with the same config: ``steps`` from scratch on
    procedural scenes (into ``work_dir/embedded_<steps>_s<seed>_r<RENDERS_VERSION>``);
    ``finetune_steps`` from those weights at a lower rate with hard negatives, look-alike
    categories of the present ones (:data:`SEGMENTER_FINETUNE`, into ``work_dir/finetuned_...``);
    :func:`extend_segmenter` from those to ``extend_tasks`` (default: every shipped task) with the
    options ``extend`` (default :data:`SHIPPED_EXTENSION`, into ``work_dir/extended_...``); then
    :func:`extend_segmenter` again from those, with ``refine`` (default :data:`SHIPPED_REFINEMENT`:
    its ``tasks`` and options), into ``out_dir``.
    """
    from langcompo.segment.train import TrainConfig, train_embedded
    from langcompo.segment.vocabulary import load_vocabulary
    from langcompo.sim.segscenes import RENDERS_VERSION, cache_scenes, training_scenes
    from langcompo.sim.spec import available_tasks

    vocab = load_vocabulary()
    v = f"r{RENDERS_VERSION}"  # renders of another geometry are other data
    base = vocab.restricted(PROCEDURAL_CATEGORIES)  # what the procedural scenes hold
    samples = cache_scenes(work_dir / f"train_{scenes}_s{seed}_{v}.h5",
                           lambda s: training_scenes(scenes, seed, vocab.colours, start=s), scenes)
    first = work_dir / f"embedded_{steps}_s{seed}_{v}"
    segmenter = train_embedded(samples, TrainConfig(steps=steps, threads=threads), first, seed=seed,
                               resume=True, vocabulary=base)
    stage2 = first
    if finetune_steps:
        stage2 = work_dir / f"finetuned_{finetune_steps}_from_{steps}_s{seed}_{v}"
        cfg = TrainConfig(steps=finetune_steps, threads=threads, **SEGMENTER_FINETUNE)
        segmenter = train_embedded(samples, cfg, stage2, seed=seed, resume=True, vocabulary=base,
                                   init_from=first)
    del segmenter
    options = {**SHIPPED_EXTENSION, "eval_per_task": eval_per_task, **(extend or {})}
    stage3 = work_dir / f"extended_{options['steps']}_from_{stage2.name}"
    extend_segmenter(extend_tasks or available_tasks(), stage3, base=stage2, work_dir=work_dir, seed=seed,
                     threads=threads, replay_tasks=[], **options)
    options = {**SHIPPED_REFINEMENT, "eval_per_task": eval_per_task, **(refine or {})}
    metrics = extend_segmenter(list(options.pop("tasks")), Path(out_dir), base=stage3, work_dir=work_dir,
                               seed=seed, threads=threads, **options)
    metrics.update(procedural_scenes=scenes, base_steps=steps, finetune_steps=finetune_steps,
                   extension=stage3.name)
    write_json(Path(out_dir) / "evaluation.json", metrics)
    return metrics


# The extension stage: a quarter of the base rate from the weights extended, look-alike negatives.
SEGMENTER_EXTEND = {"lr": 5e-4, "warmup_steps": 50, "hard_negative_prob": 0.6}


def task_vocabulary(specs: list, vocab):
    """``vocab`` with every category that the tasks' slots and distractors name and it lacks, and the
    names of those added.

    A new category's phrasings are its slots' prompts without their colour words, then the
    category's own name ("grey wall" in a slot of category wall: "wall"); phrasings another category
    has already are dropped (:meth:`Vocabulary.extended`). A slot whose prompt the vocabulary reads
    needs nothing new.
    """
    new: dict[str, list[str]] = {}
    for spec in specs:
        for slot in spec.slots:
            if vocab.parse(slot.prompt) is not None and len(slot.categories) == 1:
                continue
            for category in slot.categories:
                if category not in vocab.categories:
                    phrase = [vocab.split_colour(slot.prompt)[1]] if len(slot.categories) == 1 else []
                    new.setdefault(category, []).extend([*phrase, category])
        for category in spec.distractor_categories:
            if category not in vocab.categories:
                new.setdefault(category, []).append(category)
    return (vocab.extended(new) if new else vocab), sorted(new)


def task_renders(spec, n: int, split: str, seed: int, vocab, work_dir: Path, variants: int = 0) -> list:
    """``n`` labelled renders of a task's own env (cached under ``work_dir``, resumable).

    ``variants`` > 0 renders the train split's instances and that many procedural variants of each
    (``sim.segscenes.instance_variants``: other sizes and colours, none near an unseen instance),
    so a category seen in one or two colours is learnt by its shape.
    """
    import hashlib

    import numpy as np

    from langcompo.sim.objects import load_instances
    from langcompo.sim.segscenes import RENDERS_VERSION, cache_scenes, instance_variants, task_env_scenes
    from langcompo.sim.segscenes import write_instances as write_instance_file
    from langcompo.sim.spec import spec_file

    instances = spec.instances_path()
    source = spec_file(spec.name)
    text = (source.read_bytes() if source is not None else b"") + Path(instances).read_bytes()
    digest = hashlib.sha256(text).hexdigest()[:10]
    name = f"{spec.name}_{split}_{n}_s{seed}_v{variants}_r{RENDERS_VERSION}_{digest}"
    if variants:
        pool = load_instances(instances)
        cats = {c for s in spec.slots for c in s.categories} | set(spec.distractor_categories)
        train = [i for i in pool.instances.values() if i.category in cats and i.split == "train"]
        unseen = [i for i in pool.instances.values() if i.split == "unseen"]
        varied = instance_variants(train, unseen, vocab.colours, variants, np.random.default_rng([seed, 11]))
        instances = work_dir / f"instances_{name}.yaml"
        write_instance_file(instances, varied)
    return cache_scenes(work_dir / f"task_{name}.h5",
                        lambda s: task_env_scenes(spec, n, split, seed, vocab, str(instances), start=s), n)


def extend_segmenter(
    tasks: list[str],
    out_dir: Path,
    base: Path | None = None,
    work_dir: Path = Path("runs/segmenter"),
    scenes_per_task: int = 80,
    replay_scenes: int = 600,
    replay_tasks: list[str] | None = None,
    replay_per_task: int = 20,
    steps: int = 600,
    eval_per_task: int = 20,
    seed: int = 0,
    threads: int = 2,
    camouflage: float = 0.0,
) -> dict:
    """Extend an embedded segmenter (default: the shipped one) to the categories and instances of
    ``tasks``, keeping what it knew; returns the evaluation (also ``out_dir/evaluation.json``).

    ``camouflage``: the chance each object of a training scene is recoloured like the table around it
    (:mod:`langcompo.segment.augment`), for tasks whose objects can be nearly the table's colour.

    Training data: renders of each task's own env and camera (train instances and their variants,
    :func:`task_renders`), mixed with a replay of what the base was trained on: procedural scenes
    of the base vocabulary (``replay_scenes``) and renders of ``replay_tasks`` (default: every
    shipped task not being extended, ``replay_per_task`` each). The base's vocabulary gains the
    tasks' new categories (:func:`task_vocabulary`), written beside the weights. Evaluation, base
    and extended alike: the base evaluation renders (three tasks' unseen instances, base
    vocabulary) and each task's own unseen-instance renders (extended vocabulary).
    """
    import time

    from langcompo.errors import LangcompoError
    from langcompo.segment.builder import DEFAULT_EMBEDDED_WEIGHTS, build_segmenter
    from langcompo.segment.embedded import COLOURS_FILE, VOCABULARY_FILE
    from langcompo.segment.instances import fit_colour_model
    from langcompo.segment.train import TrainConfig, evaluate_segmenter, train_embedded
    from langcompo.segment.vocabulary import load_vocabulary, save_vocabulary
    from langcompo.sim.segscenes import RENDERS_VERSION, cache_scenes, training_scenes
    from langcompo.sim.spec import available_tasks, load_task

    if not tasks:
        raise LangcompoError("name at least one task to extend the segmenter to (--task)")
    base = Path(base) if base is not None else DEFAULT_EMBEDDED_WEIGHTS
    before = build_segmenter("embedded", weights=base)
    base_vocab = before.vocabulary or load_vocabulary()
    specs = [load_task(t) for t in tasks]
    vocab, added = task_vocabulary(specs, base_vocab)
    if replay_tasks is None:
        replay_tasks = [t for t in available_tasks() if t not in {s.name for s in specs}]
    t0 = time.perf_counter()
    samples = cache_scenes(work_dir / f"train_{replay_scenes}_s{seed}_r{RENDERS_VERSION}.h5",
                           lambda s: training_scenes(replay_scenes, seed, base_vocab.colours, start=s),
                           replay_scenes) if replay_scenes else []
    for name in replay_tasks if replay_per_task else []:
        samples += task_renders(load_task(name), replay_per_task, "train", seed, vocab, work_dir, variants=4)
    for spec in specs:
        samples += task_renders(spec, scenes_per_task, "train", seed, vocab, work_dir, variants=4)
    render_seconds = time.perf_counter() - t0
    cfg = TrainConfig(steps=steps, threads=threads, camouflage_prob=camouflage, **SEGMENTER_EXTEND)
    t1 = time.perf_counter()
    after = train_embedded(samples, cfg, out_dir, seed=seed, resume=True, vocabulary=vocab, init_from=base)
    train_seconds = time.perf_counter() - t1
    if vocab != load_vocabulary():  # a segmenter of the shipped vocabulary carries none of its own
        save_vocabulary(vocab, Path(out_dir) / VOCABULARY_FILE)
    after.colours = fit_colour_model(samples, vocab)
    write_json(Path(out_dir) / COLOURS_FILE, after.colours.to_json())
    after.vocabulary = vocab

    old_cache = work_dir / f"eval_unseen_{eval_per_task}_s{seed + 1}_r{RENDERS_VERSION}.h5"
    old = segmenter_eval_scenes(eval_per_task, seed=seed + 1, cache=old_cache)
    n_old = len(old)
    metrics: dict = {
        "tasks": [s.name for s in specs], "added_categories": added,
        "base": "shipped" if base == DEFAULT_EMBEDDED_WEIGHTS else str(base), "camouflage": camouflage,
        "train_scenes": len(samples), "steps": steps, "seed": seed,
        "render_seconds": round(render_seconds, 1), "train_seconds": round(train_seconds, 1),
        "base_categories": {
            "before": _summary(evaluate_segmenter(before, old, base_vocab, num_scenes=n_old, seed=seed)),
            "after": _summary(evaluate_segmenter(after, old, base_vocab, num_scenes=n_old, seed=seed)),
        },
        "tasks_unseen": {},
    }
    for spec in specs:
        scenes = task_renders(spec, eval_per_task, "unseen", seed + 1, vocab, work_dir)
        metrics["tasks_unseen"][spec.name] = {
            "before": _summary(evaluate_segmenter(before, scenes, vocab, num_scenes=len(scenes), seed=seed)),
            "after": _summary(evaluate_segmenter(after, scenes, vocab, num_scenes=len(scenes), seed=seed)),
        }
    write_json(Path(out_dir) / "evaluation.json", metrics)
    return metrics


def _summary(metrics: dict) -> dict:
    """The evaluation's headline numbers and the present categories' default-prompt mIoU."""
    keep = ("miou_default", "miou_held_out", "miou_colour", "absent_rejection", "num_scenes")
    out = {k: round(v, 4) if isinstance(v, float) else v for k, v in metrics.items() if k in keep}
    out["per_category"] = {c: v["iou"] for c, v in metrics["per_category"].items() if v["iou"] is not None}
    return out
