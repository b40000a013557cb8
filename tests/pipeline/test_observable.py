"""Demonstrations whose image misses a slot object are left out of training, and said so."""

from dataclasses import replace

import numpy as np
import pytest

from langcompo.errors import LangcompoError
from langcompo.pipeline import observable_demos
from langcompo.sim.dataset import Dataset
from tests.evaluate.test_robustness import _demo


def test_a_demo_with_an_invisible_slot_is_skipped():
    demos = [_demo(k) for k in range(4)]
    seg = demos[2].segmentation.copy()
    seg[seg == 9] = 0  # slot 1 out of view
    demos[2] = replace(demos[2], segmentation=seg)
    data = Dataset("ball_in_box", "d", "train", demos, [f"l{k}" for k in range(4)])
    kept, hidden = observable_demos(data)
    assert hidden == [2] and [d.seed for d in kept.demos] == [0, 1, 3] and kept.layouts == ["l0", "l1", "l3"]
    assert observable_demos(replace(data, demos=[_demo(0), _demo(1)]))[1] == []
    with pytest.raises(LangcompoError, match="only 1 of 2"):
        observable_demos(replace(data, demos=[demos[2], _demo(5)], layouts=[]))
    assert np.array_equal(kept.demos[0].tcp_pos, demos[0].tcp_pos)
