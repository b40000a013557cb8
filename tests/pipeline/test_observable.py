"""Demonstrations whose image misses a slot object are left out of training, and said so."""

from dataclasses import replace

import numpy as np
import pytest

from langcompo.data.dataset import Dataset
from langcompo.errors import LangcompoError
from langcompo.pipeline import observable_demos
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


def test_a_demonstration_the_segmenter_finds_nothing_in_is_named_with_the_way_out(tmp_path, monkeypatch):
    """Training on a task the segmenter was not taught: one line naming the demonstration and the two
    ways on (the oracle, or ``segmenter extend``), not the bare prompt."""
    from langcompo.data.dataset import load_dataset
    from langcompo.pipeline import PipelineConfig, perception
    from langcompo.segment.base import PromptNotFoundError
    from langcompo.sim.spec import load_task
    from tests.cli.cli_data import fake_dataset

    dataset = load_dataset(fake_dataset(tmp_path / "d.h5", demos=3))
    calls, real = [], perception.perceive

    def perceive(image, prompts, *args):
        calls.append(prompts)
        if len(calls) == 2:
            raise PromptNotFoundError("no object found for prompt 'ball' in the image")
        return real(image, prompts, "rgb", None, *args[2:])

    monkeypatch.setattr(perception, "perceive", perceive)
    monkeypatch.setattr("langcompo.segment.build_segmenter", lambda name: None)
    config = PipelineConfig(perception="segmenter", segmenter="embedded")
    with pytest.raises(PromptNotFoundError, match=r"demonstration 1: no object found for prompt 'ball'.*"
                       r"--segmenter oracle.*segmenter extend --task ball_in_box"):
        perception.scene_inputs(dataset, load_task("ball_in_box"), config)
