"""The report of a sweep over the paper's simulation tasks: Table I with the paper's number beside
ours in every cell, and the paper's Fig. 7, rendered from finished jobs faked as result.json files."""

import json
from pathlib import Path

from typer.testing import CliRunner

from langcompo.app import app
from langcompo.evaluate.jobs import SweepConfig, manifest
from langcompo.evaluate.paper_table1 import PAPER_ROWS, PAPER_TASKS
from langcompo.io import write_json

MANIFEST = Path(__file__).resolve().parents[2] / "tasks" / "sweeps" / "paper_table1.yaml"


def _result(job, med: float, rate: float) -> dict:
    segmenter = "oracle" if job.method.startswith("ours") else "rgb"
    return {"job": {"task": job.task, "method": job.method, "train_size": job.train_size, "seed": job.seed,
                    "variant": job.variant},
            "med_cm": {segmenter: {"mean": med, "std": 0.1, "n": 10, "not_found": 0}},
            "success": {segmenter: {"rate": rate, "episodes": []}}}


def _finish(root: Path, jobs, med, rate) -> None:
    for job in jobs:
        write_json(root / "jobs" / job.key / "result.json", _result(job, med(job), rate(job)))


def test_the_papers_table_holds_both_numbers_in_every_cell_and_a_dash_where_ours_is_missing(tmp_path):
    config = SweepConfig.load(MANIFEST)
    jobs = manifest(config)
    of = lambda task, method, size: [j for j in jobs if (j.task, j.method, j.train_size) == (  # noqa: E731
        task, method, size)]
    ours_low, film_high = of("wall_avoidance", "ours", 10), of("cube_stacking", "cnn_film", 100)
    ours_high = of("cup_stacking", "ours", 50)
    _finish(tmp_path, ours_low, lambda j: 0.5 + 0.1 * j.seed, lambda j: 1.0)
    _finish(tmp_path, film_high, lambda j: 1.0 + 0.2 * j.seed, lambda j: 0.6)
    _finish(tmp_path, ours_high[:2], lambda j: 0.4, lambda j: 0.9 + 0.1 * j.seed)

    run = CliRunner().invoke(app, ["sweep", str(MANIFEST), "--out", str(tmp_path), "--report-only"])
    assert run.exit_code == 0, run.output
    text = (tmp_path / "report" / "report.md").read_text()
    assert "Not run yet (115 jobs, listed in results.json)" in text  # 123 jobs, 8 faked
    start = text.index("## Table I beside the paper's")
    table = text[start:text.index("\n## ", start)]
    rows = {line.split(" | ")[0].lstrip("| "): line.split(" | ")[1:] for line in table.splitlines()
            if line.startswith("| ") and "---" not in line}
    assert rows.pop("method (data regime)") == ["Wall Avoidance", "Incline Pick-and-Place", "Cup Stacking",
                                                "Cube Stacking |"]
    assert list(rows)[:len(PAPER_ROWS)] == [r.label for r in PAPER_ROWS]
    assert rows["Ours (Low)"] == ["0.60 ± 0.08 / 1.00 ± 0.00 vs 0.51 ± 0.03 / 0.99 ± 0.00",
                                  "- vs 0.71 ± 0.02 / 1.00 ± 0.00", "- vs 0.65 ± 0.04 / 0.99 ± 0.00",
                                  "- vs 0.72 ± 0.05 / 0.97 ± 0.02 |"]
    assert rows["CNN-FiLM (High)"][3] == "1.20 ± 0.16 / 0.60 ± 0.00 vs 1.32 ± 0.03 / 0.66 ± 0.10 |"
    assert rows["CNN-FiLM (Low)"][3] == "- vs 9.26 ± 0.74 / 0.00 ± 0.00 |"
    assert rows["NFMP (Grid)"] == ["- vs 0.85 ± 0.18 / 0.98 ± 0.01", "- vs NA", "- vs NA", "- vs NA |"]
    assert "DINO-FiLM (High)" in rows  # the paper's row, though this sweep has no DINO weights
    # Ours at High is not in the paper: its own rows, marked, after the paper's rows of ours.
    assert list(rows)[len(PAPER_ROWS):] == ["Ours w/o gating (High) †", "Ours (High) †"]
    assert rows["Ours (High) †"] == ["-", "-", "0.40 ± 0.00 / 0.95 ± 0.05 (2 of 3 seeds)", "- |"]
    assert "† not in the paper's Table I" in text
    assert "| Ours (oracle) | 0.60 ± 0.08 | 1.00 ± 0.00 | 3 |" in text  # the per-task block
    png = (tmp_path / "report" / "paper_data_efficiency.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000
    assert json.loads((tmp_path / "report" / "results.json").read_text())["config"]["pool"][
        "cube_stacking"] == 100


def test_a_sweep_without_the_papers_tasks_has_neither_the_table_nor_the_figure(tmp_path):
    from langcompo.evaluate.report import write_report

    config = SweepConfig(name="t", tasks=("ball_in_box",), train_sizes=(5,), seeds=(0,))
    results = [_result(j, 1.0, 0.5) for j in manifest(config)]
    folder = write_report(config, results, tmp_path / "report")
    assert "beside the paper's" not in (folder / "report.md").read_text()
    assert not (folder / "paper_data_efficiency.png").exists()
    assert (folder / "ball_in_box_data_efficiency.png").is_file()


def test_the_papers_rows_hold_a_cell_per_task():
    assert len(PAPER_ROWS) == 11
    for row in PAPER_ROWS:
        assert list(row.cells) == list(PAPER_TASKS)
    nfmp = next(r for r in PAPER_ROWS if r.regime == "Grid")
    assert [c is None for c in nfmp.cells.values()] == [False, True, True, True]
    dp_high = next(r for r in PAPER_ROWS if r.label == "DP (High)").cells["wall_avoidance"]
    assert dp_high.med_cm == (0.55, 0.03) and dp_high.success == (0.99, 0.0)


def test_the_papers_robustness_sweep_has_no_empty_table(tmp_path):
    """tasks/sweeps/paper_robustness.yaml trains only perturbed jobs (its plain ones are Table I's), so
    its report holds the robustness table and no Table I of dashes."""
    from langcompo.evaluate.report import write_report

    config = SweepConfig.load(MANIFEST.with_name("paper_robustness.yaml"))
    jobs = manifest(config)
    assert jobs and all(j.variant != "none" for j in jobs)
    folder = write_report(config, [_result(j, 0.6, 0.95) for j in jobs], tmp_path / "report")
    text = (folder / "report.md").read_text()
    assert "beside the paper's" not in text
    assert "robustness at 30 demonstrations" in text and "0.60 ± 0.00" in text
