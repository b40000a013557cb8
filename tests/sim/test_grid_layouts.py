"""The NFMP (Grid) training design: every {min, mid, max} combination of a task's parameters."""

import itertools

import numpy as np
import pytest

from langcompo.errors import LangcompoError
from langcompo.sim.collect import collect
from langcompo.sim.layout import grid_layouts, grid_parameters
from langcompo.sim.objects import load_instances
from langcompo.sim.spec import load_task


def _grid(task: str):
    spec = load_task(task)
    return spec, grid_layouts(spec, load_instances(spec.instances_path()))


def test_wall_avoidance_grid_is_every_combination_of_range_ends_and_midpoints():
    spec, layouts = _grid("wall_avoidance")
    # both openings' x and the goal's x and y; the walls' y is a point, not a parameter
    assert grid_parameters(spec) == [("wall_1", "x"), ("wall_2", "x"), ("goal", "x"), ("goal", "y")]
    assert len(layouts) == 3**4 == 81
    slots = {s.name: s for s in spec.slots}

    def levels(r):
        return [round(v, 9) for v in (r[0], (r[0] + r[1]) / 2, r[1])]

    expected = set(itertools.product(levels(slots["wall_1"].x), levels(slots["wall_2"].x),
                                     levels(slots["goal"].x), levels(slots["goal"].y)))
    got = [tuple(round(v, 9) for v in (lay.slots[0].x, lay.slots[1].x, lay.slots[2].x, lay.slots[2].y))
           for lay in layouts]
    assert set(got) == expected and len(set(got)) == len(got)  # each combination exactly once
    assert {lay.slots[0].y for lay in layouts} == {slots["wall_1"].y[0]}  # fixed coordinates stay put
    inst = load_instances(spec.instances_path())
    assert all(inst[p.instance].split == "train" for lay in layouts for p in lay.slots)
    assert all(lay.distractors == () for lay in layouts)


def test_grid_spans_each_non_point_range_of_any_task():
    spec, layouts = _grid("ball_in_box")
    params = grid_parameters(spec)
    assert len(layouts) == 3 ** len(params)
    by_slot = {s.name: k for k, s in enumerate(spec.slots)}
    for name, coord in params:  # each parameter takes exactly its three levels, each 3^(n-1) times
        values = np.array([getattr(lay.slots[by_slot[name]], coord) for lay in layouts])
        r = getattr(spec.slots[by_slot[name]], coord)
        uniq, counts = np.unique(np.round(values, 9), return_counts=True)
        assert np.allclose(uniq, [r[0], (r[0] + r[1]) / 2, r[1]]) and set(counts) == {3 ** (len(params) - 1)}


def test_collect_grid_asks_for_the_grid_size_and_the_training_split(tmp_path):
    with pytest.raises(LangcompoError, match="81 layouts \\(3\\^4\\); ask for --demos 81"):
        collect("wall_avoidance", 80, "train", 0, tmp_path / "g.h5", grid=True)
    with pytest.raises(LangcompoError, match="--split train"):
        collect("wall_avoidance", 81, "unseen", 0, tmp_path / "g.h5", grid=True)
    assert not list(tmp_path.iterdir())  # nothing half-written
