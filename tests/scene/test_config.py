"""The configs' defaults are pinned (they were chosen by measurement) and validated."""

import pytest

from langcompo.scene import SceneModelConfig, SceneTrainConfig, SearchConfig, StageConfig


def test_model_defaults_are_pinned():
    c = SceneModelConfig()
    assert (c.coord_dim, c.out_channels, c.latent_dim) == (2, 3, 8)
    assert (c.object_width, c.object_depth, c.background_frequencies) == (64, 3, 7)
    assert c.image_size == (64, 64) and c.background_logit == 0.0


def test_train_defaults_are_pinned():
    c = SceneTrainConfig()
    assert (c.background.steps, c.objects.steps, c.joint.steps) == (1500, 900, 500)
    assert c.offset_warmup == 0.4 and c.zoom_start < c.zoom_end


def test_search_defaults_are_pinned():
    c = SearchConfig()
    assert (c.num_samples, c.preselect, c.max_candidates, c.refine_steps) == (64, 2, 2, 20)
    assert (c.threshold, c.refine_lr, c.blur_sigma, c.min_corners) == (1.5, 0.02, 3.0, 3)
    assert (c.relabel_candidates, c.relabel_threshold) == (None, None)


def test_relabel_search_keeps_more_candidates_only_when_asked():
    plain = SearchConfig()
    assert plain.for_relabel() == plain  # None: relabeling keeps what inference keeps
    r = SearchConfig(preselect=2, relabel_candidates=8, relabel_threshold=2.0).for_relabel()
    assert (r.max_candidates, r.preselect, r.threshold) == (8, 8, 2.0)  # at least L refined
    assert SearchConfig(preselect=12, relabel_candidates=4).for_relabel().preselect == 12
    assert "relabel_candidates" not in plain.to_dict()  # earlier configs keep their JSON form
    assert SearchConfig.from_dict(SearchConfig(relabel_candidates=8).to_dict()).relabel_candidates == 8


@pytest.mark.parametrize(
    "build",
    [
        lambda: SceneModelConfig(coord_dim=0),
        lambda: SceneModelConfig(image_size=(2, 64)),
        lambda: StageConfig(lr=0.0),
        lambda: SceneTrainConfig(zoom_start=3.0, zoom_end=1.0),
        lambda: SearchConfig(preselect=100, num_samples=10),
        lambda: SearchConfig(threshold=0.5),
        lambda: SearchConfig(min_corners=1),
    ],
)
def test_invalid_values_are_rejected(build):
    with pytest.raises(ValueError):
        build()


def test_nested_round_trip():
    c = SceneTrainConfig(objects=StageConfig(steps=7, lr=1e-3, batch_size=99), zoom_end=2.5)
    assert SceneTrainConfig.from_dict(c.to_dict()) == c
    m = SceneModelConfig(image_size=(32, 48))
    assert SceneModelConfig.from_dict(m.to_dict()).image_size == (32, 48)
