"""The procedural scene generator: deterministic, labelled, split by instance."""

from __future__ import annotations

import numpy as np
import pytest

from langcompo.segment.synthetic import SyntheticConfig, SyntheticScenes, instance_ids
from langcompo.segment.vocabulary import load_vocabulary


def test_scene_is_a_pure_function_of_seed_and_index():
    a, b = SyntheticScenes(seed=3)(5), SyntheticScenes(seed=3)(5)
    np.testing.assert_array_equal(a.image, b.image)
    np.testing.assert_array_equal(a.masks, b.masks)
    assert a.categories == b.categories
    assert not np.array_equal(SyntheticScenes(seed=3)(6).image, a.image)


def test_masks_are_disjoint_nonempty_and_named_in_vocabulary():
    vocab = load_vocabulary()
    scenes = SyntheticScenes(SyntheticConfig(min_objects=2, max_objects=5), seed=0)
    for i in range(20):
        s = scenes(i)
        assert s.image.shape == (128, 128, 3) and s.image.dtype == np.uint8
        assert s.masks.shape[0] >= 1 and s.masks.sum(axis=0).max() <= 1
        assert (s.masks.sum(axis=(1, 2)) > 0).all()
        assert set(s.categories) <= set(vocab.categories) and set(s.colours) <= set(vocab.colours)
        ball = s.target("ball", None)
        np.testing.assert_array_equal(ball, s.masks[[c == "ball" for c in s.categories]].any(0) if "ball"
                                      in s.categories else np.zeros((128, 128), bool))


def test_unseen_split_uses_only_unseen_instances():
    train_ids, unseen_ids = set(instance_ids("train")), set(instance_ids("unseen"))
    assert train_ids and unseen_ids and not (train_ids & unseen_ids)
    for split, ids in (("train", train_ids), ("unseen", unseen_ids)):
        scenes = SyntheticScenes(SyntheticConfig(split=split), seed=1)
        used = {int(name.rsplit("_", 1)[1]) for i in range(30) for name in scenes(i).instances}
        assert used <= ids


def test_config_is_validated():
    with pytest.raises(ValueError, match="split"):
        SyntheticConfig(split="test")
    with pytest.raises(ValueError, match="min_objects"):
        SyntheticConfig(min_objects=4, max_objects=2)
