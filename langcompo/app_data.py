"""``langcompo import ...`` and ``langcompo med``: demonstrations recorded elsewhere.

``import maniskill`` reads ManiSkill's ``trajectory.h5`` + ``.json``; ``import folder`` reads a user's
recording folders (layout in :mod:`langcompo.importers.folder`). Both write langcompo's HDF5
dataset. ``med`` measures a trained run on held-out recordings, the check for data with no
simulator to execute in.
"""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

from langcompo import checks

import_app = typer.Typer(
    no_args_is_help=True, help="Import demonstrations recorded elsewhere into a dataset."
)
out = Console()
# shared with generate and execute
SearchOpt = typer.Option(
    None, "--search", help='A JSON file of latent-search settings to generate with in place of the run\'s, '
                           'e.g. {"window_margin": null} (docs/config.md).')


@import_app.command("maniskill")
def import_maniskill(
    file: Path = typer.Argument(..., help="ManiSkill's trajectory .h5 (its .json beside it)."),
    task: str = typer.Option(
        ..., "--task", help="The stock task of the episodes (pick_cube, stack_cube, ...)."
    ),
    out_path: Path = typer.Option(..., "--out", help="HDF5 dataset to write."),
    overwrite: bool = typer.Option(False, help="Replace an existing file."),
    limit: int | None = typer.Option(None, min=1, help="Import only the first N episodes."),
) -> None:
    """Replay ManiSkill's recorded episodes in the task's env and write them as a dataset."""
    from langcompo.importers import import_maniskill as run

    report = run(checks.maniskill_file(file), task, out_path, overwrite, limit)
    out.print(
        f"imported {report.demos} of {report.episodes} episodes into {report.path} "
        f"(dropped: {report.dropped or 'none'})"
    )


@import_app.command("folder")
def import_folder(
    folder: Path = typer.Argument(
        ..., help="One sub-folder per demonstration (langcompo/importers/folder.py)."
    ),
    task_spec: str = typer.Option(..., "--task-spec", help="The task the recordings are of."),
    out_path: Path = typer.Option(..., "--out", help="HDF5 dataset to write."),
    overwrite: bool = typer.Option(False, help="Replace an existing file."),
    segmenter: str = typer.Option("embedded", help="Backend that makes the masks a recording lacks."),
) -> None:
    """Read a folder of a user's own recordings (image, TCP path, optional masks) into a dataset."""
    from langcompo.importers.folder import import_folder as run

    n = run(folder, task_spec, out_path, overwrite, checks.segmenter_name(segmenter))
    out.print(f"imported {n} demonstrations into {out_path}")


def med(
    model: Path = typer.Option(..., "--model", help="A run folder from `langcompo train`."),
    data: Path = typer.Option(..., "--data", help="Held-out demonstrations of the run's task."),
    segmenter: str = typer.Option("oracle", help="oracle (the dataset's masks) or a text-grounded backend."),
    search_file: Path | None = SearchOpt,
) -> None:
    """MED (cm) of a run on held-out demonstrations: the check where there is no simulator."""
    from langcompo.data.dataset import load_dataset
    from langcompo.evaluate.metrics import heldout_med
    from langcompo.evaluate.policies import OursPolicy

    run = checks.search_settings(checks.run_folder(model), search_file)
    # held out of the task the run was trained on: the same spec version, not only the same name
    heldout = load_dataset(checks.existing_file(data, "dataset"), task=run.spec.name,
                           spec_digest=run.spec.digest)
    checks.dataset_instances(run.spec.name, data)  # every instance its demonstrations name, known
    result = heldout_med(OursPolicy(run, "ours", checks.segmenter_name(segmenter)), run.spec, heldout)
    out.print(
        f"MED {result['mean']:.2f} ± {result['std']:.2f} cm over {result['n']} demonstrations"
        f" ({result['not_found']} with a prompt that matched nothing)"
    )
