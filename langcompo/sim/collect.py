"""``collect`` and ``replay``: recording a dataset of demonstrations and running it back.

Collection draws layouts (boundary-covering for ``train``, uniform for ``unseen``, or the 3^n
grid over the task parameters with ``grid``), records each with the task's demonstrator, drops and
counts failures, and appends to ``<out>.partial`` so an interrupted run resumes where it stopped.
Extra layouts are drawn beyond ``n`` to replace dropped demonstrations; a grid has none to spare,
so there every layout must succeed.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from langcompo.data.dataset import (
    Dataset,
    append_demo,
    checked_instances,
    finish,
    load_dataset,
    open_for_writing,
)
from langcompo.errors import LangcompoError
from langcompo.io import output_lock
from langcompo.progress import progress_bar
from langcompo.sim.demos import record_mplib, record_scripted
from langcompo.sim.executor import ExecutorConfig, execute, executor_config
from langcompo.sim.instance_record import instance_record
from langcompo.sim.layout import Layout, grid_layouts, grid_parameters, sample_layouts
from langcompo.sim.objects import InstanceSet, load_instances
from langcompo.sim.runtime import make_task_env
from langcompo.sim.spec import CameraSpec, TaskSpec, load_task

SPARE_FACTOR = 2  # layouts drawn per requested demonstration, to replace dropped ones


@dataclass
class CollectReport:
    path: Path
    demos: int
    dropped: dict[str, int]
    resumed_from: int


def camera_record(camera: CameraSpec) -> dict[str, Any]:
    """A scene camera as a dataset attribute stores it (the ``camera`` and ``views`` attributes)."""
    return {
        "width": camera.width,
        "height": camera.height,
        "eye": list(camera.eye),
        "target": list(camera.target),
        "fov": camera.fov,
    }


def dataset_header(
    spec: TaskSpec, instances: InstanceSet, split: str, seed: int, requested: int, uniform: bool,
    grid: bool = False,
) -> dict[str, Any]:
    """A dataset's root attributes (layout in :mod:`langcompo.data.dataset`): the task and its digest,
    the instances it is recorded with, how it was drawn, the camera, a multi-view task's further
    cameras, and a 3-D task's scan."""
    header: dict[str, Any] = {
        "task": spec.name,
        "spec_digest": spec.digest,
        "instances_digest": instances.digest,
        "instances": instance_record(instances),
        "split": split,
        "seed": seed,
        "requested": requested,
        "uniform": uniform,
        "slot_names": spec.slot_names,
        "prompts": spec.prompts,
        "camera": camera_record(spec.camera),
    }
    if spec.views:  # only multi-view tasks: a single-view partial file resumes with its header
        header["views"] = [camera_record(c) for c in spec.views]
    if grid:  # the NFMP (Grid) pool; older datasets have no such attribute
        header["layouts"] = "grid"
    if spec.scan is not None:  # 3-D tasks: the scan's cameras and grid, for provenance
        header["scan"] = {
            "cameras": [
                {
                    "eye": list(c.eye), "target": list(c.target),
                    "width": c.width, "height": c.height, "fov": c.fov,
                }
                for c in spec.scan.cameras
            ],
            "lo": list(spec.scan.lo),
            "hi": list(spec.scan.hi),
            "voxel_size": spec.scan.voxel_size,
            "epsilon": spec.scan.epsilon,
        }
    return header


def collect(
    task: str,
    n: int,
    split: str,
    seed: int,
    out: Path,
    overwrite: bool = False,
    instances_file: Path | None = None,
    uniform: bool = False,
    grid: bool = False,
) -> CollectReport:
    """Record ``n`` demonstrations of ``task`` into the HDF5 file ``out`` (resumable).

    ``uniform`` draws even training-split layouts uniformly (held-out scenes of the training objects);
    ``grid`` records the 3^n :func:`~langcompo.sim.layout.grid_layouts` (training split, ``n`` the
    grid's size).
    """
    if n < 1:
        raise LangcompoError("--demos must be at least 1")
    if split not in ("train", "unseen"):
        raise LangcompoError(f"--split must be train or unseen, got {split!r}")
    spec = load_task(task)
    instances = load_instances(instances_file or spec.instances_path())
    if grid:
        if split != "train" or uniform:
            raise LangcompoError("--grid lays out training scenes: use it with --split train, not --uniform")
        layouts = grid_layouts(spec, instances, seed)
        if n != len(layouts):
            n_params = len(grid_parameters(spec))
            raise LangcompoError(f"the {task} grid has {len(layouts)} layouts (3^{n_params}); "
                                 f"ask for --demos {len(layouts)}")
    else:
        layouts = sample_layouts(spec, instances, n * SPARE_FACTOR, split, seed, uniform=uniform or None)
    header = dataset_header(spec, instances, split, seed, n, uniform, grid)
    # one writer per dataset: a second collection would truncate or delete this one's .partial file
    with output_lock(out):
        f, done = open_for_writing(Path(out), header, overwrite)
        dropped: Counter[str] = Counter()
        try:
            env, plan_env = _envs(spec, split, instances_file)
            # Resuming: the first `done` successes are in the file; skip the layouts they used.
            used = {str(f["demos"][k].attrs["layout"]) for k in f["demos"]}
            with progress_bar(f"collect {task} ({split})", n) as advance:
                advance(done)
                written = done
                for k, layout in enumerate(layouts):
                    if written >= n:
                        break
                    if layout.to_json() in used:
                        continue
                    episode_seed = seed * 100_000 + k
                    attempt = (
                        record_scripted(env, spec, layout, episode_seed, executor_config(spec))
                        if spec.demonstrator == "scripted"
                        else record_mplib(plan_env, spec, layout, episode_seed)
                    )
                    if attempt.demo is None:
                        dropped[attempt.reason] += 1
                        continue
                    append_demo(f, written, attempt.demo, layout.to_json(), attempt.scan)
                    written += 1
                    advance(1, dropped=sum(dropped.values()))
            if written < n:
                raise LangcompoError(
                    f"only {written} of {n} demonstrations succeeded ({dict(dropped)}); "
                    f"the partial file is kept"
                )
            finish(f, Path(out), dict(dropped))
        finally:
            if f.id.valid:
                f.close()
            for e in (locals().get("env"), locals().get("plan_env")):
                if e is not None:
                    e.close()
        return CollectReport(Path(out), n, dict(dropped), done)


def _envs(spec: TaskSpec, split: str, instances_file: Path | None):
    """The env the executor drives and, for mplib demonstrations, the one the planner drives."""
    env = make_task_env(spec, split, instances_file)
    plan_env = (
        make_task_env(spec, split, instances_file, "pd_joint_pos") if spec.demonstrator == "mplib" else None
    )
    return env, plan_env


def reset_to(env, dataset: Dataset, k: int) -> None:
    """Reset ``env`` to demonstration ``k``'s scene (its layout and episode seed)."""
    env.reset(
        seed=dataset.demos[k].seed,
        options={"layout": Layout.from_json(dataset.layouts[k]), "reconfigure": True},
    )


@dataclass
class ReplayReport:
    successes: list[bool]

    @property
    def rate(self) -> float:
        return float(np.mean(self.successes)) if self.successes else 0.0


def replay(
    dataset_path: Path,
    limit: int | None = None,
    instances_file: Path | None = None,
    config: ExecutorConfig | None = None,
) -> ReplayReport:
    """Run recorded TCP trajectories through the common executor; report ManiSkill's success."""
    if limit is not None and limit < 1:  # checked before the env is built: nothing to replay is a mistake
        raise LangcompoError(f"--limit must be at least 1, got {limit}")

    dataset = load_dataset(dataset_path)
    spec = load_task(dataset.task)
    if dataset.spec_digest != spec.digest:  # its layouts may not fit the env the spec builds now
        raise LangcompoError(f"{dataset_path} was collected with another version of the {spec.name} task "
                             "spec; collect it again to replay it")
    # every instance its demonstrations name must be one the env can build
    override = load_instances(instances_file) if instances_file is not None else None
    checked_instances(dataset_path, load_instances(spec.instances_path()), override)
    config = config or executor_config(spec)
    env, _ = _envs(spec, dataset.split, instances_file)
    results = []
    count = len(dataset) if limit is None else min(limit, len(dataset))
    try:
        with progress_bar(f"replay {dataset.task}", count) as advance:
            for k in range(count):
                reset_to(env, dataset, k)
                d = dataset.demos[k]
                res = execute(env, d.tcp_pos, d.tcp_quat, d.gripper, config)
                results.append(res.success)
                advance(1, success=float(np.mean(results)))
    finally:
        env.close()
    return ReplayReport(results)
