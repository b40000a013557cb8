"""Importing ManiSkill's own demonstration files into a langcompo dataset.

ManiSkill's recorders (``python -m mani_skill.examples.motionplanning.panda.run -e PickCube-v1 -n 20
--record-dir DIR``, or ``RecordEpisode``) write ``<name>.h5`` with per-episode groups ``traj_<i>``
(``actions [S, A]``, ``env_states`` at S + 1 instants, ``success [S]``) and ``<name>.json`` with the
env id, the control mode and each episode's reset seed.

Each episode is replayed in the task's environment (a langcompo stock env derives from the file's
ManiSkill env, so the recorded state loads into it): the recorded initial state is set, the scene
camera takes the image with the robot hidden, the segmentation and coarse masks are read, then the
recorded actions are stepped in the recorded control mode and the TCP pose reached at each step is
kept. The replayed episode is cut into the spec's phases as :func:`langcompo.sim.demos.record_mplib`
cuts a live plan: gripper actions are the steps from a gripper edge while the arm's action stays
constant, and a run of arm motion between them that the spec splits into several moves is cut at the
slowest steps of the arm (a planned move starts and ends at rest). Each move is resampled to its
phase length. Episodes that fail in the replay, or whose phase structure differs from the spec's,
are dropped and counted.
"""

from __future__ import annotations

import itertools
import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from langcompo.data.dataset import append_demo, finish, open_for_writing
from langcompo.errors import DatasetError, LangcompoError
from langcompo.progress import progress_bar
from langcompo.sim.collect import dataset_header
from langcompo.sim.demos import Attempt, observe, recorded_demo, resample_move, sign_continuous, tcp_pose
from langcompo.sim.layout import Layout, Placement
from langcompo.sim.objects import InstanceSet, load_instances
from langcompo.sim.runtime import make_task_env
from langcompo.sim.spec import TaskSpec, load_task

GRIP_PHASES = ("close", "open")  # spec phase names that are gripper actions, as in record_mplib
ARM_STILL = 1e-6  # max |change| of the arm's action during a gripper action (recorded values repeat)


@dataclass
class ImportReport:
    """What an import wrote and what it dropped, by reason."""

    path: Path
    demos: int
    episodes: int
    dropped: dict[str, int]


@dataclass(frozen=True)
class ManiSkillFile:
    """A ManiSkill trajectory file and its JSON metadata."""

    h5: Path
    env_id: str
    control_mode: str
    episodes: list[dict]  # the JSON's episode entries, each with episode_id and episode_seed


def read_metadata(path: Path) -> ManiSkillFile:
    """The trajectory file and its ``.json`` beside it; one-line errors for what is missing."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"no ManiSkill trajectory file at {path}")
    meta_path = path.with_suffix(".json")
    if not meta_path.is_file():
        raise DatasetError(f"{path}: its metadata {meta_path.name} is missing (ManiSkill writes both)")
    try:
        meta = json.loads(meta_path.read_text())
        env_id = meta["env_info"]["env_id"]
        kwargs = meta["env_info"].get("env_kwargs", {})
        episodes = list(meta["episodes"])
        mode = episodes[0].get("control_mode") if episodes else kwargs.get("control_mode")
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise DatasetError(f"{meta_path} is not ManiSkill trajectory metadata: {exc}") from exc
    if not episodes:
        raise DatasetError(f"{meta_path} lists no episodes")
    return ManiSkillFile(path, str(env_id), str(mode or "pd_joint_pos"), episodes)


def check_env(spec: TaskSpec, source: ManiSkillFile) -> None:
    """The file's env must be the ManiSkill env that ``spec``'s env derives from."""
    import mani_skill.envs  # noqa: F401 - registers ManiSkill's envs
    from mani_skill.utils.registration import REGISTERED_ENVS

    from langcompo.sim import envs  # noqa: F401 - registers langcompo's envs

    registered = REGISTERED_ENVS.get(source.env_id)
    if registered is None or not issubclass(REGISTERED_ENVS[spec.env_id].cls, registered.cls):
        raise DatasetError(f"{source.h5} holds {source.env_id} episodes; task {spec.name} runs {spec.env_id}")


def replay_env(spec: TaskSpec, source: ManiSkillFile):
    """The task's env in the file's control mode; a one-line error for a mode the robot lacks."""
    try:
        return make_task_env(spec, "train", None, source.control_mode)
    except AssertionError as exc:  # ManiSkill asserts the mode is among the agent's controllers
        raise DatasetError(
            f"{source.h5}: control mode {source.control_mode!r} cannot be replayed ({exc})"
        ) from exc


def split_phases(arm: np.ndarray, gripper: np.ndarray, spec: TaskSpec) -> list[tuple[int, int]] | None:
    """Cut a replayed episode into the spec's phases: ``[(start, end), ...]`` step ranges, or None.

    ``arm`` [S, A-1] is the recorded arm action per step and ``gripper`` [S] its gripper command.
    A gripper phase runs from a gripper edge while the arm's action stays constant; the motion
    between gripper phases is cut into as many moves as the spec has there, at the steps where the
    arm's action changes least (each planned move ends at rest).
    """
    kinds = ["grip" if name in GRIP_PHASES else "move" for name in spec.phases]
    s = len(gripper)
    edges = [t for t in range(1, s) if np.sign(gripper[t]) != np.sign(gripper[t - 1])]
    if sum(k == "grip" for k in kinds) != len(edges):
        return None
    speed = np.r_[np.linalg.norm(np.diff(arm, axis=0), axis=1), 0.0]  # [S]: change into the next step
    grips = []
    for t in edges:
        end = t
        while end < s and (end == t or speed[end - 1] <= ARM_STILL):
            end += 1
        grips.append((t, end))
    blocks, start = [], 0
    for a, b in grips:
        blocks.append((start, a))
        start = b
    blocks.append((start, s))
    ranges: list[tuple[int, int]] = []
    g = 0
    block_iter = iter(blocks)
    pending = 0
    for kind in kinds + ["end"]:
        if kind == "move":
            pending += 1
            continue
        block = next(block_iter)
        if pending:
            cut = _cut_moves(speed, block, pending)
            if cut is None:
                return None
            ranges.extend(cut)
        elif block[1] > block[0] + 1:  # motion where the spec has none
            return None
        pending = 0
        if kind == "grip":
            ranges.append(grips[g])
            g += 1
    return ranges


def _cut_moves(
    speed: np.ndarray, block: tuple[int, int], n: int, margin: int = 2
) -> list[tuple[int, int]] | None:
    """Cut ``block`` into ``n`` moves at its ``n - 1`` slowest interior steps (``margin`` apart)."""
    a, b = block
    if b - a < n * (margin + 1):
        return None
    order = np.argsort(speed[a + margin : b - margin], kind="stable") + a + margin
    cuts: list[int] = []
    for t in order:
        if len(cuts) == n - 1:
            break
        if all(abs(int(t) - c) > margin for c in cuts):
            cuts.append(int(t))
    if len(cuts) < n - 1:
        return None
    bounds = [a, *sorted(c + 1 for c in cuts), b]  # a cut step is the last of its move
    return list(itertools.pairwise(bounds))


def _episode_state(traj: h5py.Group, index: int) -> dict:
    """The recorded env state at ``index`` as the nested dict ``set_state_dict`` takes."""
    import torch

    def read(g: h5py.Group) -> dict:
        return {
            k: read(v) if isinstance(v, h5py.Group) else torch.from_numpy(v[index : index + 1])
            for k, v in g.items()
        }

    return read(traj["env_states"])


def replay_episode(
    env, spec: TaskSpec, instances: InstanceSet, traj: h5py.Group, seed: int
) -> tuple[Attempt, Layout | None]:
    """Replay one recorded episode in ``env``; the demonstration and its layout, or the drop reason."""
    env.reset(seed=seed)
    base = env.unwrapped
    base.set_state_dict(_episode_state(traj, 0))
    observed = observe(env, spec)
    obj_pos = base.object_positions()
    layout = _layout_of(spec, instances, env)  # before the robot moves anything
    actions = np.asarray(traj["actions"][()], np.float32)  # [S, A], the gripper last
    poses = []
    for a in actions:
        env.step(a[None])
        poses.append(tcp_pose(env))
    if not bool(base.evaluate()["success"][0]):
        return Attempt(None, "failed"), None
    ranges = split_phases(actions[:, :-1], actions[:, -1], spec)
    if ranges is None:
        return Attempt(None, "phase structure differs"), None
    pos_all = np.asarray([p for p, _ in poses])
    quat_all = sign_continuous(np.asarray([q for _, q in poses], np.float32))
    pos, quat, grip, phases = [], [], [], []
    for (a, b), n in zip(ranges, spec.phases.values()):
        phases.append(len(pos))
        rp, rq = resample_move(pos_all[a:b], quat_all[a:b], n)
        pos.extend(rp)
        quat.extend(rq)
        grip.extend([1.0 if actions[b - 1, -1] > 0 else -1.0] * n)
    demo = recorded_demo(observed, obj_pos, pos, quat, grip, phases, seed, layout)
    return Attempt(demo), layout


def _layout_of(spec: TaskSpec, instances: InstanceSet, env) -> Layout:
    """The layout that puts a stock task's objects where the recorded episode had them.

    xy always, and the height and yaw of the slots whose spec sets those ranges (PickCube's goal,
    the cubes' turn), read from the recorded initial state; with the episode's seed it rebuilds the
    recorded scene (``replay`` resets that way). Stock envs build their own objects; each slot names
    its first training instance, as ``collect`` does.
    """
    placements = []
    for slot, actor in zip(spec.slots, env.unwrapped.slot_actors):
        raw = actor.pose.raw_pose[0].cpu().numpy().astype(np.float64)  # [7]: xyz, quaternion (w, x, y, z)
        z = float(raw[2]) if slot.z is not None else None
        yaw = float(2.0 * np.arctan2(raw[6], raw[3])) if slot.yaw is not None else None
        inst = instances.select(slot.categories, "train")[0].id
        placements.append(Placement(inst, float(raw[0]), float(raw[1]), z, yaw))
    return Layout(tuple(placements))


def import_maniskill(
    path: Path, task: str, out: Path, overwrite: bool = False, limit: int | None = None
) -> ImportReport:
    """Import a ManiSkill ``trajectory.h5`` (+ ``.json``) of ``task`` into the dataset ``out`` (resumable)."""
    spec = load_task(task)
    if spec.demonstrator != "mplib":
        raise LangcompoError(
            f"task {spec.name} is not a ManiSkill stock task; only those import ManiSkill files"
        )
    source = read_metadata(Path(path))
    episodes = source.episodes if limit is None else source.episodes[:limit]
    instances = load_instances(spec.instances_path())
    header = {
        **dataset_header(spec, instances, "train", 0, len(episodes), False),
        "imported_from": {
            "kind": "maniskill",
            "file": source.h5.name,
            "env_id": source.env_id,
            "control_mode": source.control_mode,
        },
    }
    check_env(spec, source)
    env = replay_env(spec, source)
    dropped: Counter[str] = Counter()
    f = None
    try:
        f, done = open_for_writing(Path(out), header, overwrite)
        written = 0
        with h5py.File(source.h5, "r") as h5, progress_bar(f"import {spec.name}", len(episodes)) as advance:
            for episode in episodes:
                name = f"traj_{episode['episode_id']}"
                if name not in h5:
                    raise DatasetError(f"{source.h5} has no group {name} listed in its metadata")
                attempt, layout = replay_episode(
                    env, spec, instances, h5[name], int(episode.get("episode_seed", episode["episode_id"]))
                )
                if attempt.demo is None:
                    dropped[attempt.reason] += 1
                elif written < done:  # resuming: already in the partial file
                    written += 1
                else:
                    append_demo(f, written, attempt.demo, layout.to_json())
                    written += 1
                advance(1, kept=written)
        if written == 0:
            raise LangcompoError(f"no episode of {source.h5} could be imported ({dict(dropped)})")
        finish(f, Path(out), dict(dropped))
    finally:
        if f is not None and f.id.valid:
            f.close()
        env.close()
    return ImportReport(Path(out), written, len(episodes), dict(dropped))
