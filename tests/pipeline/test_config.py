"""The 2-D pipeline's defaults, and partial overrides (``train --config``, a sweep's ``ours:``)."""

from langcompo.config import deep_update
from langcompo.pipeline import PipelineConfig, VolumePipelineConfig, pipeline_config


def test_task_defaults_are_pinned():
    """The values the README's end-to-end numbers were measured with (BENCHMARKS.md)."""
    c = PipelineConfig()
    assert c.scene_model.image_size == (96, 96)
    assert (c.search.score_stride, c.search.refine_stride) == (3, 3)
    assert (c.search.max_candidates, c.search.relabel_candidates, c.search.relabel_threshold) == (2, 8, 2.0)
    assert VolumePipelineConfig().search.relabel_candidates is None  # 3-D relabeling keeps its L = 2


def test_partial_overrides_keep_the_task_defaults_they_do_not_name():
    data = {"search": {"refine_steps": 60}, "motion": {"model": {"gating": False}}, "seed": 3}
    c = pipeline_config("ball_in_box", data)
    assert c.search.refine_steps == 60 and c.seed == 3 and c.motion.model.gating is False
    assert (c.search.score_stride, c.search.relabel_candidates) == (3, 8)  # the task's, not SearchConfig's
    assert c.motion.model.hidden == PipelineConfig().motion.model.hidden
    assert PipelineConfig.from_dict(data).search.score_stride == 2  # what a plain from_dict would have given
    # not mutated
    assert data == {"search": {"refine_steps": 60}, "motion": {"model": {"gating": False}}, "seed": 3}


def test_deep_update_merges_dicts_and_replaces_everything_else():
    base = {"a": {"b": 1, "c": [1, 2]}, "d": 4}
    assert deep_update(base, {"a": {"c": [3]}, "e": None}) == {"a": {"b": 1, "c": [3]}, "d": 4, "e": None}
    assert deep_update(base, {"a": 5}) == {"a": 5, "d": 4}
    assert base == {"a": {"b": 1, "c": [1, 2]}, "d": 4}
