"""Which scene camera a task should have: train ours under one camera, measure on validation scenes.

    .venv/bin/python -m bench.stock_camera --task pick_cube --camera front [--demos 20 --seed 0]
        [--episodes 25] [--image-size 128] [--pool 30] [--label hold] [--render 6]

Written for ManiSkill's stock tasks and used for the paper's Wall Avoidance too. For the named
camera (:data:`CAMERAS`, each a ``camera:`` entry of the task spec) the task's spec folder is
copied under ``runs/stock_camera/<task>/<camera>/tasks`` with that camera, and the task is
collected, trained and measured there as ``langcompo evaluate`` does (oracle segmenter): MED on
10 unseen-instance demonstrations, and the env's success (ManiSkill's own ``evaluate()`` on the
stock tasks) on the *validation* scenes (seeds 1000.., never the reported test scenes 100-149 or
100-119). The job folder is idempotent, so a rerun only reports. ``--episodes 0`` trains and
measures MED only (then measure success and its failures on the same validation scenes with
:mod:`bench.stock_failures` or, for the paper's tasks, :mod:`bench.paper_tasks` with
``--episode-seed 1000``, ``--tasks-dir`` the copied spec folder). ``--image-size N`` also sets the
scene model's working resolution to N x N (the folder and results are then named
``<camera>_<N>px``). ``--view V`` adds the camera V as a further scene camera (``<camera>+<V>``);
``--layout-design D`` sets the spec's ``layout_design`` (``_<D>``). ``--pool P`` collects P
training demonstrations and trains on the first ``--demos``, as a sweep with that pool does (named
``..._pool<P>``; with the grid design the layouts after the range corners depend on the pool's
size). ``--label L`` appends ``_L`` to the name: a change other than
the camera, measured under it. ``--render N`` only saves the camera's images of N training and N
unseen layouts (``views.png`` in the candidate's folder), to check what it sees. Writes
``bench/results/stock_camera_<task>_<name>_n<demos>_s<seed>.json``.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np
import yaml

from langcompo.sim import spec as spec_module

RESULTS = Path(__file__).parent / "results"
VALIDATION_SEED = 1000
# PickCube's default camera (tasks/pick_cube.yaml).
FRONT_HIGH = {"width": 128, "height": 128, "eye": [0.42, 0.0, 0.52], "target": [-0.02, 0.0, 0.12],
              "fov": 50.0}
# Candidate cameras per task (CameraSpec fields). "front" is the default every task had before.
CAMERAS: dict[str, dict[str, dict]] = {
    "pick_cube": {
        "front": {"width": 128, "height": 128},
        # raised and pulled back so a goal at the top of its range (0.32 m) stays in view
        "front_high": FRONT_HIGH,
        # the default (front_high) at twice the pixels: the scene model still works at its 96x96,
        # the masks' extent and shape moments (the goal's depth, the cube's turn) are read at 256x256
        "front_high_256": {**FRONT_HIGH, "width": 256, "height": 256},
        # looking down on the workspace (a slight tilt keeps look-at defined): the goal's x and y, and
        # the cube's turn square-on; a further view beside front_high (``--view top``)
        "top": {"width": 128, "height": 128, "eye": [0.12, 0.0, 0.78], "target": [0.0, 0.0, 0.05],
                "fov": 36.0},
        # from the robot's left, level with the goal's range: image x is world x, image y is height,
        # world y is depth; a further view beside front_high (``--view side``)
        "side": {"width": 128, "height": 128, "eye": [0.0, 0.58, 0.18], "target": [0.0, 0.0, 0.15],
                 "fov": 50.0},
        # from the robot's left: image x is world x, image y mixes height with y
        "oblique": {
            "width": 128,
            "height": 128,
            "eye": [0.30, 0.45, 0.45],
            "target": [0.0, 0.0, 0.12],
            "fov": 50.0,
        },
    },
    "stack_cube": {
        "front": {"width": 128, "height": 128},
        # pulled back and widened: the front view cuts cubes at y = +-0.2 (the range's corners) in half
        "front_wide": {
            "width": 128,
            "height": 128,
            "eye": [0.32, 0.0, 0.55],
            "target": [-0.03, 0.0, 0.0],
            "fov": 58.0,
        },
        # looking down (a slight tilt keeps look-at well defined): the cubes' turn is seen square-on
        "top": {
            "width": 128,
            "height": 128,
            "eye": [0.06, 0.0, 0.50],
            "target": [0.0, 0.0, 0.0],
            "fov": 62.0,
        },
    },
    "place_sphere": {
        "front": {"width": 128, "height": 128},
    },
    "wall_avoidance": {
        # the task's first default: from the front, so a goal's x lies along the depth axis
        "front": {
            "width": 128,
            "height": 128,
            "eye": [0.22, 0.0, 0.55],
            "target": [-0.02, 0.0, 0.0],
            "fov": 50.0,
        },
        # over the workspace's centre looking down (1 cm of tilt keeps look-at defined): x and y at
        # the same scale; the fov fits y in [-0.08, 0.2] (wall 1 to the farthest goal's rim) with
        # 1.5 cm to spare; the robot is hidden in the scene image, so it occludes nothing
        "top": {
            "width": 128,
            "height": 128,
            "eye": [0.0, 0.055, 0.55],
            "target": [-0.01, 0.055, 0.0],
            "fov": 32.0,
        },
        # the front view tightened: centred on the workspace (front: on y = 0) with the top view's
        # fov, about 1.75 times front's pixels per cm; 27 degrees off vertical (front: 24), so the
        # walls' sides show, which the top view loses (the default since; BENCHMARKS.md)
        "steep": {
            "width": 128,
            "height": 128,
            "eye": [0.24, 0.055, 0.5],
            "target": [-0.01, 0.055, 0.0],
            "fov": 32.0,
        },
    },
}


def use_camera(task: str, camera: dict, root: Path, views: list[dict] | None = None,
               design: str | None = None) -> None:
    """Point the spec loader at a copy of ``tasks/`` in ``root`` whose ``task`` has ``camera`` (and the
    further scene cameras ``views``; and the train split's ``layout_design``, if given).

    With views, the task's ``training.motion.noise_from`` starts are moved past the further views'
    box centres and extents, so the noise stays on the shape moments (the anchors are every view's
    box centres, then every view's features: :func:`langcompo.scene.data.compose_anchors`)."""
    tasks = root / "tasks"
    if not tasks.is_dir():
        shutil.copytree(spec_module.TASKS_DIR, tasks, ignore=shutil.ignore_patterns("models", "sweeps"))
    path = tasks / f"{task}.yaml"
    data = yaml.safe_load((spec_module.TASKS_DIR / f"{task}.yaml").read_text())
    data["camera"] = camera
    if design is not None:
        data["layout_design"] = design
    if views:
        data["views"] = views
        training = data.get("training", {})
        extent = int(bool(training.get("scene_model", {}).get("anchor_extent")))
        motion = training.get("motion", {})
        if motion.get("noise_from"):
            motion["noise_from"] = [n + len(views) * (2 + extent) for n in motion["noise_from"]]
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    spec_module.TASKS_DIR = tasks


def render_views(task: str, root: Path, n: int) -> Path:
    """The scene camera's images of the first ``n`` training layouts (range corners first) and of
    ``n`` unseen-instance layouts (the held-out set's seeds), two rows, saved as ``views.png``."""
    from PIL import Image

    from langcompo.evaluate.data import HELDOUT_SEED, TRAIN_SEED
    from langcompo.sim.envs import capture_scene
    from langcompo.sim.layout import sample_layouts
    from langcompo.sim.objects import load_instances
    from langcompo.sim.runtime import make_task_env
    from langcompo.sim.spec import load_task

    spec = load_task(task)
    rows = []
    for split, seed in (("train", TRAIN_SEED), ("unseen", HELDOUT_SEED)):
        env = make_task_env(spec, split)
        try:
            images = []
            for layout in sample_layouts(spec, load_instances(spec.instances_path()), n, split, seed):
                env.reset(seed=seed, options={"layout": layout, "reconfigure": True})
                images.append(capture_scene(env)[0])
            rows.append(np.concatenate(images, axis=1))
        finally:
            env.close()
    out = root / "views.png"
    Image.fromarray(np.concatenate(rows, axis=0)).save(out)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", required=True, choices=sorted(CAMERAS))
    parser.add_argument("--camera", required=True)
    parser.add_argument("--layout-design", choices=["grid", "halton"], default=None,
                        help="The train split's layouts after their corners (the spec's layout_design).")
    parser.add_argument("--view", action="append", default=[],
                        help="A further scene camera (a --camera name), repeatable: a multi-view run.")
    parser.add_argument("--demos", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=25)
    parser.add_argument("--heldout", type=int, default=10)
    parser.add_argument(
        "--pool",
        type=int,
        default=0,
        help="Demonstrations collected, the first --demos trained on (default: --demos). The layouts "
        "after the corners depend on it: a sweep's pool gives its jobs' data.",
    )
    parser.add_argument(
        "--image-size",
        type=int,
        default=0,
        help="The scene model's working resolution (default: the pipeline's).",
    )
    parser.add_argument(
        "--render",
        type=int,
        default=0,
        help="Only save the camera's images of this many training and unseen layouts (views.png).",
    )
    parser.add_argument(
        "--label",
        default="",
        help="Suffix of the candidate's folder and results: a change other than the camera measured "
        "under it (e.g. the demonstrator's; the data are collected with the code as it is).",
    )
    args = parser.parse_args()
    if args.camera not in CAMERAS[args.task]:
        parser.error(f"--camera: one of {sorted(CAMERAS[args.task])}")
    camera = CAMERAS[args.task][args.camera]
    if any(v not in CAMERAS[args.task] for v in args.view):
        parser.error(f"--view: one of {sorted(CAMERAS[args.task])}")
    views = [CAMERAS[args.task][v] for v in args.view]
    pool = args.pool or args.demos
    if pool < args.demos:
        parser.error("--pool must hold --demos")
    name = (
        args.camera
        + "".join(f"+{v}" for v in args.view)
        + (f"_{args.layout_design}" if args.layout_design else "")
        + (f"_{args.image_size}px" if args.image_size else "")
        + (f"_pool{pool}" if pool != args.demos else "")
        + (f"_{args.label}" if args.label else "")
    )
    root = Path("runs/stock_camera") / args.task / name
    root.mkdir(parents=True, exist_ok=True)
    use_camera(args.task, camera, root, views, args.layout_design)
    if args.render:
        print(f"wrote {render_views(args.task, root, args.render)}")
        return

    from langcompo.evaluate.data import ensure_task_data
    from langcompo.evaluate.jobs import Job, SweepConfig, run_job

    config = SweepConfig(
        name="stock_camera",
        tasks=(args.task,),
        methods=("ours",),
        train_sizes=(args.demos,),
        seeds=(args.seed,),
        episodes=args.episodes,
        episode_seed=VALIDATION_SEED,
        heldout=args.heldout,
        data_dir=str(root / "data"),
        pool=pool,
        ours={"scene_model": {"image_size": [args.image_size] * 2}} if args.image_size else {},
    )
    ensure_task_data(args.task, config.pool_for(args.task), args.heldout, root / "data")
    result = run_job(Job(args.task, "ours", args.demos, args.seed), config, root)
    med, ok = (
        result["med_cm"]["oracle"],
        result["success"].get("oracle", {"rate": float("nan"), "episodes": []}),
    )
    metrics = json.loads(
        (
            root / "jobs" / Job(args.task, "ours", args.demos, args.seed).key / "model" / "metrics.json"
        ).read_text()
    )
    hidden = metrics.get("skipped_demos", [])  # demonstrations whose image misses a slot object
    print(
        f"{args.task} {name}: MED {med['mean']:.2f} ± {med['std']:.2f} cm, "
        f"validation success {ok['rate']:.2f} "
        f"on {len(ok['episodes'])} scenes (seeds {VALIDATION_SEED}-{VALIDATION_SEED + args.episodes - 1}); "
        f"{len(hidden)} training demonstrations out of view"
    )
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / f"stock_camera_{args.task}_{name}_n{args.demos}_s{args.seed}.json"
    out.write_text(
        json.dumps(
            {
                "task": args.task,
                "camera_name": args.camera,
                "camera": camera,
                "views": views,
                "layout_design": args.layout_design,
                "image_size": args.image_size or None,
                "demos": args.demos,
                "pool": pool,
                "label": args.label or None,
                "seed": args.seed,
                "validation_seeds": [VALIDATION_SEED, VALIDATION_SEED + args.episodes],
                "hidden_demos": hidden,
                "med_cm": med,
                "success": ok,
                "train_s": result.get("train_s"),
                "seconds": result.get("seconds"),
            },
            indent=1,
        )
    )
    print(f"wrote {out}")


if __name__ == "__main__":
    from langcompo.sim.runtime import prepare_environment

    prepare_environment()
    main()
