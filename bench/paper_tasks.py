"""Why an episode of one of the paper's simulation tasks fails: the success rule's parts per episode.

    .venv/bin/python -m bench.paper_tasks --run runs/evaluate/jobs/wall_avoidance/ours/none/n10_s0/model \
        [--episodes 20] [--episode-seed 100] [--segmenter oracle] [--tasks-dir DIR]

Executes the trained run on the unseen-instance scenes that ``langcompo evaluate`` uses (seeds
``episode_seed ...``, the oracle resolving prompts by slot) and records per episode the env's
``evaluate()`` flags; on wall_avoidance also where the executed TCP crossed each wall: its x
minus the opening's centre (the opening is 8 cm wide, the closed fingers about 2 cm), the TCP
where a wall was first touched, the predicted orientation's largest rotation from the
start's top-down one (the demonstrations keep it), the final distance (and x, y, z error) to the
goal point, and the predicted trajectory's last point minus the goal point (what the executor
holds at the end; the difference to the executed error is tracking). ``--tasks-dir``: the spec
folder the run was trained with (a :mod:`bench.stock_camera` candidate's copy, whose camera the
env then renders; its camera then prefixes the results' name). ``--episode-seed 1000`` gives the
validation scenes that bench.stock_camera measures success on.
Writes bench/results/paper_tasks_<task>_<method>_[<camera>_]<job folder>[_s<episode seed>].json
(the episode seed only where it is not the test scenes' 100).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from langcompo.evaluate.policies import Observation, load_policies
from langcompo.motion import trajectory_poses
from langcompo.pipeline import reset_episode, slot_prompts, torch_threads
from langcompo.sim import spec as spec_module
from langcompo.sim.demos import observe
from langcompo.sim.executor import execute, executor_config
from langcompo.sim.objects import load_instances
from langcompo.sim.runtime import make_task_env

RESULTS = Path(__file__).resolve().parent / "results"


def wall_crossings(tcp: np.ndarray, walls: np.ndarray, height: float) -> list[float]:
    """Per wall (its origin [3]: opening centre x, wall y), the executed TCP's x minus the opening's
    centre where the TCP path [S, 3] first crosses the wall's y below its top ``height`` (cm); NaN
    if it never does (the first move crosses the first wall's line high above it)."""
    out = []
    for wall in walls:
        side = np.sign(tcp[:, 1] - wall[1])
        k = np.flatnonzero((side[1:] != side[:-1]) & (tcp[1:, 2] < height))
        out.append(float(100 * (tcp[k[0] + 1, 0] - wall[0])) if len(k) else float("nan"))
    return out


def touching_pairs(env) -> set[str]:
    """ "robot body/wall" names of the contacts with a wall now (any contact point, impulse or not)."""
    pairs = set()
    for contact in env.unwrapped.scene.px.get_contacts():
        names = [
            b.entity.name.split("_", 1)[-1] if "wall" in b.entity.name else b.entity.name
            for b in contact.bodies
        ]
        walls = [n for n in names if "wall" in n]
        if walls and len(walls) < 2:
            pairs.add(f"{next(n for n in names if 'wall' not in n)}/{walls[0]}")
    return pairs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True)
    parser.add_argument("--method", default="ours")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--episode-seed", type=int, default=100)
    parser.add_argument("--segmenter", default="oracle")
    parser.add_argument(
        "--tasks-dir", type=Path, default=None, help="The spec folder the run was trained with."
    )
    args = parser.parse_args()
    if args.tasks_dir is not None:
        spec_module.TASKS_DIR = args.tasks_dir.resolve()
    policy = load_policies(args.method, args.run, (args.segmenter,))[args.segmenter]
    spec = policy.run.spec
    env = make_task_env(spec, "unseen")
    instances = load_instances(spec.instances_path())
    rows = []
    try:
        with torch_threads():
            for seed in range(args.episode_seed, args.episode_seed + args.episodes):
                layout = reset_episode(env, spec, seed, "unseen")
                image, seg, _, ids = observe(env, spec)
                prompts = slot_prompts(spec, [instances[p.instance].category for p in layout.slots])
                lookup = dict(zip(prompts, ids.tolist()))
                obs = Observation(
                    image, seg, prompts, lambda p, lookup=lookup: [lookup[p]] if p in lookup else []
                )
                objects = env.unwrapped.object_positions()
                start_quat = env.unwrapped.agent.tcp.pose.raw_pose[0, 3:].numpy()
                pos, quat, grip = trajectory_poses(policy.predict(obs, seed=seed))
                touch: list[list[float]] = []  # wall_avoidance: the TCP where a wall was first touched
                step = env.step

                def watched(action, step=step, touch=touch):
                    out = step(action)
                    if not touch and bool(getattr(env.unwrapped, "wall_touched", [False])[0]):
                        touch.append(env.unwrapped.agent.tcp.pose.p[0].tolist())
                        touch.append(sorted(touching_pairs(env)))
                    return out

                env.step = watched
                try:
                    done = execute(env, pos, quat, grip, executor_config(spec))
                finally:
                    del env.step
                row = {"seed": seed, **done.info, "layout": json.loads(layout.to_json())}
                if spec.name == "wall_avoidance":
                    height = float(env.unwrapped.slot_instances[0].params["height"])
                    row["crossing_cm"] = wall_crossings(done.tcp_pos, objects[:2], height)
                    goal = env.unwrapped.goal_point()[0].numpy()
                    row["goal_error_cm"] = (100 * (done.tcp_pos[-1] - goal)).round(2).tolist()
                    row["predicted_goal_error_cm"] = (100 * (pos[-1] - goal)).round(2).tolist()
                    q0 = start_quat / np.linalg.norm(start_quat)
                    dots = np.abs(quat @ q0) / np.linalg.norm(quat, axis=1)
                    row["max_rotation_deg"] = float(np.degrees(2 * np.arccos(np.clip(dots, 0, 1))).max())
                    row["first_touch_tcp"] = [round(v, 4) for v in touch[0]] if touch else None
                    row["first_touch_bodies"] = touch[1] if touch else None
                    row["goal_distance_cm"] = float(100 * env.unwrapped.evaluate()["goal_distance"][0])
                rows.append(row)
                print(json.dumps({k: v for k, v in row.items() if k != "layout"}), flush=True)
    finally:
        env.close()
    summary = {
        "run": str(args.run),
        "episodes": len(rows),
        "success": float(np.mean([r["success"] for r in rows])),
    }
    for key in ("reached", "wall_touched", "is_placed", "middle_on_base", "top_on_middle"):
        if rows and key in rows[0]:
            summary[key] = float(np.mean([r[key] for r in rows]))
    for key in ("goal_error_cm", "predicted_goal_error_cm"):  # mean x, y, z error and mean |x|, |y|
        if rows and key in rows[0]:
            err = np.array([r[key] for r in rows])  # [E, 3]
            summary[f"mean_{key}"] = err.mean(0).round(2).tolist()
            summary[f"mean_abs_{key}"] = np.abs(err).mean(0).round(2).tolist()
    print(json.dumps(summary))
    RESULTS.mkdir(exist_ok=True)
    camera = f"{args.tasks_dir.resolve().parent.name}_" if args.tasks_dir is not None else ""
    scenes = f"_s{args.episode_seed}" if args.episode_seed != 100 else ""
    name = f"paper_tasks_{spec.name}_{args.method}_{camera}{args.run.parent.name}{scenes}.json"
    (RESULTS / name).write_text(json.dumps({"summary": summary, "episodes": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
