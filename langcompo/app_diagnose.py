"""``langcompo diagnose RUN``: a table of where each episode of a trained run fails.

The measuring is :mod:`langcompo.evaluate.diagnose`; this module checks the options, prints the
per-episode table and the summary, and writes the records with ``--json``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich import box
from rich.console import Console
from rich.table import Table

from langcompo import checks
from langcompo.errors import LangcompoError

out = Console()


def _cell(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _mean_std(entry: dict[str, float] | None, digits: int = 2) -> str:
    if entry is None:
        return "-"
    return f"{entry['mean']:.{digits}f} ± {entry['std']:.{digits}f} (n={entry['n']})"


def episode_table(records: list[dict[str, Any]], slots: list[str]) -> Table:
    """One row per episode: success, the IoUs that were measured (one value per slot, in spec order,
    so any number of slots fits a terminal), the grasp and goal errors."""
    ious = [(key, label) for key, label in (("segment_iou", "segmenter\nIoU"), ("model_iou", "model\nIoU"))
            if any(r[key] for r in records)]
    yaw = any(r["grasp_yaw_error_deg"] is not None for r in records)
    caption = f"IoU: one value per slot ({', '.join(slots)})" if ious else None
    table = Table("seed", "success", box=box.SIMPLE_HEAD, caption=caption, caption_justify="left")
    for _, label in ious:
        table.add_column(label, justify="right")
    for header in ("grasp\nxy cm", "grasp\nz cm", *(["grasp\nyaw °"] if yaw else []), "goal\nxy cm"):
        table.add_column(header, justify="right")
    for r in records:
        mark = "[green]yes[/]" if r["success"] else "[red]no[/]"
        mark += " (not found)" if "not_found" in r else ""
        cells = [str(r["seed"]), mark]
        cells += [" ".join(_cell((r[key] or {}).get(name)) for name in slots) for key, _ in ious]
        cells += [_cell(r["grasp_xy_cm"]), _cell(r["grasp_z_cm"])]
        cells += [_cell(r["grasp_yaw_error_deg"], 1)] if yaw else []
        cells.append(_cell(r["goal_xy_cm"]))
        table.add_row(*cells)
    return table


def summary_lines(summary: dict[str, Any]) -> list[str]:
    """The summary: success, then each measure's mean ± std over the episodes that have it."""
    unfound = summary["not_found"]
    lines = [f"success {summary['successes']}/{summary['episodes']} = {summary['success_rate']:.2f}"
             + (f" ({unfound} with a prompt that matched nothing)" if unfound else "")]
    for key, label in (("segment_iou", "segmenter IoU"), ("model_iou", "model IoU")):
        for name, entry in summary.get(key, {}).items():
            lines.append(f"{label} {name}: {_mean_std(entry, 3)}")
    for key, label in (("grasp_xy_cm", "grasp xy error (cm)"), ("grasp_z_cm", "grasp z offset (cm)"),
                       ("grasp_yaw_error_deg", "grasp yaw error (deg)"),
                       ("goal_xy_cm", "goal xy error (cm)")):
        if key in summary:
            lines.append(f"{label}: {_mean_std(summary[key])}")
    return lines


def diagnose(
    run: Path = typer.Argument(..., help="A run folder from `langcompo train`."),
    episodes: int = typer.Option(20, help="Scenes to run (consecutive seeds)."),
    episode_seed: int = typer.Option(
        100, help="Seed of the first scene (100: the scenes `langcompo evaluate` measures success on)."),
    split: str = typer.Option("unseen", help="Instances to build the scenes from: train or unseen."),
    segmenter: str | None = typer.Option(
        None, help="oracle, embedded, grounded-sam, or an embedded weights folder (default: the run's)."),
    instances: Path | None = typer.Option(
        None, "--instances", help="A user's instance YAML in place of the run's or tasks/instances.yaml."),
    json_path: Path | None = typer.Option(None, "--json", help="Also write the per-episode records here."),
) -> None:
    """Run a trained run on simulated scenes and show per episode where it fails: mask IoUs, grasp and goal
    errors, and their mean ± std."""
    from langcompo.evaluate.diagnose import diagnose as run_diagnosis
    from langcompo.evaluate.diagnose import summarize
    from langcompo.io import write_json
    from langcompo.sim.instance_record import run_instances_file

    checks.execute_options(episodes, split)
    if segmenter is not None:
        checks.segmenter_name(segmenter)
    checks.instances_file(instances)
    if json_path is not None and json_path.is_dir():
        raise LangcompoError(f"--json {json_path} is a folder; give a file name")
    trained = checks.run_folder(run)
    instances = instances or run_instances_file(run)
    seeds = list(range(episode_seed, episode_seed + episodes))
    records = run_diagnosis(trained, seeds, split, segmenter, instances)
    summary = summarize(records)
    out.print(episode_table(records, list(trained.spec.slot_names)))
    for line in summary_lines(summary):
        out.print(line, highlight=False)
    if json_path is not None:
        used = None if trained.volume else segmenter or trained.config.segmenter  # a 3-D run segments nothing
        write_json(json_path, {"run": str(run), "task": trained.task, "split": split, "segmenter": used,
                               "summary": summary, "episodes": records})
        out.print(f"wrote {json_path}")
