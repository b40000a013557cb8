"""Whole trials and the ``langcompo trial`` command: play a script on a :class:`TrialSession`,
summarise the success per step index, print the table."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from langcompo.errors import LangcompoError, print_error
from langcompo.io import write_json
from langcompo.pipeline import Run
from langcompo.sim.objects import load_instances
from langcompo.trial.prompts import find_trial_script
from langcompo.trial.script import TrialScript
from langcompo.trial.session import StepResult, TrialSession, trial_layout


def step_summary(rows: list[StepResult]) -> dict[str, Any]:
    """Success per step index across scenes (the paper reports 3 executions x 5 trials) and overall."""
    by_step: dict[int, list[bool]] = {}
    for r in rows:
        by_step.setdefault(r.step, []).append(r.success)
    return {
        "per_step": [{"step": k, "successes": int(sum(v)), "trials": len(v),
                      "success_rate": float(np.mean(v))} for k, v in sorted(by_step.items())],
        "successes": int(sum(r.success for r in rows)),
        "steps": len(rows),
        "not_found": int(sum(not r.all_found for r in rows)),
        "success_rate": float(np.mean([r.success for r in rows])) if rows else 0.0,
    }


def run_trial(
    script: TrialScript,
    run: Run,
    segmenter: str | None = None,
    instances_file: str | Path | None = None,
    out_dir: Path | None = None,
    video: bool = False,
) -> dict[str, Any]:
    """Play every scene and step of ``script``; returns the report (also ``out_dir/results.json``)."""
    from langcompo.progress import progress_bar

    if run.task != script.task:
        raise LangcompoError(f"{run.folder} is a model of task {run.task}, not {script.task} (the trial "
                             f"script's)")
    session = TrialSession(run, segmenter or script.segmenter, instances_file, script.split)
    rows: list[StepResult] = []
    total = sum(len(s.steps) for s in script.scenes)
    try:
        with progress_bar(f"trial {script.task}", total) as advance:
            for i, scene in enumerate(script.scenes, start=1):
                session.reset(scene.objects, scene.seed)
                for j, st in enumerate(scene.steps, start=1):
                    step_dir = None if out_dir is None else Path(out_dir) / f"scene_{i:02d}" / f"step_{j:02d}"
                    rows.append(session.step(list(st.prompts), st.segmenter, step_dir, video))
                    advance(1, success=float(np.mean([r.success for r in rows])))
    finally:
        session.close()
    report = {"task": script.task, "script": script.source, "model": str(run.folder),
              "segmenter": session.segmenter_name,
              "summary": step_summary(rows), "steps": [r.to_json() for r in rows]}
    if out_dir is not None:
        write_json(Path(out_dir) / "results.json", report)
    return report


def results_table(rows: list[dict[str, Any]], title: str) -> Table:
    """A rich table of step rows (``StepResult.to_json`` dicts): scene, step, prompts, found, success,
    seconds."""
    table = Table(title=title)
    for col, justify in (("scene", "right"), ("step", "right"), ("prompts", "left"), ("found", "left"),
                         ("success", "left"), ("seconds", "right")):
        table.add_column(col, justify=justify)
    for r in rows:
        missing = [p for p, f in zip(r["prompts"], r["found"]) if not f]
        found = "[green]found[/]" if not missing else "[red]not found: " + ", ".join(missing) + "[/]"
        success = "[green]success[/]" if r["success"] else "[red]failure[/]"
        table.add_row(str(r["scene"]), str(r["step"]), ", ".join(r["prompts"]), found, success,
                      f"{r['seconds']:.1f}")
    return table


def trial_command(
    script: Path | str,
    model: Path | None = None,
    segmenter: str | None = None,
    out_dir: Path | None = None,
    instances: Path | None = None,
    video: bool = False,
    console: Console | None = None,
) -> int:
    """``langcompo trial SCRIPT|TASK [--model RUN] [--segmenter NAME] [--out DIR] [--instances FILE]
    [--video]``.

    ``SCRIPT``: a trial script file; a task name plays ``prompts/trials/<task>.yaml``, or where none
    is written the script derived from the task spec. Plays the script, prints the per-step table
    and the success per step index, writes ``DIR/results.json`` (and per step
    ``DIR/scene_XX/step_YY/`` with panel.png, trajectory and, with ``video``, rollout.mp4). Returns
    the exit code: 0 when every step succeeded, 1 when some failed or matched nothing, 2 on bad
    input (a one-line ``error: ...`` on stderr, nothing written).
    """
    console = console or Console()
    try:
        parsed = find_trial_script(script, load_instances(instances) if instances is not None else None)
        folder = model if model is not None else parsed.model
        if folder is None:
            raise LangcompoError(f"{script} names no model: pass --model RUN")
        if out_dir is not None and Path(out_dir).exists() and any(Path(out_dir).iterdir()):
            raise LangcompoError(f"{out_dir} exists and is not empty; choose another --out")
        run = Run.load(folder, task=parsed.task)
        instance_set = load_instances(instances or run.spec.instances_path())
        for scene in parsed.scenes:  # every scene must be buildable before anything runs
            trial_layout(run.spec, instance_set, scene.objects, scene.seed, parsed.split)
        report = run_trial(parsed, run, segmenter, instances, out_dir, video)
    except LangcompoError as exc:
        print_error(exc)
        return 2
    console.print(results_table(report["steps"], f"trial {parsed.task}: {script}"))
    summary = report["summary"]
    per_step = "  ".join(f"step {s['step']}: {s['successes']}/{s['trials']}" for s in summary["per_step"])
    console.print(f"{per_step}  |  all: {summary['successes']}/{summary['steps']} = "
                  f"{summary['success_rate']:.2f}")
    if out_dir is not None:
        console.print(f"wrote {Path(out_dir) / 'results.json'}")
    return 0 if summary["successes"] == summary["steps"] else 1
