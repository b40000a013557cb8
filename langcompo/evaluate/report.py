"""A sweep's report folder: a Markdown table like the paper's Table I, JSON with every number, plots.

Layout::

    report/report.md         per task: methods x training sizes (MED cm, success), mean +- std over
                             training seeds; a robustness table when the sweep has variants
    report/results.json      {"config", "rows": [aggregated rows], "jobs": [every job's result]}
    report/<task>_data_efficiency.png   MED against training size with success beside it (Fig. 7)

A row aggregates the jobs of one (task, method, test segmenter, variant, size) over seeds: each
job gives one MED (the mean over held-out demonstrations) and one success rate; the row reports
their mean and std over the training seeds.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from langcompo.evaluate.methods import METHOD_LABELS, METHODS
from langcompo.evaluate.metrics import mean_std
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


def markdown(rows: list[dict], title: str, missing: list[str] | None = None) -> str:
    """The report's Markdown: one Table I block per task, then robustness per task."""
    lines = [f"# {title}", "",
             "MED: cm on held-out demonstrations of unseen instances (lower is better); success: rate on",
             "unseen-instance scenes executed in ManiSkill. Mean ± std over training seeds.", ""]
    if missing:
        per_task = Counter(key.split("/")[0] for key in missing)
        counts = ", ".join(f"{t} {n}" for t, n in per_task.items())
        lines += [f"Not run yet ({len(missing)} jobs, listed in results.json): " + counts, ""]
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


def plot_data_efficiency(rows: list[dict], task: str, path: Path) -> None:
    """MED against training size per method (left) and success (right), with std error bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plain = [r for r in rows if r["task"] == task and r["variant"] == "none"]
    fig, (ax_med, ax_ok) = plt.subplots(1, 2, figsize=(9, 3.4))
    for label in dict.fromkeys(_label(r) for r in plain):
        pts = sorted((r for r in plain if _label(r) == label), key=lambda r: r["train_size"])
        n = [r["train_size"] for r in pts]
        med = [(r["med_cm"] or {"mean": np.nan, "std": 0})["mean"] for r in pts]
        med_s = [(r["med_cm"] or {"std": 0})["std"] for r in pts]
        ok = [(r["success"] or {"mean": np.nan})["mean"] for r in pts]
        ok_s = [(r["success"] or {"std": 0})["std"] for r in pts]
        ax_med.errorbar(n, med, yerr=med_s, marker="o", capsize=3, label=label)
        ax_ok.errorbar(n, ok, yerr=ok_s, marker="o", capsize=3, label=label)
    ax_med.set(xlabel="training demonstrations", ylabel="MED (cm)", title=f"{task}: MED")
    ax_ok.set(xlabel="training demonstrations", ylabel="success rate", ylim=(-0.05, 1.05),
              title=f"{task}: success")
    ax_ok.legend(fontsize=7, loc="best")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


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
    text = markdown(rows, f"Sweep {config.name}", missing)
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
    return folder
