"""The paper's Table I ("Simulation results (MED/Accuracy)"), as printed: the one place its numbers
are held, for the report to set beside ours.

MED in cm on held-out demonstrations, success rate on executed trials; mean ± std over 3 training
seeds. Low / High are the paper's demonstration regimes per task; NFMP (Grid) is trained on the
grid of all task-parameter combinations and evaluated on Wall Avoidance only (NA elsewhere).
DINO-FiLM's row is the paper's; ours runs it only with local DINOv2 weights.
"""

from __future__ import annotations

from dataclasses import dataclass

# The paper's four simulation tasks, in its column order, and their Low / High training sizes.
PAPER_TASKS: tuple[str, ...] = ("wall_avoidance", "incline_pick_place", "cup_stacking", "cube_stacking")
PAPER_TASK_LABELS: dict[str, str] = {
    "wall_avoidance": "Wall Avoidance", "incline_pick_place": "Incline Pick-and-Place",
    "cup_stacking": "Cup Stacking", "cube_stacking": "Cube Stacking",
}
PAPER_SIZES: dict[str, dict[str, int]] = {
    "wall_avoidance": {"Low": 10, "High": 30},
    "incline_pick_place": {"Low": 20, "High": 50},
    "cup_stacking": {"Low": 20, "High": 50},
    "cube_stacking": {"Low": 30, "High": 100},
}


@dataclass(frozen=True)
class PaperCell:
    """One cell of the paper's table: (mean, std) of MED in cm and of the success rate."""

    med_cm: tuple[float, float]
    success: tuple[float, float]


@dataclass(frozen=True)
class PaperRow:
    """A row of the paper's table: its label, the method of ours measured for it (its name in
    :data:`langcompo.evaluate.methods.METHODS`, or None where ours has no such method), the regime
    (``Low`` / ``High``: a size of :data:`PAPER_SIZES`; ``Grid``: NFMP's own training set) and its
    cells per task (None: NA in the paper)."""

    label: str
    method: str | None
    regime: str
    cells: dict[str, PaperCell | None]


def _row(label: str, method: str | None, regime: str, *cells: str) -> PaperRow:
    """A row from the paper's cell text ``"2.72±0.08/0.67±0.04"`` (or ``"NA"``), one per task."""
    parsed: dict[str, PaperCell | None] = {}
    for task, text in zip(PAPER_TASKS, cells, strict=True):
        if text == "NA":
            parsed[task] = None
            continue
        med, ok = (tuple(float(x) for x in part.split("±")) for part in text.split("/"))
        parsed[task] = PaperCell(med_cm=med, success=ok)
    return PaperRow(label, method, regime, parsed)


PAPER_ROWS: tuple[PaperRow, ...] = (
    _row("CNN-CNMP (Low)", "cnn_cnmp", "Low",
         "2.72±0.08/0.67±0.04", "4.35±0.27/0.11±0.03", "10.85±1.39/0.02±0.01", "14.22±0.59/0.00±0.00"),
    _row("CNN-CNMP (High)", "cnn_cnmp", "High",
         "1.70±0.26/0.95±0.02", "2.39±0.43/0.51±0.15", "3.08±0.27/0.16±0.07", "6.07±0.32/0.00±0.00"),
    _row("DP (Low)", "diffusion_policy", "Low",
         "2.31±0.04/0.79±0.02", "3.60±0.08/0.25±0.01", "11.13±1.29/0.02±0.02", "11.55±0.19/0.00±0.00"),
    _row("DP (High)", "diffusion_policy", "High",
         "0.55±0.03/0.99±0.00", "1.49±0.14/0.86±0.04", "2.72±0.09/0.26±0.04", "4.77±0.61/0.11±0.03"),
    _row("NFMP (Grid)", "nfmp", "Grid", "0.85±0.18/0.98±0.01", "NA", "NA", "NA"),
    _row("DINO-FiLM (Low)", "dino_film", "Low",
         "4.46±0.19/0.65±0.02", "5.03±0.13/0.21±0.00", "9.81±0.34/0.00±0.00", "15.10±0.07/0.00±0.00"),
    _row("DINO-FiLM (High)", "dino_film", "High",
         "2.27±0.12/0.84±0.00", "3.71±0.06/0.31±0.06", "6.69±0.06/0.01±0.00", "10.48±0.08/0.00±0.00"),
    _row("CNN-FiLM (Low)", "cnn_film", "Low",
         "1.41±0.19/0.89±0.02", "3.01±0.55/0.40±0.13", "8.74±1.83/0.03±0.01", "9.26±0.74/0.00±0.00"),
    _row("CNN-FiLM (High)", "cnn_film", "High",
         "0.46±0.09/0.99±0.00", "1.18±0.09/0.92±0.05", "2.11±0.20/0.26±0.06", "1.32±0.03/0.66±0.10"),
    _row("Ours w/o gating (Low)", "ours_no_gating", "Low",
         "0.71±0.04/0.99±0.00", "0.89±0.03/0.99±0.01", "1.10±0.03/0.86±0.05", "1.33±0.05/0.85±0.06"),
    _row("Ours (Low)", "ours", "Low",
         "0.51±0.03/0.99±0.00", "0.71±0.02/1.00±0.00", "0.65±0.04/0.99±0.00", "0.72±0.05/0.97±0.02"),
)
