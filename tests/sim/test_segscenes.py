"""Segmentation training renders: procedural instances keep off the unseen set; the cache resumes."""

import numpy as np
import pytest

from langcompo.segment.base import SegmentationSample
from langcompo.sim import segscenes
from langcompo.sim.objects import load_instances
from langcompo.sim.segscenes import RANGES, _too_close, cache_scenes, procedural_instance

COLOURS = {"red": (200, 40, 40), "blue": (40, 70, 200), "white": (235, 235, 230)}


def test_procedural_instances_cover_ranges_and_avoid_unseen_ones():
    rng = np.random.default_rng(0)
    unseen = [i for i in load_instances().instances.values() if i.split == "unseen"]
    for category, ranges in RANGES.items():
        insts = [procedural_instance(category, COLOURS, rng, k) for k in range(50)]
        for key, (lo, hi) in ranges.items():
            values = [i.params[key] for i in insts]
            assert lo <= min(values) and max(values) <= hi and max(values) - min(values) > 0.5 * (hi - lo)
        assert {i.color_name for i in insts} == set(COLOURS)
    red_ball = next(u for u in unseen if u.id == "red_ball")
    twin = procedural_instance("ball", {"red": (200, 40, 40)}, rng, 0)
    twin.params["radius"] = red_ball.params["radius"] * 1.05
    assert _too_close(twin, unseen)
    twin.params["radius"] = red_ball.params["radius"] * 1.4
    assert not _too_close(twin, unseen)


def _fake(n_fail: int | None = None):
    def scenes(start: int):
        for k in range(start, 10_000):
            if n_fail is not None and k == n_fail:
                raise KeyboardInterrupt
            img = np.full((8, 8, 3), k % 256, np.uint8)
            masks = np.zeros((1, 8, 8), bool)
            masks[0, : 1 + k % 7] = True
            yield SegmentationSample(img, masks, ["ball"], ["red"], [f"i{k}"])
    return scenes


def test_cache_resumes_from_its_last_checkpoint(tmp_path, monkeypatch):
    monkeypatch.setattr(segscenes, "CHECKPOINT_EVERY", 5)
    path = tmp_path / "c.h5"
    with pytest.raises(KeyboardInterrupt):
        cache_scenes(path, _fake(n_fail=12), 20)
    calls = []
    real = _fake()

    def counting(start):
        calls.append(start)
        return real(start)

    out = cache_scenes(path, counting, 20)
    assert calls == [10]  # resumed from the checkpoint at 10, not from 0
    again = cache_scenes(path, counting, 20)
    assert calls == [10] and len(again) == 20  # a complete cache renders nothing
    ref = cache_scenes(tmp_path / "ref.h5", _fake(), 20)
    for a, b in zip(out, ref):
        np.testing.assert_array_equal(a.image, b.image)
        np.testing.assert_array_equal(a.masks, b.masks)
        assert a.instances == b.instances
