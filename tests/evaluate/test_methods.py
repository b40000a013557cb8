"""The method registry: every method is declared once, and everything that names methods reads it."""

from __future__ import annotations

import pytest

from langcompo.evaluate import baselines
from langcompo.evaluate.baselines.registry import BaselineSpec, baseline_config, build_net, register
from langcompo.evaluate.jobs import SweepConfig
from langcompo.evaluate.methods import METHOD_LABELS, METHODS, OURS, REGISTRY, method


def test_every_method_has_one_entry_in_table_order():
    assert METHODS == ("ours", "ours_no_gating", "cnn_film", "cnn_cnmp", "diffusion_policy", "dino_film")
    assert OURS == ("ours", "ours_no_gating") and set(METHOD_LABELS) == set(METHODS)
    assert METHODS[len(OURS):] == baselines.BASELINES  # the baselines' own registry, in its order
    assert all(baselines.REGISTRY[b].config.METHOD == b for b in baselines.BASELINES)
    assert set(SweepConfig().methods) <= set(METHODS)


def test_lookups_name_the_known_methods():
    with pytest.raises(KeyError, match="known: \\['ours'"):
        method("resnet")
    with pytest.raises(ValueError, match="expected one of \\['cnn_film'"):
        baseline_config("resnet")
    with pytest.raises(ValueError, match="registered twice"):
        register(BaselineSpec(baselines.REGISTRY["cnn_film"].config, build_net, "again"))
    assert REGISTRY["cnn_cnmp"].label == "CNN-CNMP" and not REGISTRY["cnn_cnmp"].ours


@pytest.mark.parametrize("name", ["cnn_film", "cnn_cnmp", "diffusion_policy"])
def test_the_registry_builds_each_method_network(name):
    net = build_net(baseline_config(name), 20)
    assert type(net) is baselines.REGISTRY[name].build and sum(p.numel() for p in net.parameters()) > 0
