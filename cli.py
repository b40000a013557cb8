"""The ``langcompo`` command line: parse, call ``langcompo.pipeline`` / the stage packages, print.

Errors a user can cause are :class:`~langcompo.errors.LangcompoError`: one line on stderr, exit 2.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from langcompo.errors import LangcompoError

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Compositional motion generation from a few demonstrations.")
out = Console()
err = Console(stderr=True)

InstancesOpt = typer.Option(None, "--instances", help="A user's instance YAML in place of tasks/instances.yaml.")


@app.command()
def doctor(render: bool = typer.Option(True, help="Also run a test render.")) -> None:
    """Python, torch, ManiSkill, the Vulkan device, and a test render, with the fix when one fails."""
    from langcompo.doctor import run_checks

    checks = run_checks(render=render)
    table = Table("check", "ok", "detail")
    for c in checks:
        table.add_row(c.name, "[green]yes[/]" if c.ok else "[red]no[/]", c.detail + (f"\n[yellow]fix:[/] {c.fix}" if c.fix else ""))
    out.print(table)
    if not all(c.ok for c in checks):
        raise typer.Exit(1)


@app.command()
def tasks() -> None:
    """List the tasks under tasks/ with their slots and trajectory length."""
    from langcompo.sim.spec import available_tasks, load_task

    table = Table("task", "env", "slots (prompt)", "T", "demonstrator")
    for name in available_tasks():
        s = load_task(name)
        table.add_row(name, s.env_id, ", ".join(f"{x.name} ({x.prompt})" for x in s.slots), str(s.T), s.demonstrator)
    out.print(table)


@app.command()
def collect(
    task: str = typer.Argument(..., help="Task name (see `langcompo tasks`)."),
    demos: int = typer.Option(20, "--demos", "-n", help="Number of successful demonstrations."),
    split: str = typer.Option("train", help="train (boundary-covering layouts) or unseen (uniform, unseen instances)."),
    seed: int = typer.Option(0, help="Seed of the layouts and episodes."),
    out_path: Path = typer.Option(..., "--out", help="HDF5 file to write."),
    overwrite: bool = typer.Option(False, help="Replace an existing file."),
    instances: Optional[Path] = InstancesOpt,
) -> None:
    """Record demonstrations into one HDF5 file (resumable; refuses to overwrite unless asked)."""
    from langcompo.sim.collect import collect as run

    report = run(task, demos, split, seed, out_path, overwrite, instances)
    resumed = f", resumed after {report.resumed_from}" if report.resumed_from else ""
    out.print(f"wrote {report.demos} {task} demonstrations to {report.path} (dropped: {report.dropped or 'none'}{resumed})")


@app.command()
def replay(
    dataset: Path = typer.Argument(..., help="A dataset written by `langcompo collect`."),
    limit: Optional[int] = typer.Option(None, help="Replay only the first N demonstrations."),
    instances: Optional[Path] = InstancesOpt,
) -> None:
    """Run recorded TCP trajectories through the common executor and report ManiSkill's success."""
    from langcompo.sim.collect import replay as run

    report = run(dataset, limit, instances)
    out.print(f"replayed {len(report.successes)} demonstrations: success {sum(report.successes)}/{len(report.successes)} ({report.rate:.2f})")


@app.command()
def demo(
    out_dir: Path = typer.Option(Path("runs/demo"), "--out", help="Where the demo writes its files."),
) -> None:
    """The main job of `make demo`: collect three ball_in_box demonstrations and replay them."""
    from langcompo.sim.collect import collect as run_collect
    from langcompo.sim.collect import replay as run_replay

    path = out_dir / "ball_in_box_demo.h5"
    report = run_collect("ball_in_box", 3, "train", 0, path, overwrite=True)
    out.print(f"collected {report.demos} demonstrations into {path}")
    rep = run_replay(path)
    out.print(f"replay success: {sum(rep.successes)}/{len(rep.successes)}")
    if rep.rate < 1.0:
        raise typer.Exit(1)


def main() -> None:
    """Console-script entry point: user errors become one line and exit code 2."""
    from langcompo.sim.runtime import prepare_environment

    prepare_environment()
    try:
        app(standalone_mode=False)
    except LangcompoError as exc:
        err.print(f"error: {exc}", markup=False, highlight=False, soft_wrap=True)
        sys.exit(2)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except (typer.Abort, KeyboardInterrupt):
        err.print("interrupted")
        sys.exit(130)
    except Exception as exc:  # click usage errors
        import click

        if isinstance(exc, click.ClickException):
            exc.show()
            sys.exit(exc.exit_code)
        raise


if __name__ == "__main__":
    main()
