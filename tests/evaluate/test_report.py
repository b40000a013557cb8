"""Aggregation over seeds, the Table I Markdown, the plots; the sweep manifest and its settings."""

import json

import numpy as np
import pytest

from langcompo.errors import LangcompoError
from langcompo.evaluate.jobs import Job, SweepConfig, manifest, waves
from langcompo.evaluate.report import aggregate, markdown, write_report


def _result(task, method, size, seed, med, rate, variant="none", segmenter="rgb"):
    return {"job": {"task": task, "method": method, "train_size": size, "seed": seed, "variant": variant},
            "med_cm": {segmenter: {"mean": med, "std": 0.1, "n": 5, "not_found": 0}},
            "success": {segmenter: {"rate": rate, "episodes": []}}}


def test_rows_are_mean_and_std_over_seeds():
    results = [_result("ball_in_box", "cnn_film", 20, s, med, ok) for s, med, ok in (
        (0, 1.0, 0.5), (1, 2.0, 0.7), (2, 3.0, 0.9))]
    results += [_result("ball_in_box", "ours", 20, 0, 0.4, 1.0, segmenter="oracle")]
    rows = aggregate(results)
    assert [r["method"] for r in rows] == ["ours", "cnn_film"]  # Table I order
    film = rows[1]
    assert film["seeds"] == [0, 1, 2]
    assert film["med_cm"]["mean"] == pytest.approx(2.0) and film["med_cm"]["std"] == pytest.approx(np.std([
        1, 2, 3]))
    assert film["success"]["mean"] == pytest.approx(0.7)
    assert rows[0]["success"]["std"] == 0.0 and rows[0]["segmenter"] == "oracle"


def test_markdown_has_one_row_per_method_and_the_robustness_table():
    results = [_result("cup_on_paper", m, n, 0, 1.0 + n / 100, 0.5) for m in (
        "ours_no_gating", "diffusion_policy") for n in (20, 50)]
    results += [_result("cup_on_paper", "diffusion_policy", 20, 0, 5.0, 0.1, variant="distractors")]
    text = markdown(aggregate(results), "Sweep t")
    assert "## cup_on_paper" in text
    assert "| Ours w/o gating (rgb) |" not in text and "| Ours w/o gating |" in text
    assert "| MED @20 | success @20 | MED @50 | success @50 |" in text.replace("method ", "")
    assert "1.20 ± 0.00" in text  # MED of the 20-demo rows, std over one seed
    assert "robustness at 20 demonstrations" in text and "5.00 ± 0.00 | 0.10 ± 0.00" in text


def test_write_report_writes_markdown_json_and_a_png(tmp_path):
    results = [_result("ball_in_box", "cnn_cnmp", n, s, 2.0 - n / 50, 0.1 * s) for n in (5,
                                                                                         20) for s in (0, 1)]
    folder = write_report(SweepConfig(name="t"), results, tmp_path / "report")
    data = json.loads((folder / "results.json").read_text())
    assert len(data["rows"]) == 2 and len(data["jobs"]) == 4 and data["config"]["name"] == "t"
    assert (folder / "report.md").read_text().startswith("# Sweep t")
    png = (folder / "ball_in_box_data_efficiency.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000


def test_manifest_covers_the_grid_in_dependency_order():
    config = SweepConfig(tasks=("ball_in_box", "pick_cube"), methods=("cnn_film", "ours_no_gating", "ours"),
                         train_sizes=(5, 20), seeds=(0, 1),
                         variants=("none", "distractors"), robustness_size=20)
    jobs = manifest(config)
    assert len(jobs) == 2 * 2 * (2 + 1) * 3 and len(set(jobs)) == len(jobs)
    first, second = waves(jobs)
    assert all(j.method != "ours_no_gating" and j.variant == "none" for j in first)
    assert {j.variant for j in second} == {"none", "distractors"}
    ours = jobs.index(Job("ball_in_box", "ours", 5, 0))
    assert jobs.index(Job("ball_in_box", "ours_no_gating", 5, 0)) > ours
    assert config.pool_for("ball_in_box") == 50
    with pytest.raises(ValueError, match="pool"):
        SweepConfig(train_sizes=(60,))


def test_dino_jobs_need_local_weights():
    config = SweepConfig(methods=("ours", "dino_film"), train_sizes=(5,), seeds=(0,))
    assert [j.method for j in manifest(config)] == ["ours"]
    config = SweepConfig(methods=("ours", "dino_film"), train_sizes=(5,), seeds=(0,),
                         dino_path="/models/dinov2")
    assert [j.method for j in manifest(config)] == ["ours", "dino_film"]


def test_sweep_config_defaults_and_validation(tmp_path):
    c = SweepConfig()
    assert c.train_sizes == (20, 50) and c.seeds == (0, 1,
                                                     2) and c.episodes == 20 and c.segmenters == ("oracle",)
    assert c.methods == ("ours", "ours_no_gating", "cnn_film", "cnn_cnmp", "diffusion_policy")
    for bad in ({"methods": ("ours", "gpt")}, {"variants": ("rain",)}, {"train_sizes": (0,)},
                {"warp_strength": 1.0}, {"segmenters": ()}):
        with pytest.raises(ValueError):
            SweepConfig(**bad)
    path = tmp_path / "s.yaml"
    path.write_text("name: x\ntasks: [cup_on_paper]\nmethods: [ours, nope]\n")
    with pytest.raises(LangcompoError, match="unknown methods"):
        SweepConfig.load(path)
    path.write_text("name: x\ntasks: [cup_on_paper]\ntrain_sizes: [3]\n")
    assert SweepConfig.load(path).train_sizes == (3,)


def test_a_partial_sweep_reports_what_is_done_and_lists_the_rest(tmp_path):
    from langcompo.evaluate.sweep import write_sweep_report
    from langcompo.io import write_json

    config = SweepConfig(name="p", methods=("cnn_film", "cnn_cnmp"), train_sizes=(20,), seeds=(0, 1))
    done = [j for j in manifest(config) if j.method == "cnn_film"]
    for j in done:
        write_json(tmp_path / "jobs" / j.key / "result.json",
                   _result(j.task, j.method, j.train_size, j.seed, 1.0 + j.seed, 0.5))
    report = write_sweep_report(config, tmp_path)
    data = json.loads((report / "results.json").read_text())
    assert sorted(data["missing"]) == sorted(j.key for j in manifest(config) if j.method == "cnn_cnmp")
    text = (report / "report.md").read_text()
    assert "Not run yet (2 jobs, listed in results.json): ball_in_box 2" in text
    assert "| CNN-FiLM | 1.50 ± 0.50 | 0.50 ± 0.00 | 2 |" in text
