"""The paper's four simulation tasks: collect 2 demonstrations, replay them, and check each success rule
on a success and on a failure; and the training layouts covering each geometric parameter's range."""

from pathlib import Path

import numpy as np
import pytest

from langcompo.data.dataset import load_dataset
from langcompo.sim.collect import collect, replay
from langcompo.sim.executor import execute, executor_config
from langcompo.sim.layout import Layout, sample_layouts
from langcompo.sim.objects import load_instances
from langcompo.sim.spec import load_task

PAPER_TASKS = ["wall_avoidance", "incline_pick_place", "cup_stacking", "cube_stacking"]


def _layouts(task: str, n: int, split: str = "train"):
    spec = load_task(task)
    inst = load_instances(spec.instances_path())
    return spec, inst, sample_layouts(spec, inst, n, split, 0)


def test_training_layouts_cover_the_geometric_ranges():
    spec, inst, lays = _layouts("wall_avoidance", 4)
    for s in (0, 1):  # both walls' openings reach both ends of their range
        assert {round(lay.slots[s].x, 6) for lay in lays} >= set(np.round(spec.slots[s].x, 6))
    _, inst, lays = _layouts("incline_pick_place", 2)
    heights = {inst[lay.slots[1].instance].params["height"] for lay in lays}
    train = [i.params["height"] for i in inst.select(["platform"], "train")]
    unseen = [i.params["height"] for i in inst.select(["platform"], "unseen")]
    assert heights == {min(train), max(train)} and min(train) < min(unseen) <= max(unseen) < max(train)
    _, inst, lays = _layouts("cup_stacking", 4)
    pairs = {
        (inst[lay.slots[0].instance].params["radius"], inst[lay.slots[1].instance].params["radius"])
        for lay in lays
    }
    assert len(pairs) == 4, (
        "the first four demonstrations hold all four pairings of small and large cup sizes"
    )
    cups = [*inst.select(["cup"], "train"), *inst.select(["cup"], "unseen")]
    small = [i for i in cups if i.color_name == "red"]
    large = [i for i in cups if i.color_name == "blue"]
    assert (
        max(i.params["radius"] + i.params["wall"] for i in small)
        < min(i.params["radius"] for i in large) - 0.005
    )


@pytest.mark.parametrize("task", PAPER_TASKS)
def test_slots_draw_disjoint_instances_of_their_colour(task):
    spec, inst, _ = _layouts(task, 1)
    for split in ("train", "unseen"):
        for lay in sample_layouts(spec, inst, 6, split, 3):
            for slot, p in zip(spec.slots, lay.slots):
                i = inst[p.instance]
                assert i.category in slot.categories and i.split == split
                assert not slot.colors or i.color_name in slot.colors
    for slot in spec.slots:
        pools = [
            [i for i in inst.select(slot.categories, s) if not slot.colors or i.color_name in slot.colors]
            for s in ("train", "unseen")
        ]
        assert all(pools)
        looks = [{(i.color, tuple(sorted(i.params.items()))) for i in pool} for pool in pools]
        assert not looks[0] & looks[1], f"{slot.name}: an unseen instance looks like a training one"
    assert len(set(spec.prompts)) == len(spec.prompts), "prompts name the slots apart"


def _failure(task: str, spec, demo) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """A variant of ``demo`` that must fail, and the info key that says why."""
    pos, grip = demo.tcp_pos.copy(), demo.gripper.copy()
    names, starts = list(spec.phases), list(demo.phases) + [spec.T]
    if task == "wall_avoidance":  # through the wall beside the first opening, then on to the goal as before
        a, b = starts[names.index("pass_1")], starts[names.index("shift")]
        pos[a:b, 0] += 0.07 * np.sin(np.linspace(0, np.pi, b - a))
        return pos, demo.tcp_quat, grip, "wall_touched"
    if task == "cube_stacking":  # the second grasp never closes: the blue cube is not stacked
        grip[starts[names.index("grasp_2")] : starts[names.index("release_2")]] = 1.0
        return pos, demo.tcp_quat, grip, "top_on_middle"
    grip[:] = 1.0  # the gripper never closes: nothing is carried
    return pos, demo.tcp_quat, grip, "is_placed"


@pytest.mark.sim
@pytest.mark.slow  # about 40 s a task on this CPU: in CI's slow run, keeping `make test` under 15 min
@pytest.mark.parametrize("task", PAPER_TASKS)
def test_collect_replay_and_success_rule(task: str, tmp_path: Path):
    from langcompo.sim.runtime import make_task_env

    spec = load_task(task)
    out = tmp_path / f"{task}.h5"
    report = collect(task, 2, "train", 0, out)
    assert report.demos == 2
    data = load_dataset(out)
    assert all(d.T == spec.T for d in data.demos) and np.array_equal(
        data.demos[0].phases, data.demos[1].phases
    )
    assert np.array_equal(data.demos[0].gripper, data.demos[1].gripper), (
        "time-aligned: the same gripper schedule"
    )
    assert (
        data.demos[0].coarse_masks.shape[0] == len(spec.slots)
        and data.demos[0].coarse_masks.any(axis=(1, 2)).all()
    )
    assert replay(out).successes == [True, True]
    env = make_task_env(spec)
    try:
        demo = data.demos[0]
        pos, quat, grip, why = _failure(task, spec, demo)
        env.reset(seed=demo.seed, options={"layout": Layout.from_json(data.layouts[0]), "reconfigure": True})
        res = execute(env, pos, quat, grip, executor_config(spec))
        assert not res.success
        assert res.info[why] == (why == "wall_touched")
        if task == "wall_avoidance":
            assert res.info["reached"], "it ended at the goal: only the contact during execution fails it"
        if task == "cube_stacking":
            assert res.info["middle_on_base"], "the first pick-and-place still stacked the green cube"
    finally:
        env.close()


@pytest.mark.parametrize(
    ("task", "low", "high"),
    [
        ("wall_avoidance", 10, 30),
        ("incline_pick_place", 20, 50),
        ("cup_stacking", 20, 50),
        ("cube_stacking", 30, 100),
    ],
)
def test_table1_manifest_holds_the_papers_regimes(task: str, low: int, high: int):
    from langcompo.evaluate.jobs import SweepConfig, manifest

    config = SweepConfig.load(Path(__file__).resolve().parents[2] / "tasks" / "sweeps" / "paper_table1.yaml")
    jobs = {(j.task, j.method, j.train_size, j.seed) for j in manifest(config) if j.task == task}
    for seed in (0, 1, 2):
        assert {(task, m, low, seed) for m in ("ours", "ours_no_gating")} <= jobs
        assert {
            (task, m, n, seed) for m in ("cnn_film", "cnn_cnmp", "diffusion_policy") for n in (low, high)
        } <= jobs
    assert config.pool_for(task) == high and config.sizes_for(task) == (low, high)
