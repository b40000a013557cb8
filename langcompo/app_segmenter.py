"""``langcompo segmenter ...``: the embedded text-grounded segmenter's own commands.

``train`` reproduces the shipped weights (procedural scenes, then the shipped tasks' envs, then
the hardest of those again);
``extend`` teaches a segmenter the categories and instances of a user's tasks from renders of
their envs, keeping what it knew; ``evaluate`` measures one on unseen instances.
"""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

out = Console()

segmenter_app = typer.Typer(no_args_is_help=True, help="The embedded text-grounded segmenter.")


@segmenter_app.command("train")
def segmenter_train(
    out_dir: Path | None = typer.Option(
        None, "--out", help="Checkpoint folder (default: the shipped weights' folder)."),
    scenes: int = typer.Option(
        2000, min=1, help="ManiSkill training scenes to render (cached under runs/segmenter)."),
    steps: int = typer.Option(2500, min=1, help="Training steps from scratch (the shipped weights: 2500)."),
    finetune_steps: int = typer.Option(
        1000, min=0, help="Fine-tuning steps with hard negatives after them (shipped: 1000; 0: none)."),
    seed: int = typer.Option(0),
    threads: int = typer.Option(
        2, min=1, help="Torch threads (1 is less slowed by other jobs on a shared machine)."),
) -> None:
    """Reproduce the shipped embedded segmenter: render, train, fine-tune, extend to every task, refine."""
    from langcompo.pipeline import train_segmenter
    from langcompo.segment.builder import DEFAULT_EMBEDDED_WEIGHTS

    metrics = train_segmenter(out_dir or DEFAULT_EMBEDDED_WEIGHTS, scenes=scenes, steps=steps, seed=seed,
                              finetune_steps=finetune_steps, threads=threads)
    out.print({k: round(v, 3) if isinstance(v, float) else v for k, v in metrics.items()})


@segmenter_app.command("extend")
def segmenter_extend(
    task: list[str] = typer.Option(..., "--task", help="A task (name or spec path) to extend to; repeat it."),
    out_dir: Path = typer.Option(..., "--out", help="Folder of the extended segmenter."),
    base: Path | None = typer.Option(None, help="Segmenter to extend (default: the shipped weights)."),
    work_dir: Path = typer.Option(Path("runs/segmenter"), help="Render caches (reused, resumable)."),
    scenes: int = typer.Option(80, min=1, help="Renders of each task's own env (train instances, varied)."),
    replay: int = typer.Option(600, min=0, help="Procedural scenes of the base categories replayed."),
    replay_per_task: int = typer.Option(20, min=0, help="Renders of every other shipped task replayed."),
    steps: int = typer.Option(600, min=1, help="Fine-tuning steps from the base weights."),
    eval_per_task: int = typer.Option(20, min=1, help="Unseen-instance renders per task to evaluate on."),
    seed: int = typer.Option(0),
    threads: int = typer.Option(2, min=1, help="Torch threads."),
    camouflage: float = typer.Option(0.0, min=0.0, max=1.0,
                                     help="Chance a training object is recoloured like the table around it."),
) -> None:
    """Teach a segmenter a task's categories and instances (renders of its env), keeping the old ones."""
    from langcompo.segment.recipe import extend_segmenter

    metrics = extend_segmenter(task, out_dir, base=base, work_dir=work_dir, scenes_per_task=scenes,
                               replay_scenes=replay, replay_per_task=replay_per_task, steps=steps,
                               eval_per_task=eval_per_task, seed=seed, threads=threads, camouflage=camouflage)
    for label, part in [("base categories", metrics["base_categories"]),
                        *[(f"{t} (unseen)", v) for t, v in metrics["tasks_unseen"].items()]]:
        b, a = part["before"], part["after"]
        out.print(f"{label}: mIoU {b['miou_default']:.3f} -> {a['miou_default']:.3f}, "
                  f"absent rejected {b['absent_rejection']:.3f} -> {a['absent_rejection']:.3f}")
    out.print(f"added categories: {', '.join(metrics['added_categories']) or 'none'}; "
              f"render {metrics['render_seconds']:.0f} s, train {metrics['train_seconds']:.0f} s; "
              f"evaluation in {out_dir / 'evaluation.json'}")


@segmenter_app.command("evaluate")
def segmenter_evaluate(
    weights: Path | None = typer.Option(None, help="Checkpoint folder (default: the shipped weights)."),
    per_task: int = typer.Option(30, min=1, help="Unseen-instance scenes per task."),
    task: list[str] | None = typer.Option(
        None, "--task", help="Evaluate on renders of these tasks' own envs (default: the generic renders of "
                             "ball_in_box, cup_on_paper, pick_to_bowl)."),
    seed: int = typer.Option(1),
    anchor_temperature: float | None = typer.Option(
        None, help="Override the weights' vocabulary-anchoring temperature (0: raw sentence embeddings)."),
) -> None:
    """mIoU (default and held-out phrasings, colour prompts), absent-object rejection, on unseen instances."""
    from dataclasses import replace

    from langcompo.pipeline import segmenter_eval_scenes
    from langcompo.segment import build_segmenter
    from langcompo.segment.train import evaluate_segmenter

    seg = build_segmenter("embedded", **({"weights": weights} if weights else {}))
    if anchor_temperature is not None:
        seg.config = replace(seg.config, anchor_temperature=anchor_temperature)
    if task:
        from langcompo.segment.recipe import task_renders
        from langcompo.segment.vocabulary import load_vocabulary
        from langcompo.sim.spec import load_task

        vocab = seg.vocabulary or load_vocabulary()
        scenes = [s for t in task for s in task_renders(load_task(t), per_task, "unseen", seed, vocab,
                                                        Path("runs/segmenter"))]
    else:
        vocab = None
        scenes = segmenter_eval_scenes(per_task, seed)
    metrics = evaluate_segmenter(seg, scenes, vocab, num_scenes=len(scenes), seed=seed)
    out.print({k: round(v, 3) if isinstance(v, float) else v for k, v in metrics.items()})
