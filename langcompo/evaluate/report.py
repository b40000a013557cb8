"""A sweep's report folder: a Markdown table like the paper's Table I, JSON with every number, plots.

Layout::

    report/report.md         per task: methods x training sizes (MED cm, success), mean +- std over
                             training seeds; a robustness table when the sweep has variants
    report/results.json      {"config", "rows": [aggregated rows], "jobs": [every job's result]}
    report/<task>_data_efficiency.png   MED against training size with success beside it (Fig. 7)
    report/paper_data_efficiency.png    the paper's simulation tasks the sweep holds, one MED panel
                                        each (the paper's Fig. 7)

A sweep holding the paper's simulation tasks also gets, first in report.md, Table I laid out like
the paper's (methods and regimes x tasks) with the paper's number beside ours in every cell
(:mod:`langcompo.evaluate.paper_table1`).

A row aggregates the jobs of one (task, method, test segmenter, variant, size) over seeds: each
job gives one MED (the mean over held-out demonstrations) and one success rate; the row reports
their mean and std over the training seeds.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from langcompo.evaluate.methods import GRID, METHOD_LABELS, METHODS
from langcompo.evaluate.metrics import mean_std
from langcompo.evaluate.paper_table1 import PAPER_ROWS, PAPER_SIZES, PAPER_TASK_LABELS, PAPER_TASKS, PaperCell
from langcompo.io import atomic_path, write_json


def aggregate(results: list[dict]) -> list[dict]:
    """One row per (task, method, segmenter, variant, train_size) with mean/std over seeds."""
    groups: dict[tuple, dict[str, list]] = defaultdict(
        lambda: {"med": [], "success": [], "seeds": [], "not_found": 0}
    )
    for r in results:
        j = r["job"]
        for segmenter in dict.fromkeys([*r["med_cm"], *r["success"]]):
            g = groups[(j["task"], j["method"], segmenter, j["variant"], j["train_size"])]
            g["seeds"].append(j["seed"])
            med = r["med_cm"].get(segmenter)
            if med is not None and np.isfinite(med["mean"]):
                g["med"].append(med["mean"])
                g["not_found"] += med.get("not_found", 0)
            if segmenter in r["success"]:
                g["success"].append(r["success"][segmenter]["rate"])
    rows = []
    order = {"oracle": 0, "embedded": 1, "grounded-sam": 2, "rgb": 3}
    for (task, method, segmenter, variant, size), g in sorted(
        groups.items(), key=lambda kv: (kv[0][0], METHODS.index(kv[0][1]), order[kv[0][2]], *kv[0][3:])):
        rows.append({
            "task": task, "method": method, "segmenter": segmenter, "variant": variant, "train_size": size,
            "seeds": sorted(g["seeds"]), "med_cm": mean_std(g["med"]) if g["med"] else None,
            "success": mean_std(g["success"]) if g["success"] else None, "med_not_found": g["not_found"],
        })
    return rows


def _label(row: dict) -> str:
    name = METHOD_LABELS[row["method"]]
    return f"{name} ({row['segmenter']})" if row["segmenter"] != "rgb" else name


def _cell(stat: dict | None, fmt: str) -> str:
    return "-" if stat is None else f"{stat['mean']:{fmt}} ± {stat['std']:{fmt}}"


def _paper_cell(cell: PaperCell | None) -> str:
    if cell is None:
        return "NA"
    (med, med_s), (ok, ok_s) = cell.med_cm, cell.success
    return f"{med:.2f} ± {med_s:.2f} / {ok:.2f} ± {ok_s:.2f}"


def _ours_cell(row: dict | None, seeds: int) -> str:
    """MED / success of ours; "(n of N seeds)" where fewer than the sweep's ``seeds`` have finished."""
    if row is None or (row["med_cm"] is None and row["success"] is None):
        return "-"
    partial = f" ({len(row['seeds'])} of {seeds} seeds)" if len(row["seeds"]) < seeds else ""
    return f"{_cell(row['med_cm'], '.2f')} / {_cell(row['success'], '.2f')}{partial}"


def paper_table(rows: list[dict], config) -> list[str]:
    """Table I of the paper's simulation tasks that the sweep holds, laid out like the paper's:
    one row per method and regime, one column per task, each cell "ours vs paper" (MED cm /
    success, mean ± std over seeds). Ours is measured with the sweep's first test segmenter.
    Methods and regimes the sweep runs but the paper does not report get extra rows marked †;
    a cell with no finished job of ours is "-". None for a sweep that trains no plain jobs of the
    paper's tasks (a robustness sweep whose unperturbed jobs are Table I's own)."""
    tasks = [t for t in PAPER_TASKS if t in config.tasks and config.sizes_for(t)]
    if not tasks:
        return []

    def ours(method: str | None, regime: str, task: str) -> dict | None:
        size = PAPER_SIZES[task].get(regime)  # None: NFMP's grid, whatever its size
        return next((r for r in rows if r["task"] == task and r["method"] == method and r["variant"] == "none"
                     and size in (None, r["train_size"]) and r["segmenter"] in (config.segmenters[0], "rgb")),
                    None)

    n = len(config.seeds)
    in_paper = {(r.method, r.regime) for r in PAPER_ROWS}
    last = {r.method: i for i, r in enumerate(PAPER_ROWS)}  # extra rows in the paper's method order
    extra = sorted(((m, regime) for m in config.methods for regime in ("Low", "High")
                    if (m, regime) not in in_paper and m not in GRID
                    and any(PAPER_SIZES[t][regime] in config.sizes_for(t) for t in tasks)),
                   key=lambda mr: (last.get(mr[0], len(PAPER_ROWS)), METHODS.index(mr[0])))
    sizes = ", ".join(f"{PAPER_TASK_LABELS[t]} {PAPER_SIZES[t]['Low']} / {PAPER_SIZES[t]['High']}"
                      for t in tasks)
    lines = ["## Table I beside the paper's", "",
             "Each cell: ours vs the paper's, MED cm / success, mean ± std over seeds. Ours with the "
             f"{config.segmenters[0]} segmenter, the baselines on RGB. Low / High demonstrations: {sizes}. "
             "NA: not in the paper; -: no finished job of ours.", "",
             "| method (data regime) | " + " | ".join(PAPER_TASK_LABELS[t] for t in tasks) + " |",
             "|---|" + "---|" * len(tasks)]
    for row in PAPER_ROWS:
        cells = [f"{_ours_cell(ours(row.method, row.regime, t), n)} vs {_paper_cell(row.cells[t])}"
                 for t in tasks]
        lines.append(f"| {row.label} | " + " | ".join(cells) + " |")
    for method, regime in extra:
        cells = [_ours_cell(ours(method, regime, t), n) for t in tasks]
        lines.append(f"| {METHOD_LABELS[method]} ({regime}) † | " + " | ".join(cells) + " |")
    if extra:
        lines.append("")
        lines.append("† not in the paper's Table I (ours only; the paper reports ours at Low only).")
    return [*lines, ""]


def markdown(rows: list[dict], title: str, missing: list[str] | None = None,
             lead: list[str] | None = None) -> str:
    """The report's Markdown: ``lead`` (the paper's Table I beside ours, when the sweep holds its
    tasks), one Table I block per task, then robustness per task."""
    lines = [f"# {title}", "",
             "MED: cm on held-out demonstrations of unseen instances (lower is better); success: rate on",
             "unseen-instance scenes executed in ManiSkill. Mean ± std over training seeds.", ""]
    if missing:
        per_task = Counter(key.split("/")[0] for key in missing)
        counts = ", ".join(f"{t} {n}" for t, n in per_task.items())
        lines += [f"Not run yet ({len(missing)} jobs, listed in results.json): " + counts, ""]
    lines += lead or []
    for task in dict.fromkeys(r["task"] for r in rows):
        plain = [r for r in rows if r["task"] == task and r["variant"] == "none"]
        sizes = sorted({r["train_size"] for r in plain})
        if plain:
            lines += [f"## {task}", "",
                      "| method | " + " | ".join(f"MED @{n} | success @{n}" for n in sizes) + " | seeds |",
                      "|---|" + "---|---|" * len(sizes) + "---|"]
            for label in dict.fromkeys(_label(r) for r in plain):
                cells, seeds = [], []
                for n in sizes:
                    row = next((r for r in plain if _label(r) == label and r["train_size"] == n), None)
                    cells += [_cell(row and row["med_cm"], ".2f"), _cell(row and row["success"], ".2f")]
                    seeds.append(str(len(row["seeds"])) if row else "0")
                lines.append(f"| {label} | " + " | ".join(cells) + f" | {' / '.join(seeds)} |")
            lines.append("")
        robust = [r for r in rows if r["task"] == task and r["variant"] != "none"]
        if robust:
            variants = list(dict.fromkeys(r["variant"] for r in robust))
            size = robust[0]["train_size"]
            base = {(_label(r)): r for r in plain if r["train_size"] == size}
            lines += [f"### {task}: robustness at {size} demonstrations", "",
                      "| method | " + " | ".join(f"{v}: MED | {v}: success" for v in ["none",
                                                                                      *variants]) + " |",
                      "|---|" + "---|---|" * (len(variants) + 1)]
            for label in dict.fromkeys(_label(r) for r in robust):
                cells = [_cell(base[label]["med_cm"], ".2f"),
                         _cell(base[label]["success"], ".2f")] if label in base else ["-", "-"]
                for v in variants:
                    row = next((r for r in robust if _label(r) == label and r["variant"] == v), None)
                    cells += [_cell(row and row["med_cm"], ".2f"), _cell(row and row["success"], ".2f")]
                lines.append(f"| {label} | " + " | ".join(cells) + " |")
            lines.append("")
    return "\n".join(lines) + "\n"


def _plot_series(ax, rows: list[dict], task: str, metric: str, colors: dict[str, str] | None = None) -> None:
    """``metric`` (``med_cm`` / ``success``) of ``task``'s plain rows against training size, one
    line per method (and test segmenter), std over seeds as error bars; ``colors``: per label."""
    plain = [r for r in rows if r["task"] == task and r["variant"] == "none"]
    for label in dict.fromkeys(_label(r) for r in plain):
        pts = sorted((r for r in plain if _label(r) == label), key=lambda r: r["train_size"])
        stats = [r[metric] or {"mean": np.nan, "std": 0} for r in pts]
        ax.errorbar([r["train_size"] for r in pts], [s["mean"] for s in stats],
                    yerr=[s["std"] for s in stats], marker="o", capsize=3, label=label,
                    color=(colors or {}).get(label))


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_data_efficiency(rows: list[dict], task: str, path: Path) -> None:
    """MED against training size per method (left) and success (right), with std error bars."""
    fig, (ax_med, ax_ok) = _pyplot().subplots(1, 2, figsize=(9, 3.4))
    _plot_series(ax_med, rows, task, "med_cm")
    _plot_series(ax_ok, rows, task, "success")
    ax_med.set(xlabel="training demonstrations", ylabel="MED (cm)", title=f"{task}: MED")
    ax_ok.set(xlabel="training demonstrations", ylabel="success rate", ylim=(-0.05, 1.05),
              title=f"{task}: success")
    ax_ok.legend(fontsize=7, loc="best")
    _save(fig, path)


def plot_paper_data_efficiency(rows: list[dict], tasks: list[str], path: Path) -> None:
    """The paper's Fig. 7: one panel per task, MED against training size per method, std over
    seeds as error bars."""
    fig, axes = _pyplot().subplots(1, len(tasks), figsize=(3.6 * len(tasks), 3.4), squeeze=False)
    labels = dict.fromkeys(_label(r) for r in rows if r["task"] in tasks and r["variant"] == "none")
    colors = {label: f"C{i % 10}" for i, label in enumerate(labels)}  # a method's colour in every panel
    for ax, task in zip(axes[0], tasks, strict=True):
        _plot_series(ax, rows, task, "med_cm", colors)
        ax.set(xlabel="training demonstrations", ylabel="MED (cm)", title=PAPER_TASK_LABELS[task])
    legend = {label: handle for ax in axes[0] for handle, label in zip(*ax.get_legend_handles_labels())}
    if legend:  # every method of any panel, once
        axes[0][-1].legend(list(legend.values()), list(legend), fontsize=7, loc="best")
    _save(fig, path)


def write_report(config, results: list[dict], folder: str | Path, missing: list[str] | None = None,
                 failed: list[dict] | None = None) -> Path:
    """Write report.md, results.json and the plots into ``folder``; returns it. ``failed``: the
    failure records (job, error, seconds) of the missing jobs whose last attempt raised."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = aggregate(results)
    failed = [{k: f[k] for k in ("job", "error", "seconds")} for f in failed or []]
    write_json(folder / "results.json", {"config": config.to_dict(), "rows": rows, "jobs": results,
                                         "missing": missing or [], "failed": failed})
    text = markdown(rows, f"Sweep {config.name}", missing, lead=paper_table(rows, config))
    if failed:
        lines = []
        for f in failed:
            j = f["job"]
            first = f["error"].splitlines()[0] if f["error"] else ""
            lines.append(f"- {j['task']}/{j['method']}/{j['variant']}/n{j['train_size']}_s{j['seed']}"
                         f" after {f['seconds']:.1f} s: {first}\n")
        text += "\n## Failed jobs\n\n" + "".join(lines)
    with atomic_path(folder / "report.md") as tmp:
        tmp.write_text(text)
    for task in dict.fromkeys(r["task"] for r in rows):
        plot_data_efficiency(rows, task, folder / f"{task}_data_efficiency.png")
    paper = [t for t in PAPER_TASKS if t in config.tasks]
    if paper:
        plot_paper_data_efficiency(rows, paper, folder / "paper_data_efficiency.png")
    return folder
