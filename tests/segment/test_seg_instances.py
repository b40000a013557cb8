"""Instance selection over a semantic segmenter: one object per prompt, colour words from pixels."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from langcompo.pipeline import perceive
from langcompo.segment.base import SegmentationResult, SegmentationSample
from langcompo.segment.embedded import COLOURS_FILE, build_model, load_embedded, save_embedded
from langcompo.segment.instances import (
    ColourModel,
    InstanceConfig,
    InstanceSelector,
    colour_accuracy,
    components,
    fit_colour_model,
    median_lab,
    one_per_prompt,
)
from langcompo.segment.vocabulary import load_vocabulary

VOCAB = load_vocabulary()
SIZE = 64


def rendered(name: str) -> tuple[int, int, int]:
    """A stand-in for the renderer: colours washed out towards light grey, as lighting does."""
    rgb = np.asarray(VOCAB.colours[name], float)
    return tuple(int(v) for v in 0.55 * rgb + 0.45 * 190.0)


def scene(objects: list[tuple[str, str, tuple[int, int], int]]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A 64x64 image of discs/squares on wood brown; returns (image, category -> union mask)."""
    image = np.full((SIZE, SIZE, 3), (150, 90, 50), np.uint8)
    union: dict[str, np.ndarray] = {}
    for category, colour, (x, y), r in objects:
        m = np.zeros((SIZE, SIZE), np.uint8)
        if category == "ball":
            cv2.circle(m, (x, y), r, 1, -1)
        else:
            cv2.rectangle(m, (x - r, y - r), (x + r, y + r), 1, -1)
        image[m.astype(bool)] = rendered(colour)
        union[category] = union.get(category, np.zeros((SIZE, SIZE), bool)) | m.astype(bool)
    return image, union


class SemanticStub:
    """A semantic segmenter that knows categories but not colours (like the embedded one's weakness)."""

    semantic = True

    def __init__(self, union: dict[str, np.ndarray], colours: ColourModel | None = None):
        self.union, self.colours, self.calls = union, colours, []

    def segment(self, image: np.ndarray, prompts: list[str]) -> SegmentationResult:
        self.calls.append(list(prompts))
        masks = np.stack([self.union.get(VOCAB.parse(p).category,
                                         np.zeros((SIZE, SIZE), bool)) for p in prompts])
        found = masks.any(axis=(1, 2))
        return SegmentationResult(masks, found.astype(np.float32) * 0.9, found)


@pytest.fixture(scope="module")
def colours() -> ColourModel:
    samples = []
    rng = np.random.default_rng(0)
    for k in range(6 * len(VOCAB.colours)):  # 6 objects per colour: each gets its own Gaussian
        name = list(VOCAB.colours)[k % len(VOCAB.colours)]
        image, union = scene([("ball", name, (int(rng.integers(12, 52)), int(rng.integers(12, 52))), 8)])
        samples.append(SegmentationSample(image, union["ball"][None], ["ball"], [name], ["b"]))
    return fit_colour_model(samples, VOCAB)


def test_defaults_are_pinned():
    cfg = InstanceConfig()
    assert (cfg.min_pixels, cfg.erode, cfg.min_colour_posterior, cfg.min_part_fraction) == (6, 1, 0.25, 0.2)
    assert cfg.contrast_rank == 3
    with pytest.raises(ValueError, match="min_colour_posterior"):
        InstanceConfig(min_colour_posterior=1.0)


def test_components_are_largest_first_and_drop_specks():
    m = np.zeros((20, 20), bool)
    m[0:3, 0:3] = True  # 9 px
    m[10:16, 10:16] = True  # 36 px
    m[19, 19] = True  # a speck
    parts = components(m, min_pixels=4)
    assert [int(p.sum()) for p in parts] == [36, 9]


def test_fitted_colour_model_names_washed_out_colours_the_nominal_one_does_not(colours):
    samples = []
    for name in ("blue", "green", "orange", "red"):
        image, union = scene([("ball", name, (32, 32), 9)])
        samples.append(SegmentationSample(image, union["ball"][None], ["ball"], [name], ["b"]))
    assert colour_accuracy(colours, samples) == 1.0
    assert colour_accuracy(ColourModel.nominal(VOCAB.colours), samples) < 1.0
    assert ColourModel.from_json(json.loads(json.dumps(colours.to_json()))).names == colours.names


def test_a_colour_word_picks_that_instance_and_an_absent_colour_matches_nothing(colours):
    image, union = scene([("ball", "red", (12, 12), 6), ("ball", "blue", (40, 20), 8),
                          ("ball", "white", (30, 50), 7),
                          ("box", "green", (50, 50), 6)])
    sel = InstanceSelector(SemanticStub(union, colours))
    result = sel.segment(image, ["red ball", "ball", "yellow ball", "box"])
    assert result.found.tolist() == [True, True, False, True]
    ys, xs = np.nonzero(result.masks[0])
    assert abs(xs.mean() - 12) < 1 and abs(ys.mean() - 12) < 1  # the red one only
    ys, xs = np.nonzero(result.masks[1])
    assert abs(xs.mean() - 40) < 1 and abs(ys.mean() - 20) < 1  # no colour word: the largest ball
    assert not result.masks[2].any() and result.scores[2] == 0.0
    # one segmenter pass: the prompts, then the categories of the colour-qualified ones
    assert sel.base.calls == [["red ball", "ball", "yellow ball", "box", "ball", "ball"]]


def test_touching_instances_of_two_colours_are_split(colours):
    image, union = scene([("box", "blue", (20, 32), 10), ("box", "green", (41, 32), 10)])  # one component
    assert len(components(union["box"], 6)) == 1
    result = InstanceSelector(SemanticStub(union, colours)).segment(image, ["green box"])
    ys, xs = np.nonzero(result.masks[0])
    assert result.found[0] and xs.min() >= 30 and 300 <= result.masks[0].sum() <= 441


def test_a_smaller_object_of_another_colour_touching_the_prompted_one_is_cut_off(colours):
    """A green box with a grey tray touching it: one component, its median green. "green box" keeps
    the green box alone (its box centre is what the motion model reads), "grey tray" the tray."""
    image, union = scene([("box", "green", (22, 32), 12), ("box", "grey", (42, 32), 7)])
    assert len(components(union["box"], 6)) == 1
    selector = InstanceSelector(SemanticStub(union, colours))
    green = selector.segment(image, ["green box"]).masks[0]
    grey = selector.segment(image, ["grey tray"]).masks[0]
    ys, xs = np.nonzero(green)
    assert xs.max() <= 34 and abs(xs.mean() - 22) < 1 and 550 <= green.sum() <= 625
    ys, xs = np.nonzero(grey)
    assert xs.min() >= 35 and abs(xs.mean() - 42) < 1


def test_a_colour_prompt_reads_its_category_by_the_default_phrasing(colours):
    """"grey tray": the grey one of the boxes. The segmenter is asked for "box", which it knows far
    better than the held-out kind "tray" (presence 0.05 in a trial scene)."""
    image, union = scene([("box", "grey", (20, 32), 8), ("box", "blue", (44, 32), 8)])

    class KnowsOnlyBox(SemanticStub):
        def segment(self, image, prompts):
            r = super().segment(image, prompts)
            keep = np.asarray([p.split()[-1] == "box" for p in prompts])
            return SegmentationResult(r.masks & keep[:, None, None], r.scores * keep, r.found & keep)

    stub = KnowsOnlyBox(union, colours)
    result = InstanceSelector(stub).segment(image, ["grey tray"])
    ys, xs = np.nonzero(result.masks[0])
    assert stub.calls[-1] == ["grey tray", "box"]
    assert result.found[0] and abs(xs.mean() - 20) < 1


def test_a_fragment_split_off_an_object_is_not_taken_for_it(colours):
    """A blue box whose colour is a little off, and a 3x3 fragment of purer blue beside it (its
    shaded edge, split off by the mask): "blue box" takes the box, and a region of fragments only
    matches nothing."""
    image, union = scene([("box", "blue", (24, 32), 10)])
    off = (0.8 * np.asarray(rendered("blue")) + 0.2 * np.asarray(rendered("purple"))).astype(np.uint8)
    image[union["box"]] = off
    fragment = np.zeros_like(union["box"])
    fragment[30:35, 40:45] = True  # 5x5: 3x3 left after the 1 px erosion
    image[fragment] = rendered("blue")
    region = union["box"] | fragment
    result = InstanceSelector(SemanticStub({"box": region}, colours)).segment(image, ["blue box"])
    assert result.found[0] and result.masks[0].sum() == union["box"].sum()
    assert InstanceSelector(SemanticStub({"box": region}, colours),
                            config=InstanceConfig(min_part_fraction=0.0)).segment(
        image, ["blue box"]).masks[0].sum() == fragment.sum()  # the rule is what keeps the box


def test_only_semantic_segmenters_are_wrapped_and_perceive_uses_it(colours):
    image, union = scene([("ball", "red", (12, 12), 6), ("ball", "blue", (40, 20), 8),
                          ("box", "green", (50, 50), 6)])
    stub = SemanticStub(union, colours)
    assert isinstance(one_per_prompt(stub), InstanceSelector)
    not_semantic = SemanticStub(union)
    not_semantic.semantic = False
    assert one_per_prompt(not_semantic) is not_semantic
    perceived = perceive(image, ["red ball", "box"], "segmenter", stub)
    # only the red ball reaches the scene model
    assert perceived.masks[0].sum() == union["ball"][:25, :25].sum()


def test_embedded_checkpoint_carries_its_colour_model(tiny_config, tmp_path, colours):
    save_embedded(tmp_path / "seg", build_model(tiny_config, 0), tiny_config)
    assert load_embedded(tmp_path / "seg").colours is None  # falls back to the nominal prior
    (tmp_path / "seg" / COLOURS_FILE).write_text(json.dumps(colours.to_json()))
    loaded = load_embedded(tmp_path / "seg").colours
    np.testing.assert_allclose(loaded.means, colours.means)
    assert InstanceSelector(SemanticStub({}, loaded)).colours is loaded


def test_without_a_colour_word_the_surest_object_wins_over_the_largest(colours):
    image, union = scene([("ball", "red", (12, 12), 9), ("ball", "blue", (44, 44), 5)])
    probs = np.where(union["ball"], 0.7, 0.0).astype(np.float32)
    probs[32:, 32:] = np.where(union["ball"][32:, 32:], 0.99, 0.0)  # the small blue one is surer

    class WithProbabilities(SemanticStub):
        def segment(self, image, prompts):
            r = super().segment(image, prompts)
            return SegmentationResult(r.masks, r.scores, r.found, np.stack([probs] * len(prompts)))

    ys, xs = np.nonzero(InstanceSelector(WithProbabilities(union, colours)).segment(image, ["ball"]).masks[0])
    assert abs(xs.mean() - 44) < 1 and abs(ys.mean() - 44) < 1
    ys, xs = np.nonzero(InstanceSelector(SemanticStub(union, colours)).segment(image, ["ball"]).masks[0])
    assert abs(xs.mean() - 12) < 1  # without probabilities: the largest
    with pytest.raises(ValueError, match="probabilities"):
        SegmentationResult(union["ball"][None], np.ones(1, np.float32), np.ones(1, bool), probs[None, :5])


def test_a_sure_speck_does_not_outrank_the_object_it_is_a_fragment_beside(colours):
    """Wall Avoidance's goal disc (its rim soft, mean probability under 0.9) lost to six sure pixels at
    a wall's edge: a component under ``min_part_fraction`` of the largest is never the answer."""
    image, union = scene([("ball", "orange", (40, 30), 8)])
    probs = np.where(union["ball"], 0.85, 0.0).astype(np.float32)
    union["ball"][5:7, 5:8] = True  # the speck: 6 pixels, surer than the disc
    probs[5:7, 5:8] = 1.0

    class WithProbabilities(SemanticStub):
        def segment(self, image, prompts):
            r = super().segment(image, prompts)
            return SegmentationResult(r.masks, r.scores, r.found, np.stack([probs] * len(prompts)))

    kept = InstanceSelector(WithProbabilities(union, colours)).segment(image, ["ball"]).masks[0]
    ys, xs = np.nonzero(kept)
    assert kept.sum() > 150 and abs(xs.mean() - 40) < 1 and abs(ys.mean() - 30) < 1
    loose = InstanceSelector(WithProbabilities(union, colours), config=InstanceConfig(min_part_fraction=0.0))
    assert loose.segment(image, ["ball"]).masks[0].sum() == 6  # without the rule the speck wins


def test_a_kind_word_among_several_objects_of_its_category_is_refused_as_ambiguous(colours):
    """The segmenter knows categories, not kinds: "baseball" with two balls in view names one of
    them it cannot tell; the bare category takes the surest, a colour picks, one ball is no question."""
    from langcompo.segment.base import PromptNotFoundError

    image, union = scene([("ball", "red", (12, 12), 8), ("ball", "white", (44, 44), 8)])
    selector = InstanceSelector(SemanticStub(union, colours))
    result = selector.segment(image, ["baseball", "ball", "white baseball"])
    assert list(result.found) == [False, True, True] and not result.masks[0].any()
    assert "'baseball' could be any of the 2 ball objects in view" in result.ambiguous[0]
    assert result.ambiguous[1:] == (None, None)
    ys, xs = np.nonzero(result.masks[2])
    assert abs(xs.mean() - 44) < 1  # the white one
    with pytest.raises(PromptNotFoundError, match="could be any of the 2 ball"):
        result.require_found(["baseball", "ball", "white baseball"])
    single, union1 = scene([("ball", "white", (44, 44), 8)])
    assert InstanceSelector(SemanticStub(union1, colours)).segment(single, ["baseball"]).found[0]
    speck, union2 = scene([("ball", "white", (40, 40), 10), ("ball", "red", (8, 8), 2)])  # a fragment
    assert InstanceSelector(SemanticStub(union2, colours)).segment(speck, ["baseball"]).found[0]


def test_prompts_naming_different_colours_of_one_category_share_its_objects_out(colours):
    """Beside a red and a blue box, a lime one (which the colour model names yellow, not green) is
    "the green box"; a blue box is never "the green one", so green stays unfound without the lime."""
    lime = tuple(int(v) for v in 0.55 * np.asarray((150, 215, 60)) + 0.45 * 190.0)
    image, union = scene([("box", "red", (12, 12), 6), ("box", "blue", (50, 14), 6)])
    m = np.zeros((SIZE, SIZE), np.uint8)
    cv2.rectangle(m, (26, 40), (38, 52), 1, -1)
    image[m.astype(bool)] = lime
    assert colours.posterior(median_lab(image, m.astype(bool)))[colours.names.index("green")] < 0.25
    with_lime = {"box": union["box"] | m.astype(bool)}
    sel = InstanceSelector(SemanticStub(with_lime, colours))
    result = sel.segment(image, ["red box", "green box", "blue box"])
    assert result.found.tolist() == [True, True, True]
    centres = [tuple(np.argwhere(mask).mean(axis=0).round()) for mask in result.masks]  # (y, x)
    assert centres == [(12, 12), (46, 32), (14, 50)]
    assert not InstanceSelector(SemanticStub(with_lime, colours)).segment(image, ["green box"]).found[0]
    three = ["red box", "green box", "blue box"]
    alone = InstanceSelector(SemanticStub(union, colours)).segment(image, three)  # no lime box: no green
    assert alone.found.tolist() == [True, False, True]


def test_an_object_in_pieces_keeps_every_piece_of_its_colour(colours):
    """Two walls, each in two pieces either side of its opening, one grey and one brown: "grey wall"
    and "brown wall" (the vocabulary's ``pieces``) each get both pieces of theirs; a cube, whose
    objects are whole, still gets one component."""
    assert "wall" in VOCAB.pieces and "cube" not in VOCAB.pieces
    image = np.full((SIZE, SIZE, 3), (150, 90, 50), np.uint8)
    walls = {"grey": np.zeros((SIZE, SIZE), bool), "brown": np.zeros((SIZE, SIZE), bool)}
    for colour, x in (("grey", 16), ("brown", 44)):
        for y0, y1 in ((2, 24), (36, 62)):  # the opening between y = 24 and 36
            walls[colour][y0:y1, x - 2:x + 2] = True
        image[walls[colour]] = rendered(colour)
    cubes = np.zeros((SIZE, SIZE), bool)
    cubes[4:10, 26:32] = cubes[50:58, 26:34] = True
    image[cubes] = rendered("red")
    union = {"wall": walls["grey"] | walls["brown"], "cube": cubes}
    result = InstanceSelector(SemanticStub(union, colours)).segment(image, ["grey wall", "brown wall", "wall",
                                                                           "cube"])
    assert result.found.all()
    assert (result.masks[0] == walls["grey"]).all() and (result.masks[1] == walls["brown"]).all()
    assert (result.masks[2] == union["wall"]).all()  # a bare prompt: the pieces together
    assert len(components(result.masks[3], 6)) == 1


def test_pieces_must_name_a_category(tmp_path):
    from langcompo.errors import LangcompoError
    from langcompo.segment.vocabulary import save_vocabulary

    path = tmp_path / "v.yaml"
    save_vocabulary(VOCAB, path)
    assert load_vocabulary(path).pieces == VOCAB.pieces  # written and read back
    path.write_text(path.read_text().replace("pieces:\n- wall", "pieces:\n- fence post"))
    with pytest.raises(LangcompoError, match="fence post"):
        load_vocabulary(path)
