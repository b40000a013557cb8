"""The prompt vocabulary: the issue's phrasings, disjoint held-out set, parsing."""

from __future__ import annotations

import numpy as np
import pytest

from langcompo.errors import LangcompoError
from langcompo.segment.vocabulary import load_vocabulary


@pytest.fixture(scope="module")
def vocab():
    return load_vocabulary()


def test_categories_and_issue_phrasings(vocab):
    assert set(vocab.categories) == {"ball", "box", "cup", "paper", "bowl", "cube", "cylinder",
                                     "wall", "goal", "platform", "carton", "cabinet"}  # the tasks' fixtures
    assert {"ball", "tennis ball", "sphere"} <= set(vocab.train["ball"])
    assert {"cup", "mug", "glass"} <= set(vocab.train["cup"])
    assert {"box", "container", "carton"} <= set(vocab.train["box"])
    assert {"paper", "sheet of paper", "card"} <= set(vocab.train["paper"])
    assert {"cube", "block"} <= set(vocab.train["cube"]) and {"cylinder",
                                                              "can"} <= set(vocab.train["cylinder"])
    assert vocab.default_prompt("ball") == "ball" and vocab.default_prompt("paper") == "paper"
    assert {"red", "blue", "brown", "grey", "cream", "light blue"} <= set(vocab.colours)


def test_held_out_phrasings_are_never_train_phrasings(vocab):
    train = set(vocab.all_prompts("train", with_colours=False))
    held = set(vocab.all_prompts("held_out", with_colours=False))
    assert held and not (train & held)
    assert all(vocab.held_out[c] for c in vocab.categories)


def test_parse_resolves_colour_and_category(vocab):
    spec = vocab.parse("Red  Tennis Ball")
    assert (spec.category, spec.colour) == ("ball", "red")
    assert vocab.parse("baseball").category == "ball" and vocab.parse("baseball").colour is None
    assert vocab.parse("giraffe") is None
    light = vocab.parse("light blue glass cup")
    assert (light.category, light.colour) == ("cup", "light blue")
    assert vocab.parse("playing card").category == "paper"
    assert spec.matches("ball", "red") and not spec.matches("ball", "blue") and not spec.matches("cup", "red")


def test_sample_draws_from_the_split_only(vocab):
    rng = np.random.default_rng(0)
    texts = {vocab.sample("cup", rng, "held_out").text for _ in range(50)}
    assert texts == set(vocab.held_out["cup"])
    assert vocab.sample("cup", rng, "train", colour="blue").text.startswith("blue ")


def test_a_phrasing_in_two_categories_is_rejected(tmp_path):
    bad = tmp_path / "v.yaml"
    bad.write_text("categories:\n  a: {train: [thing]}\n  b: {train: [thing]}\ncolours: {red: [1, 2, 3]}\n")
    with pytest.raises(LangcompoError, match="two categories"):
        load_vocabulary(bad)
    with pytest.raises(LangcompoError, match="no prompt vocabulary"):
        load_vocabulary(tmp_path / "missing.yaml")


def test_covers_the_sim_instances(vocab):
    """Every category and colour name of tasks/instances.yaml can be prompted."""
    import yaml

    from langcompo.segment.vocabulary import DEFAULT_VOCABULARY

    path = DEFAULT_VOCABULARY.parents[1] / "tasks" / "instances.yaml"
    assert path.is_file(), f"{path} is tracked and ships beside prompts/"
    entries = [e for e in yaml.safe_load(path.read_text())["instances"] if e["category"] != "mesh"]
    assert {e["category"] for e in entries} <= set(vocab.categories)
    assert {e["color_name"] for e in entries} <= set(vocab.colours)


def test_confusable_groups_give_look_alikes(vocab, tmp_path):
    assert vocab.confusable_with(["box"]) == {"paper", "carton", "platform", "cabinet", "cube"}
    assert vocab.confusable_with(["ball", "bowl"]) == {"cube", "cylinder"} | {"cup"} | {"goal", "paper"}
    base = vocab.restricted(("ball", "box", "cup", "paper", "bowl", "cube", "cylinder"))
    assert base.confusable_with(["box"]) == {"paper"}
    assert vocab.confusable_with([]) == set()
    bad = tmp_path / "v.yaml"
    bad.write_text("categories:\n  a: {train: [thing]}\nconfusable: [[a, zebra]]\ncolours: {red: [1, 2, "
                   "3]}\n")
    with pytest.raises(LangcompoError, match="unknown categories"):
        load_vocabulary(bad)
