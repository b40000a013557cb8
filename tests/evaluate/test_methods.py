"""The method registry: every method is declared once, and everything that names methods reads it."""

from __future__ import annotations

from pathlib import Path

import pytest

from langcompo.evaluate import baselines
from langcompo.evaluate.baselines.registry import BaselineSpec, baseline_config, build_net, register
from langcompo.evaluate.data import grid_path, grid_size, train_path
from langcompo.evaluate.jobs import SweepConfig, manifest, training_pool
from langcompo.evaluate.methods import GRID, METHOD_LABELS, METHODS, OURS, REGISTRY, method


def test_every_method_has_one_entry_in_table_order():
    assert METHODS == ("ours", "ours_no_gating", "ours_paper", "keypoint_mp", "cnn_film", "cnn_cnmp",
                       "diffusion_policy", "nfmp", "dino_film")
    assert OURS == ("ours", "ours_no_gating", "ours_paper", "keypoint_mp")
    assert set(METHOD_LABELS) == set(METHODS)
    assert GRID == ("nfmp",) and METHOD_LABELS["nfmp"] == "NFMP (Grid)"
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


@pytest.mark.parametrize("name", ["cnn_film", "cnn_cnmp", "diffusion_policy", "nfmp"])
def test_the_registry_builds_each_method_network(name):
    net = build_net(baseline_config(name), 20)
    assert type(net) is baselines.REGISTRY[name].build and sum(p.numel() for p in net.parameters()) > 0


def test_a_sweep_manifest_trains_nfmp_once_per_seed_on_the_grid_pool(tmp_path):
    """A grid method ignores train_sizes and the robustness variants: one job per task and seed, at
    3^n demonstrations, reading the task's grid pool; the other methods keep the training pool."""
    manifest_file = tmp_path / "m.yaml"
    manifest_file.write_text("tasks: [wall_avoidance]\nmethods: [cnn_film, nfmp]\ntrain_sizes: [10, 30]\n"
                             "pool: 30\nseeds: [0, 1]\nvariants: [none, temporal_warp]\nrobustness_size: 10\n"
                             f"data_dir: {tmp_path / 'd'}\n")
    config = SweepConfig.load(manifest_file)
    jobs = manifest(config)
    assert sorted(j.key for j in jobs if j.method == "nfmp") == [
        "wall_avoidance/nfmp/none/n81_s0", "wall_avoidance/nfmp/none/n81_s1"]
    assert {(j.train_size, j.variant) for j in jobs if j.method == "cnn_film"} == {
        (10, "none"), (30, "none"), (10, "temporal_warp")}
    nfmp, film = (next(j for j in jobs if j.method == m) for m in ("nfmp", "cnn_film"))
    assert training_pool(nfmp, config) == grid_path("wall_avoidance", tmp_path / "d")
    assert training_pool(film, config) == train_path("wall_avoidance", 30, tmp_path / "d")
    assert grid_size("wall_avoidance") == 81


def test_the_paper_wall_avoidance_manifest_names_nfmp():
    root = Path(__file__).resolve().parents[2]
    config = SweepConfig.load(root / "tasks" / "sweeps" / "paper_table1.yaml")
    assert "nfmp" in config.methods
    assert [j.key for j in manifest(config) if j.method == "nfmp"] == [
        f"wall_avoidance/nfmp/none/n81_s{s}" for s in (0, 1, 2)]


def test_the_recipe_methods_train_with_their_own_recipe_whatever_the_task_names():
    """ours trains with the task spec's recipe; ours_paper with the paper's design and keypoint_mp with
    Keypoint MP's (no neural field) on every task, the sweep's ``ours:`` overrides on top."""
    from langcompo.evaluate.jobs import Job, _method_config
    from langcompo.pipeline import pipeline_config

    sweep = SweepConfig(tasks=("pick_cube",), methods=("ours", "ours_paper", "keypoint_mp"),
                        ours={"motion": {"batch_size": 8}})
    ours, paper, keypoints = (_method_config(Job("pick_cube", m, 20, 1), sweep) for m in sweep.methods)
    assert ours == pipeline_config("pick_cube", {"seed": 1, "segmenter": "oracle",
                                                 "motion": {"batch_size": 8}})
    assert not paper.scene_model.anchored and paper.motion.model.read_from == ()
    assert paper.motion.members == 1
    assert keypoints.scene_model.anchor_shape and keypoints.scene_train.objects.steps == 0
    assert keypoints.motion.model.read_from == (8,)
    assert (keypoints.seed, keypoints.motion.batch_size) == (1, 8)
    assert method("keypoint_mp").recipe == "keypoints" and method("ours").recipe is None
