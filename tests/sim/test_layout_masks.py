"""Layout designs (boundary coverage) and coarse masks."""

import math

import numpy as np
import pytest

from langcompo.sim.layout import Layout, sample_layouts
from langcompo.sim.masks import coarse_mask, coarse_masks
from langcompo.sim.objects import load_instances
from langcompo.sim.spec import load_task


def test_train_layouts_start_with_every_corner_of_each_range():
    spec = load_task("ball_in_box")
    layouts = sample_layouts(spec, load_instances(), 20, "train", seed=3)
    for s, slot in enumerate(spec.slots):
        first = {(round(l.slots[s].x, 6), round(l.slots[s].y, 6)) for l in layouts[:4]}
        corners = {(round(x, 6), round(y, 6)) for x in slot.x for y in slot.y}
        assert first == corners
        xs = np.array([l.slots[s].x for l in layouts])
        ys = np.array([l.slots[s].y for l in layouts])
        assert xs.min() >= slot.x[0] - 1e-9 and xs.max() <= slot.x[1] + 1e-9
        assert ys.min() >= slot.y[0] - 1e-9 and ys.max() <= slot.y[1] + 1e-9
    # corners are paired differently across slots
    assert len({(l.slots[0].x, l.slots[1].x, l.slots[0].y, l.slots[1].y) for l in layouts[:4]}) == 4


def test_layouts_are_deterministic_and_use_their_split():
    spec = load_task("pick_to_bowl")
    inst = load_instances()
    a = sample_layouts(spec, inst, 8, "unseen", seed=1)
    b = sample_layouts(spec, inst, 8, "unseen", seed=1)
    c = sample_layouts(spec, inst, 8, "unseen", seed=2)
    assert [l.to_json() for l in a] == [l.to_json() for l in b] != [l.to_json() for l in c]
    for layout in a:
        for p in [*layout.slots, *layout.distractors]:
            assert inst[p.instance].split == "unseen"
        assert len(layout.distractors) == spec.distractors
        assert Layout.from_json(layout.to_json()) == layout


def test_objects_never_overlap():
    inst = load_instances()
    for task in ["pick_to_bowl", "stack_cube"]:
        spec = load_task(task)
        for layout in sample_layouts(spec, inst, 30, "train", seed=0):
            placed = [*layout.slots, *layout.distractors]
            for i in range(len(placed)):
                for j in range(i + 1, len(placed)):
                    a, b = placed[i], placed[j]
                    assert (
                        math.hypot(a.x - b.x, a.y - b.y)
                        > inst[a.instance].footprint + inst[b.instance].footprint
                    )


def test_coarse_mask_covers_object_with_one_or_two_rectangles():
    disc = np.zeros((40, 40), bool)
    yy, xx = np.mgrid[:40, :40]
    disc[(yy - 20) ** 2 + (xx - 15) ** 2 <= 25] = True
    m = coarse_mask(disc)
    assert (m >= disc).all() and m.sum() == 15 * 15  # bbox 11x11 dilated by 2 on each side
    ell = np.zeros((40, 40), bool)
    ell[5:35, 5:9] = True
    ell[31:35, 5:35] = True
    m2 = coarse_mask(ell)
    assert (m2 >= ell).all()
    assert m2.sum() < 0.6 * (34 * 34)  # two rectangles, not the whole bounding box
    seg = np.zeros((40, 40), np.int32)
    seg[disc] = 7
    assert coarse_masks(seg, np.array([7, 9])).shape == (2, 40, 40)
    assert not coarse_masks(seg, np.array([7, 9]))[1].any()


def test_uniform_training_layouts_are_held_out_scenes_of_training_objects():
    spec = load_task("ball_in_box")
    inst = load_instances()
    layouts = sample_layouts(spec, inst, 8, "train", seed=3, uniform=True)
    corners = {(x, y) for x in spec.slots[0].x for y in spec.slots[0].y}
    assert not {(l.slots[0].x, l.slots[0].y) for l in layouts} & corners
    assert all(inst[p.instance].split == "train" for l in layouts for p in l.slots)


def test_a_line_range_spreads_its_first_four_points_and_leaves_other_tasks_alone():
    # The drawer's range is a line (y fixed): its corners would hold only the two end openings.
    spec = load_task("box_in_drawer")
    inst = load_instances(spec.instances_path())
    layouts = sample_layouts(spec, inst, 8, "train", seed=0)
    drawer, box = spec.slots
    openings = [round(drawer.x[1] - l.slots[0].x, 6) for l in layouts[:4]]
    assert sorted(openings) == pytest.approx([0.0, 0.02, 0.04, 0.06])  # four distinct, evenly spaced
    assert {round(l.slots[0].y, 6) for l in layouts} == {drawer.y[0]}
    corners = {(round(x, 6), round(y, 6)) for x in box.x for y in box.y}
    # the box still takes the corners
    assert {(round(l.slots[1].x, 6), round(l.slots[1].y, 6)) for l in layouts[:4]} == corners
    # the openings do not move with the box's y (and are not fully tied to its x)
    o = np.array(openings)
    assert abs(np.corrcoef(o, [l.slots[1].y for l in layouts[:4]])[0, 1]) < 1e-6
    assert abs(np.corrcoef(o, [l.slots[1].x for l in layouts[:4]])[0, 1]) < 0.5
    xs = np.array([l.slots[0].x for l in layouts])
    assert (
        len(set(np.round(xs, 6))) == 8 and xs.min() >= drawer.x[0] - 1e-9 and xs.max() <= drawer.x[1] + 1e-9
    )
    # a 2-D range keeps the corners-first design (the same layouts as before line ranges existed)
    first = sample_layouts(load_task("pick_cube"), load_instances(), 4, "train", seed=0)
    assert {(round(l.slots[0].x, 6), round(l.slots[0].y, 6)) for l in first} == {
        (x, y) for x in (-0.1, 0.1) for y in (-0.1, 0.1)
    }
