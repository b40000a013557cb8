"""The ``langcompo`` command line (the Typer app): parse, check, call the pipeline / stage packages, print.

Errors a user can cause are :class:`~langcompo.errors.LangcompoError`: one line on stderr, exit 2;
usage errors (a missing or unknown option, a bad value) get Typer's short usage message, exit 2.
Inputs are checked (:mod:`langcompo.checks`) before a command writes anything.
"""

from __future__ import annotations

import sys
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from langcompo import app_data, app_diagnose, app_segmenter, checks
from langcompo.app_data import SearchOpt
from langcompo.errors import LangcompoError, print_error

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Compositional motion generation from a few demonstrations.")
out = Console()
err = Console(stderr=True)

InstancesOpt = typer.Option(None, "--instances",
                            help="A user's instance YAML in place of tasks/instances.yaml.")
SegmenterOpt = typer.Option(None, help="embedded, grounded-sam, oracle, or an embedded weights folder.")
InstructionOpt = typer.Option(
    None, "--instruction", "-i", help='Plain English in place of --prompt: "put the red ball in the box".')


def _prompts(spec, prompt: list[str] | None, instruction: str | None) -> list[str] | None:
    """The prompts of ``--prompt`` or ``--instruction`` (one per slot), or None for the task's defaults."""
    if instruction is not None and prompt:
        raise LangcompoError("give --prompt or --instruction, not both")
    if instruction is not None:
        from langcompo.segment.instruction import instruction_prompts

        return instruction_prompts(spec, instruction)
    if prompt and len(prompt) != len(spec.slots):
        raise LangcompoError(f"{spec.name} has {len(spec.slots)} slots ({', '.join(spec.slot_names)}): "
                             f"give one --prompt each, not {len(prompt)}")
    return list(prompt) if prompt else None


@app.command()
def doctor(render: bool = typer.Option(True, help="Also run a test render.")) -> None:
    """Python, torch, ManiSkill, the Vulkan device, and a test render, with the fix when one fails."""
    from langcompo.doctor import run_checks

    checks = run_checks(render=render)
    table = Table("check", "ok", "detail")
    for c in checks:
        fix = f"\n[yellow]fix:[/] {c.fix}" if c.fix else ""
        table.add_row(c.name, "[green]yes[/]" if c.ok else "[red]no[/]", c.detail + fix)
    out.print(table)
    if not all(c.ok for c in checks):
        raise typer.Exit(1)


@app.command()
def tasks(
    folder: Path | None = typer.Option(None, "--dir", help="Also list the task specs in this folder "
                                       "(LANGCOMPO_TASKS_PATH's folders are always listed)."),
) -> None:
    """List the tasks (tasks/, LANGCOMPO_TASKS_PATH, --dir) with their slots and trajectory length."""
    from langcompo.sim.spec import available_tasks

    if folder is not None and not folder.is_dir():
        raise LangcompoError(f"no folder {folder}")
    table = Table("task", "env", "slots (prompt)", "T", "demonstrator")
    for name in available_tasks(folder):
        path = folder / f"{name}.yaml" if folder is not None else None
        s = checks.task_spec(str(path) if path is not None and path.is_file() else name)
        slots = ", ".join(f"{x.name} ({x.prompt})" for x in s.slots)
        table.add_row(name, s.env_id, slots, str(s.T), s.demonstrator)
    out.print(table)


@app.command()
def collect(
    task: str = typer.Argument(..., help="Task name (see `langcompo tasks`)."),
    demos: int | None = typer.Option(
        None, "--demos", "-n", help="Number of successful demonstrations (20; with --grid the grid's 3^n)."),
    split: str = typer.Option(
        "train", help="train (boundary-covering layouts) or unseen (uniform, unseen instances)."),
    seed: int = typer.Option(0, help="Seed of the layouts and episodes."),
    out_path: Path = typer.Option(..., "--out", help="HDF5 file to write."),
    overwrite: bool = typer.Option(False, help="Replace an existing file."),
    uniform: bool = typer.Option(
        False, help="Uniform positions even for the train split (held-out scenes of training objects)."),
    grid: bool = typer.Option(
        False, help="Every {min, mid, max} combination of the task parameters (NFMP (Grid) training)."),
    instances: Path | None = InstancesOpt,
) -> None:
    """Record demonstrations into one HDF5 file (resumable; refuses to overwrite unless asked)."""
    from langcompo.sim.collect import collect as run
    from langcompo.sim.layout import grid_parameters

    spec = checks.task_spec(task)
    checks.instances_file(instances)
    if demos is None:
        demos = 3 ** len(grid_parameters(spec)) if grid else 20
    report = run(task, demos, split, seed, out_path, overwrite, instances, uniform, grid)
    resumed = f", resumed after {report.resumed_from}" if report.resumed_from else ""
    out.print(f"wrote {report.demos} {task} demonstrations to {report.path} "
              f"(dropped: {report.dropped or 'none'}{resumed})")


@app.command()
def replay(
    dataset: Path = typer.Argument(..., help="A dataset written by `langcompo collect`."),
    limit: int | None = typer.Option(None, help="Replay only the first N demonstrations."),
    instances: Path | None = InstancesOpt,
) -> None:
    """Run recorded TCP trajectories through the common executor and report ManiSkill's success."""
    from langcompo.sim.collect import replay as run

    checks.instances_file(instances)
    report = run(dataset, limit, instances)
    n = len(report.successes)
    out.print(f"replayed {n} demonstrations: success {sum(report.successes)}/{n} ({report.rate:.2f})")


@app.command()
def demo(
    out_dir: Path = typer.Option(Path("runs/demo"), "--out", help="Where the demo writes its files."),
    video: bool = typer.Option(False, help="Also write an mp4 of the rollout."),
) -> None:
    """The main job of `make demo`: the shipped ball_in_box model on the shipped example image.

    Segments the image with the prompts "ball" and "box", generates the trajectory, writes the
    panel and trajectory, executes it in the example's ManiSkill scene and prints the success.
    """
    from langcompo.pipeline import run_demo

    report = run_demo(out_dir, video=video)
    out.print(f"segmenter: {report['segmenter']}; search {report['per_object_s']:.2f} s per object")
    mp4 = ", rollout.mp4" if video else ""
    out.print(f"wrote {out_dir}/ (panel.png, trajectory.json, trajectory.npz{mp4})")
    mark = "[green]success[/]" if report["success"] else "[red]failure[/]"
    out.print(f"execution in ManiSkill: {mark} ({report['seconds']:.1f} s)")
    if not report["success"]:
        raise typer.Exit(1)


@app.command()
def train(
    task: str = typer.Argument(..., help="Task name."),
    data: Path = typer.Option(..., "--data", help="Training dataset from `langcompo collect`."),
    out_dir: Path = typer.Option(
        ..., "--out", help="Run folder (resumed if it holds an unfinished run with the same settings)."),
    perception: str | None = typer.Option(
        None, help="segmenter (prompts -> colorized images) or rgb (images + coarse masks); default: the "
             "task's (segmenter). Not for a task scanned in 3-D."),
    segmenter: str | None = typer.Option(
        None, help="Backend that segments the demonstration images: embedded, grounded-sam, oracle or a "
             "weights folder; default: the task's (embedded). Not for a task scanned in 3-D."),
    seed: int = typer.Option(0, help="Training seed."),
    recipe: str | None = typer.Option(
        None, help="Named recipe to train with (docs/config.md, Recipes); default: the task spec's "
             "(`paper` where it names none)."),
    config: Path | None = typer.Option(
        None, help="A JSON PipelineConfig, possibly partial: fields it does not name (nested ones too) keep "
             "the recipe's."),
    instances: Path | None = typer.Option(
        None, "--instances", help="Instance YAML of the dataset's objects (default: the dataset's own)."),
) -> None:
    """Segment the demonstrations, train the scene model, relabel the latents, train the motion model."""
    from langcompo.data.dataset import dataset_instances
    from langcompo.io import output_lock
    from langcompo.pipeline import train as run_train
    from langcompo.sim.instance_record import save_run_instances
    from langcompo.sim.objects import load_instances

    cfg = checks.train_config(task, data, config, perception, segmenter, seed, recipe)
    checks.dataset_instances(task, data, checks.instances_file(instances))
    with output_lock(out_dir):  # the run folder's one writer, up to its instances.yaml
        run = run_train(task, data, out_dir, cfg)
        # <run>/instances.yaml (a user's instances only): execute, trial and shell rebuild scenes from it
        save_run_instances(dataset_instances(data), out_dir, instances,
                           load_instances(run.spec.instances_path()))
    out.print(f"trained {task} on {run.header['demos']} demonstrations into {out_dir}")


@app.command()
def generate(
    image: Path | None = typer.Argument(
        None, help="Scene image (PNG/JPEG), the task camera's view (2-D models)."),
    scan: Path | None = typer.Option(
        None, "--scan", help="A fused point cloud (.ply, or .npz with points [P, 3], and boxes [N, 2, 3] "
             "for an anchored model) in place of an image (3-D models)."),
    view: list[Path] = typer.Option(
        None, "--view", help="The image of a further scene camera of the task (its spec's views, in "
             "order), repeatable: a model trained on several views needs every one."),
    prompt: list[str] = typer.Option(
        None, "--prompt", "-p", help="One prompt per object slot, in the task's slot order."),
    instruction: str | None = InstructionOpt,
    model: Path = typer.Option(..., "--model", help="A run folder from `langcompo train`."),
    segmenter: str | None = typer.Option(
        None, help="embedded, grounded-sam or an embedded weights folder (oracle needs a live scene: use "
                   "execute)."),
    out_dir: Path = typer.Option(..., "--out", help="Folder for the trajectory, images and panel."),
    as_json: bool = typer.Option(False, "--json", help="Print the trajectory JSON on stdout."),
    search_file: Path | None = SearchOpt,
) -> None:
    """A prompt and an image in, a trajectory out (JSON + npz, colorized image, masks, panel); or a scan in
    (3-D models)."""
    from langcompo.pipeline import load_image, write_generation
    from langcompo.pipeline.perception import ViewImage
    from langcompo.segment import build_segmenter

    if (image is None) == (scan is None):
        both = ", not both" if image else ""
        raise LangcompoError(f"give a scene image or --scan FILE{both}")
    run = checks.search_settings(checks.run_folder(model), search_file)
    prompts = _prompts(run.spec, prompt, instruction)
    if scan is not None or run.volume:
        from langcompo.pipeline import generate_from_scan, load_scan_file, write_volume_generation

        if scan is None:
            raise LangcompoError(f"{model} is a 3-D model of {run.task}: generate from a scan with "
                                 "--scan FILE")
        result = generate_from_scan(run, load_scan_file(scan, run.spec))
        paths = write_volume_generation(out_dir, result, run.spec)
        if as_json:
            print(paths["trajectory.json"].read_text())
        else:
            per_object = result.timings["per_object_s"]
            out.print(f"wrote {out_dir}/ (trajectory.json, trajectory.npz, scene.png); "
                      f"search {per_object:.2f} s per object")
        return
    run.check_views(1 + len(view or []))
    rgb, warning = load_image(image, tuple(run.header["image_size"]))
    if warning:
        err.print(f"warning: {warning}", markup=False)
    views = []
    for path, camera in zip(view or [], run.spec.views):
        extra, warning = load_image(path, (camera.height, camera.width))
        if warning:
            err.print(f"warning: {warning}", markup=False)
        views.append(extra)
    if run.config.perception == "rgb":
        raise LangcompoError(f"{model} was trained on rgb images with dataset masks; generate from images "
                             "needs a segmenter-trained run")
    # A run whose demonstrations the simulator's ground truth segmented segments a plain image with text.
    name = segmenter or ("embedded" if run.config.segmenter == "oracle" else run.config.segmenter)
    if name == "oracle":
        raise LangcompoError("the oracle segmenter needs the simulator's ground truth: "
                             "use `langcompo execute --segmenter oracle`")
    seg = build_segmenter(name)
    prompts = prompts or run.spec.prompts
    result = run.generate(rgb, prompts, seg, views=[ViewImage(v) for v in views])
    paths = write_generation(out_dir, result, run.spec, rgb, prompts)
    if as_json:
        print(paths["trajectory.json"].read_text())
    else:
        t = result.timings
        out.print(f"wrote {out_dir}/ (trajectory.json, trajectory.npz, panel.png); "
                  f"search {t['per_object_s']:.2f} s per object")


@app.command()
def execute(
    model: Path = typer.Option(..., "--model", help="A run folder from `langcompo train`."),
    seed: int = typer.Option(0, help="Scene seed (the first of --episodes consecutive seeds)."),
    episodes: int = typer.Option(1, help="Run this many consecutive seeds and report the success rate."),
    split: str = typer.Option("unseen", help="Instances to build the scene from: train or unseen."),
    prompt: list[str] = typer.Option(None, "--prompt", "-p", help="Prompts (default: the task's)."),
    instruction: str | None = InstructionOpt,
    segmenter: str | None = SegmenterOpt,
    video: Path | None = typer.Option(None, help="Write an mp4 of the rollout (single episode)."),
    out_dir: Path | None = typer.Option(
        None, "--out", help="Also write the generation's files (single episode) or results.json."),
    instances: Path | None = InstancesOpt,
    uniform: bool = typer.Option(
        False, help="Uniform positions even for the train split (novel configurations of the training "
             "objects)."),
    search_file: Path | None = SearchOpt,
) -> None:
    """Generate for simulated scenes (photographed; scanned for 3-D models), run them in ManiSkill, report."""
    from langcompo.pipeline import execute_many
    from langcompo.sim.instance_record import run_instances_file

    checks.execute_options(episodes, split)
    if segmenter is not None:
        checks.segmenter_name(segmenter)
    if episodes > 1 and video is not None:
        raise LangcompoError("--video records a single episode; drop --episodes or --video")
    checks.instances_file(instances)
    run = checks.search_settings(checks.run_folder(model), search_file)
    prompts = _prompts(run.spec, prompt, instruction)
    instances = instances or run_instances_file(model)
    seeds = range(seed, seed + episodes)
    report = execute_many(run, seeds, split, prompts, segmenter, instances, video, out_dir,
                          uniform=uniform or None)
    for row in report["episodes"]:
        mark = "[green]success[/]" if row["success"] else "[red]failure[/]"
        if not row["success"] and "not_found" in row:
            mark += f" ({row['not_found']})"
        out.print(f"{run.task} seed {row['seed']} ({split}): {mark} in {row['seconds']:.1f} s")
    if episodes > 1:
        out.print(f"success {report['successes']}/{episodes} = {report['success_rate']:.2f}")
    if report["successes"] < episodes:
        raise typer.Exit(1)


@app.command("segment")
def segment_cmd(
    image: Path = typer.Argument(..., help="RGB image."),
    prompt: list[str] = typer.Option(..., "--prompt", "-p", help="One prompt per object."),
    out_dir: Path = typer.Option(..., "--out", help="Folder for colorized.png, mask_*.png and overlay.png."),
    segmenter: str = typer.Option("embedded", help="embedded or grounded-sam."),
    keep_background: bool = typer.Option(
        False, help="Colorize on the original image instead of a plain background."),
    weights: Path | None = typer.Option(
        None, help="Embedded segmenter checkpoint folder (default: the shipped one)."),
    model_path: Path | None = typer.Option(
        None, "--model-path", help="grounded-sam: folder holding grounding-dino and sam model folders."),
) -> None:
    """Segment an image with text prompts; write the colorized image, the masks and an overlay."""
    from langcompo.segment.command import segment_to_dir

    checks.segmenter_name(segmenter)
    options = {}
    if weights is not None:
        options["weights"] = weights
    if model_path is not None:
        options["detector"] = str(model_path / "grounding-dino")
        options["sam"] = str(model_path / "sam")
    result, paths = segment_to_dir(image, list(prompt), out_dir, segmenter, keep_background, **options)
    for p, score in zip(prompt, result.scores):
        out.print(f"{p!r}: found (score {score:.2f})")
    out.print(f"wrote {out_dir}/")


@app.command()
def trial(
    script: str = typer.Argument(
        ..., help="A trial script (prompts/trials/*.yaml), or a task name: its script, else one derived from "
                  "its spec."),
    model: Path | None = typer.Option(None, "--model", help="Run folder (default: the script's)."),
    segmenter: str | None = SegmenterOpt,
    out_dir: Path | None = typer.Option(None, "--out", help="Folder for results.json and per-step panels."),
    video: bool = typer.Option(False, help="Write an mp4 per step."),
    instances: Path | None = InstancesOpt,
) -> None:
    """Scripted trials: per step segment the scene, generate, execute, judge the named objects; a table."""
    from langcompo.sim.instance_record import run_instances_file
    from langcompo.trial import trial_command

    if segmenter is not None:
        checks.segmenter_name(segmenter)
    checks.trial_script(script, instances)
    if model is not None:
        checks.run_folder(model)
    instances = instances or (run_instances_file(model) if model is not None else None)
    raise typer.Exit(trial_command(script, model, segmenter, out_dir, instances, video))


@app.command()
def shell(
    task: str | None = typer.Argument(None, help="Task name (default: the run's; if given, it must be it)."),
    model: Path = typer.Option(..., "--model", help="Run folder from `langcompo train`."),
    seed: int = typer.Option(0, help="Scene seed."),
    segmenter: str | None = SegmenterOpt,
    out_dir: Path | None = typer.Option(
        None, "--out", help="Folder for per-step files (default runs/shell/<time>)."),
    video: bool = typer.Option(True, help="Write an mp4 per execution."),
    instances: Path | None = InstancesOpt,
) -> None:
    """Interactive prompting of a live scene of the run's task (type `help` inside)."""
    from langcompo.shell import shell_command
    from langcompo.sim.instance_record import run_instances_file

    checks.run_folder(model)
    checks.instances_file(instances)
    instances = instances or run_instances_file(model)
    raise typer.Exit(shell_command(task, model, instances, seed, segmenter, out_dir, video=video))


@app.command()
def evaluate(
    task: str = typer.Argument(..., help="Task name (see `langcompo tasks`)."),
    method: str = typer.Option(
        "ours", help="ours, ours_no_gating, cnn_film, cnn_cnmp, diffusion_policy, nfmp, dino_film."),
    demos: int = typer.Option(
        20, help="Training demonstrations (the first N of the task's training pool; nfmp: its 3^n grid)."),
    seed: int = typer.Option(0, help="Training seed."),
    episodes: int = typer.Option(20, help="Unseen-instance scenes to execute."),
    heldout: int = typer.Option(10, help="Unseen-instance demonstrations MED is measured on."),
    segmenter: list[str] = typer.Option(["oracle"], help="Test-time segmenter(s) for ours (repeatable)."),
    dino: Path | None = typer.Option(None, help="Local DINOv2 weights (for dino_film)."),
    out_dir: Path = typer.Option(Path("runs/evaluate"), "--out", help="Folder of the job (idempotent)."),
) -> None:
    """Train one method on one task and measure MED and success on unseen instances."""
    from langcompo.evaluate.data import ensure_grid_data, ensure_task_data, grid_size
    from langcompo.evaluate.jobs import Job, SweepConfig, run_job
    from langcompo.evaluate.methods import GRID

    checks.task_spec(task)
    gridded = method in GRID
    if gridded:  # trained on the whole grid over the task parameters, whatever --demos says
        demos = grid_size(task)
    try:
        config = SweepConfig(name="evaluate", tasks=(task,), methods=(method,), train_sizes=(demos,),
                             seeds=(seed,), episodes=episodes, heldout=heldout, segmenters=tuple(segmenter),
                             dino_path=str(dino or ""), pool=max(50, demos))
    except ValueError as exc:
        raise LangcompoError(str(exc)) from exc
    ensure_task_data(task, config.pool_for(task), heldout, pool=not gridded)
    if gridded:
        ensure_grid_data(task)
    result = run_job(Job(task, method, demos, seed), config, out_dir)
    for seg, med in result["med_cm"].items():
        ok = result["success"].get(seg)
        out.print(f"{task} {method} ({seg}): MED {med['mean']:.2f} ± {med['std']:.2f} cm"
                  + (f", success {ok['rate']:.2f} on {len(ok['episodes'])} unseen scenes" if ok else ""))


@app.command()
def sweep(
    manifest: Path = typer.Argument(..., help="Sweep manifest (tasks/sweeps/*.yaml)."),
    out_dir: Path | None = typer.Option(None, "--out", help="Sweep folder (default: runs/sweeps/<name>)."),
    backend: str = typer.Option("local", help="local (process pool) or ray."),
    workers: int = typer.Option(1, help="Local worker processes (torch on one thread per thread of a job)."),
    dino: Path | None = typer.Option(None, help="Local DINOv2 weights: adds the dino_film jobs."),
    task: list[str] = typer.Option([], "--task", help="Run only these of the manifest's tasks (repeatable)."),
    method: list[str] = typer.Option([], "--method", help="Run only these of its methods (repeatable)."),
    seed: list[int] = typer.Option([], "--seed", help="Run only these of its training seeds (repeatable)."),
    report_only: bool = typer.Option(
        False, "--report-only", help="Only write the report of the jobs finished so far."),
) -> None:
    """Run a sweep's jobs (idempotent, resumable) and write its report: Table I, JSON, plots."""
    from dataclasses import replace

    from langcompo.evaluate.sweep import run_sweep, write_sweep_report

    config = checks.sweep_manifest(manifest)
    if dino is not None:
        methods = tuple(dict.fromkeys((*config.methods, "dino_film")))
        config = replace(config, dino_path=str(dino), methods=methods)
    root = out_dir or Path("runs/sweeps") / config.name
    if report_only:
        report = write_sweep_report(config, root)
    else:
        report = run_sweep(config, root, backend=backend, workers=workers, tasks=tuple(task) or None,
                           methods=tuple(method) or None, seeds=tuple(seed) or None)
    out.print((report / "report.md").read_text(), markup=False, highlight=False)
    out.print(f"report: {report}")


app.add_typer(app_data.import_app, name="import")
app.command("med")(app_data.med)

app.add_typer(app_segmenter.segmenter_app, name="segmenter")
app.command("diagnose")(app_diagnose.diagnose)


def main(args: list[str] | None = None) -> None:
    """Console-script entry point. Typer's standalone mode prints usage errors as its short usage
    message (exit 2), turns ``typer.Exit`` into the exit code and Ctrl-C into 130; user errors
    raised by a command become one line and exit code 2."""
    from langcompo.sim.runtime import prepare_environment

    prepare_environment()
    try:
        app(args=args, prog_name="langcompo")
    except LangcompoError as exc:
        print_error(exc, err)
        sys.exit(2)
