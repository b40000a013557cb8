"""The "your own data" paths measured end to end through the CLI, as a user runs them.

    .venv/bin/python -m bench.your_data maniskill --task pick_cube [--demos 20] [--episodes 50]
    .venv/bin/python -m bench.your_data yaml-task [--demos 20] [--episodes 50]

``maniskill``: ManiSkill's own motion-planning script records ``--demos`` episodes of the stock
task's environment, ``langcompo import maniskill`` turns them into a dataset and ``langcompo
replay`` checks it; ``langcompo collect`` records as many of the toolkit's own. The same training
(``langcompo train``, oracle segmenter, seed 0) runs on each, and ``langcompo execute`` runs both
models on the same ``--episodes`` scenes. The two success rates agree when their difference is
within two binomial standard deviations of the difference, sqrt(p1 (1 - p1) / n + p2 (1 - p2) / n).

``yaml-task``: ``tasks/examples/cup_in_box.yaml``, a task written as YAML alone (the generic
tabletop env), is collected, replayed, trained and executed on ``--episodes`` unseen-instance
scenes through the CLI.

Every step is a ``langcompo`` subprocess; its files are under runs/your_data/ (each step is
skipped when its output exists, so an interrupted run resumes). Writes
bench/results/your_data_<task>.json.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

RESULTS = Path(__file__).parent / "results"
ROOT = Path("runs/your_data")
CLI = [str(Path(sys.executable).parent / "langcompo")]  # the installed console script
ENV_IDS = {"pick_cube": "PickCube-v1", "stack_cube": "StackCube-v1", "place_sphere": "PlaceSphere-v1"}
USER_SPEC = Path(__file__).resolve().parents[1] / "tasks" / "examples" / "cup_in_box.yaml"


def step(args: list[str], done: Path | None = None) -> float:
    """Run one command unless ``done`` exists; its wall time in seconds (0 when skipped)."""
    if done is not None and done.exists():
        return 0.0
    t = time.perf_counter()
    print("+", " ".join(str(a) for a in args), flush=True)
    subprocess.run([str(a) for a in args], check=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    return time.perf_counter() - t


def finished_run(run: Path) -> Path | None:
    """``run``'s run.json when it holds a finished run (then ``train`` is skipped), else None."""
    header = run / "run.json"
    return header if header.is_file() and json.loads(header.read_text()).get("complete") else None


def executed(run: Path, episodes: int, split: str, seed: int) -> dict:
    """``langcompo execute`` of ``run`` on ``episodes`` scenes; its results.json (exit 1 when an
    episode fails is the CLI's report, not an error here)."""
    out = run / f"execute_{split}_{seed}_{episodes}"
    if not (out / "results.json").is_file():
        cmd = [*CLI, "execute", "--model", run, "--episodes", episodes, "--seed", seed, "--split", split,
               "--segmenter", "oracle", "--out", out]
        print("+", " ".join(str(a) for a in cmd), flush=True)
        code = subprocess.run([str(a) for a in cmd]).returncode
        if code not in (0, 1) or not (out / "results.json").is_file():
            raise SystemExit(f"langcompo execute exited {code} without results")
    return json.loads((out / "results.json").read_text())


def replayed(data: Path, tasks_path: Path | None = None) -> dict:
    """``langcompo replay`` of a dataset: {"ok", "of"} from its line "... success 20/20 (1.00)";
    ``tasks_path``: the folder of a user's spec (``LANGCOMPO_TASKS_PATH``), which the dataset names."""
    env = {**os.environ, **({"LANGCOMPO_TASKS_PATH": str(tasks_path)} if tasks_path else {})}
    out = subprocess.run([str(a) for a in [*CLI, "replay", data]], capture_output=True, text=True, env=env)
    print(out.stdout.strip() or out.stderr.strip())
    found = re.search(r"success (\d+)/(\d+)", out.stdout)
    ok, of = (int(found[1]), int(found[2])) if found else (None, None)
    return {"ok": ok, "of": of, "exit_code": out.returncode}


def heldout_med(run: Path, heldout: Path) -> float:
    """``langcompo med`` of ``run`` on ``heldout``: the MED (cm) its output line reports."""
    cmd = [*CLI, "med", "--model", run, "--data", heldout]
    out = subprocess.run([str(a) for a in cmd], capture_output=True, text=True, check=True)
    print(out.stdout.strip())
    return float(out.stdout.split("MED ")[1].split()[0])


def maniskill(task: str, demos: int, episodes: int, seed: int) -> dict:
    root = ROOT / task
    record = root / "ms"
    script = "mani_skill.examples.motionplanning.panda.run"
    t_record = step([sys.executable, "-m", script, "-e", ENV_IDS[task], "-n", demos, "--record-dir", record],
                    done=record / ENV_IDS[task])
    source = next((record / ENV_IDS[task] / "motionplanning").glob("*.h5"))
    imported, collected = root / "imported.h5", root / "collected.h5"
    t_import = step([*CLI, "import", "maniskill", source, "--task", task, "--out", imported], done=imported)
    t_collect = step([*CLI, "collect", task, "-n", demos, "--out", collected], done=collected)
    heldout = root / "heldout.h5"  # 10 demonstrations of unseen scenes, which neither model saw
    step([*CLI, "collect", task, "-n", 10, "--split", "unseen", "--seed", 1, "--out", heldout], done=heldout)
    rows = {}
    for name, data in (("imported", imported), ("collected", collected)):
        run = root / f"run_{name}"
        t_train = step([*CLI, "train", task, "--data", data, "--out", run, "--segmenter", "oracle"],
                       done=finished_run(run))
        result = executed(run, episodes, "unseen", seed)
        rows[name] = {"replay": replayed(data), "train_s": round(t_train, 1),
                      "successes": result["successes"], "success_rate": result["success_rate"],
                      "heldout_med_cm": heldout_med(run, heldout),
                      # ManiSkill's own is_grasped (PickCube) at the episode's end, where the env reports it
                      "grasped": sum(any(v for k, v in e.items() if "grasped" in k)
                                     for e in result["episodes"]),
                      "episodes": result["episodes"]}
    p1, p2, n = rows["imported"]["success_rate"], rows["collected"]["success_rate"], episodes
    sd = math.sqrt(p1 * (1 - p1) / n + p2 * (1 - p2) / n)
    return {"task": task, "demos": demos, "episodes": episodes, "scene_seeds": [seed, seed + episodes],
            "record_s": round(t_record, 1), "import_s": round(t_import, 1), "collect_s": round(t_collect, 1),
            **rows, "difference": p1 - p2, "binomial_sd_of_difference": sd,
            "within_two_sd": abs(p1 - p2) <= 2 * sd}


def yaml_task(demos: int, episodes: int, seed: int) -> dict:
    root = ROOT / "cup_in_box"
    data = root / "train.h5"
    t_collect = step([*CLI, "collect", USER_SPEC, "-n", demos, "--out", data], done=data)
    run = root / "run"
    t_train = step([*CLI, "train", USER_SPEC, "--data", data, "--out", run, "--segmenter", "oracle"],
                   done=finished_run(run))
    result = executed(run, episodes, "unseen", seed)
    return {"task": "cup_in_box", "spec": "tasks/examples/cup_in_box.yaml", "demos": demos,
            "episodes": episodes, "scene_seeds": [seed, seed + episodes], "collect_s": round(t_collect, 1),
            "train_s": round(t_train, 1), "replay": replayed(data, USER_SPEC.parent),
            "successes": result["successes"], "success_rate": result["success_rate"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", choices=["maniskill", "yaml-task"])
    parser.add_argument("--task", choices=sorted(ENV_IDS), default="pick_cube")
    parser.add_argument("--demos", type=int, default=20)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0, help="The first scene seed of the executions.")
    args = parser.parse_args()
    if args.path == "maniskill":
        result = maniskill(args.task, args.demos, args.episodes, args.seed)
    else:
        result = yaml_task(args.demos, args.episodes, args.seed)
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / f"your_data_{result['task']}.json"
    if out.is_file():  # a resumed run skips the steps done before: keep their times
        result = with_earlier_times(result, json.loads(out.read_text()))
    print(json.dumps({k: v for k, v in result.items() if k not in ("imported", "collected")}, indent=1))
    out.write_text(json.dumps(result, indent=1))


def with_earlier_times(result: dict, earlier: dict) -> dict:
    """``result`` with each ``*_s`` time of a skipped step (0) taken from ``earlier``, nested rows too."""
    merged = {}
    for key, value in result.items():
        old = earlier.get(key)
        if isinstance(value, dict) and isinstance(old, dict):
            value = with_earlier_times(value, old)
        elif key.endswith("_s") and value == 0 and isinstance(old, (int, float)):
            value = old
        merged[key] = value
    return merged


if __name__ == "__main__":
    main()
