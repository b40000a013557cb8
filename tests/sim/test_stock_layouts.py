"""Stock tasks' training layouts cover the corners of every range (goal height, cube yaw), and the envs
apply them."""

import itertools
import math

import numpy as np
import pytest

from langcompo.sim.layout import Layout, Placement, sample_layouts
from langcompo.sim.objects import load_instances
from langcompo.sim.spec import load_task


def _box(slot) -> list[tuple[float, float]]:
    return [slot.x, slot.y, *(r for _, r in slot.extra_ranges)]


def _values(p: Placement, slot) -> tuple[float, ...]:
    return (p.x, p.y, *(getattr(p, name) for name, _ in slot.extra_ranges))


@pytest.mark.parametrize("task", ["pick_cube", "stack_cube"])
def test_train_layouts_start_with_every_corner_of_the_whole_range(task):
    spec = load_task(task)
    assert any(slot.extra_ranges for slot in spec.slots)
    layouts = sample_layouts(spec, load_instances(), 20, "train", seed=0)
    for s, slot in enumerate(spec.slots):
        box = _box(slot)
        corners = {tuple(round(v, 6) for v in c) for c in itertools.product(*box)}
        first = [tuple(round(v, 6) for v in _values(l.slots[s], slot)) for l in layouts[: len(corners)]]
        assert set(first) == corners and len(corners) == 8  # x, y and one of z / yaw
        # the first four already hold both ends of every range, the extra one balanced against x and y
        for d in range(len(box)):
            assert {c[d] for c in first[:4]} == {round(v, 6) for v in box[d]}
        extra = np.array([c[2] for c in first[:4]])
        for d in (0, 1):
            assert abs(np.corrcoef(extra, [c[d] for c in first[:4]])[0, 1]) < 1e-9
        rest = np.array([_values(l.slots[s], slot) for l in layouts])
        assert (rest >= np.array([lo for lo, _ in box]) - 1e-9).all() and (
            rest <= np.array([hi for _, hi in box]) + 1e-9
        ).all()
    pc = spec.name == "pick_cube" and spec.slots[1].z
    if pc:
        assert pc == (0.02, 0.32)  # ManiSkill's goal: the cube's rest height plus up to 0.3 m


def test_unseen_layouts_leave_height_and_yaw_to_maniskill_and_old_layouts_read_back():
    spec = load_task("pick_cube")
    layout = sample_layouts(spec, load_instances(), 3, "unseen", seed=100)[0]
    assert all(p.z is None and p.yaw is None for p in layout.slots)
    assert "yaw" not in layout.to_json() and Layout.from_json(layout.to_json()) == layout
    full = Layout((Placement("red_cube", 0.01, 0.02, yaw=0.3), Placement("green_ball", 0.0, 0.0, z=0.2)))
    assert Layout.from_json(full.to_json()) == full
    # a task without z/yaw ranges keeps its spec digest and its layouts' JSON
    bib = load_task("ball_in_box")
    assert bib.digest == "ea89bfff8be83374"
    assert '"z"' not in sample_layouts(bib, load_instances(), 5, "train", seed=3)[4].to_json()


def _yaw(q: np.ndarray) -> float:
    """Yaw (radians) of a wxyz quaternion turning about z only."""
    return 2.0 * math.atan2(float(q[3]), float(q[0]))


def test_stock_envs_apply_goal_height_and_yaw():
    from langcompo.sim.runtime import make_task_env

    for task in ("pick_cube", "stack_cube"):
        spec = load_task(task)
        env = make_task_env(spec)
        try:
            for layout in sample_layouts(spec, load_instances(), 4, "train", seed=0)[:2]:
                env.reset(seed=0, options={"layout": layout})
                for actor, p in zip(env.unwrapped.slot_actors, layout.slots):
                    pos, q = actor.pose.p[0].cpu().numpy(), actor.pose.q[0].cpu().numpy()
                    assert abs(pos[0] - p.x) < 1e-5 and abs(pos[1] - p.y) < 1e-5
                    if p.z is not None:
                        assert abs(pos[2] - p.z) < 1e-5
                    if p.yaw is not None:
                        assert abs(_yaw(q) - p.yaw) < 1e-4
                        assert abs(q[1]) < 1e-6 and abs(q[2]) < 1e-6
            env.reset(seed=5, options={"layout": sample_layouts(spec, load_instances(), 1, "unseen", 5)[0]})
            q = env.unwrapped.slot_actors[0].pose.q[0].cpu().numpy()
            assert abs(abs(q[0]) - 1.0) > 1e-4  # ManiSkill's own draw of the turn stays for unseen scenes
        finally:
            env.close()


def test_pick_cube_camera_shows_the_goal_at_every_corner_of_its_range():
    from langcompo.sim.envs import capture_scene, slot_segmentation_ids
    from langcompo.sim.runtime import make_task_env

    spec = load_task("pick_cube")
    env = make_task_env(spec)
    try:
        for layout in sample_layouts(spec, load_instances(), 8, "train", seed=0):
            env.reset(seed=0, options={"layout": layout})
            _, seg = capture_scene(env)
            ids = slot_segmentation_ids(env)
            assert all((seg == i).sum() > 20 for i in ids), layout  # cube and goal both in view
    finally:
        env.close()


def test_a_halton_design_spreads_every_prefix_and_a_pools_prefix_is_the_smaller_collection():
    """``layout_design: halton``: the first 20 layouts of a 50 pool are the 20 layouts collected alone
    (the grid design draws them from a finer grid), and after the corners they spread over the range."""
    import dataclasses

    grid = load_task("pick_cube")
    halton = dataclasses.replace(grid, layout_design="halton")
    assert halton.digest != grid.digest and grid.layout_design == "grid"
    instances = load_instances()
    pool, alone = (sample_layouts(halton, instances, n, "train", seed=0) for n in (50, 20))
    assert [l.to_json() for l in pool[:20]] == [l.to_json() for l in alone]
    grid_pool, grid_alone = (sample_layouts(grid, instances, n, "train", seed=0) for n in (50, 20))
    assert [l.to_json() for l in grid_pool[:20]] != [l.to_json() for l in grid_alone]

    def gap(layouts: list[Layout], s: int) -> float:
        """The largest distance (in range units) from a point of the slot's box to the nearest layout."""
        slot = halton.slots[s]
        lo, hi = (np.array(v) for v in zip(*_box(slot)))
        pts = (np.array([_values(l.slots[s], slot) for l in layouts]) - lo) / (hi - lo)  # [K, 3]
        probe = np.random.default_rng(0).uniform(size=(4000, pts.shape[1]))
        return float(np.linalg.norm(probe[:, None] - pts[None], axis=-1).min(axis=1).max())

    for s in range(2):  # the 20-prefix of a pool covers its box as well as the grid's own 20 do
        assert gap(pool[:20], s) <= gap(grid_alone, s) + 0.05 < gap(grid_pool[:20], s) + 0.05
