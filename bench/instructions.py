"""The instruction parser on the sentence sets of prompts/instructions/: mapped right, refused right.

    .venv/bin/python -m bench.instructions [--quick] [--parts dev heldout] [--misses]

Runs :func:`langcompo.segment.instruction.instruction_prompts` on every sentence of each part
(``dev.yaml``: the part rules may be tuned on; ``heldout.yaml``: kept aside, scored as it comes) and
prints, per part, a table of sentences mapped to exactly the expected per-slot prompts, refusals
refused (a one-line :class:`~langcompo.errors.InstructionError`) and the total, overall and per task.
Any other exception counts as wrong and is shown as a crash. ``--misses`` lists what went wrong.
Writes ``bench/results/instructions.json``. ``--quick``: the first 20 sentences of each part, into
bench/results/quick/.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from dataclasses import asdict, dataclass
from pathlib import Path

import yaml

from langcompo.errors import InstructionError
from langcompo.segment.instruction import instruction_prompts
from langcompo.sim.spec import load_task

SETS = Path(__file__).resolve().parent.parent / "prompts" / "instructions"
RESULTS = Path(__file__).resolve().parent / "results"
PARTS = ("dev", "heldout")


@dataclass(frozen=True)
class Outcome:
    """One sentence: what was expected (prompts or ``"refuse"``), what came back, and whether it is right."""

    task: str
    text: str
    expected: list[str] | str
    got: list[str] | str
    ok: bool


def load_part(name: str, folder: Path = SETS) -> list[dict]:
    """The sentences of ``folder/<name>.yaml``."""
    return yaml.safe_load((folder / f"{name}.yaml").read_text())["sentences"]


def run_one(entry: dict) -> Outcome:
    """Parse one sentence; a refusal or crash is kept as a string starting ``refused:``/``crash:``."""
    expected = "refuse" if entry.get("refuse") else list(entry["prompts"])
    try:
        got: list[str] | str = instruction_prompts(load_task(entry["task"]), entry["text"])
    except InstructionError as exc:
        got = f"refused: {exc}"
    except Exception as exc:  # noqa: BLE001 - a crash is a wrong answer the table must show
        got = f"crash: {type(exc).__name__}: {exc}"
    ok = got.startswith("refused:") if expected == "refuse" and isinstance(got, str) else got == expected
    return Outcome(entry["task"], entry["text"], expected, got, bool(ok))


def tally(outcomes: list[Outcome]) -> dict[str, int]:
    """Counts of a group of outcomes: mapped right of mapped, refused right of refusals, all."""
    mapped = [o for o in outcomes if o.expected != "refuse"]
    refused = [o for o in outcomes if o.expected == "refuse"]
    return {
        "mapped_right": sum(o.ok for o in mapped), "mapped": len(mapped),
        "refused_right": sum(o.ok for o in refused), "refusals": len(refused),
        "right": sum(o.ok for o in outcomes), "total": len(outcomes),
    }


def score(entries: list[dict]) -> dict:
    """Outcomes of a part with their tallies, overall and per task."""
    start = time.perf_counter()
    outcomes = [run_one(e) for e in entries]
    seconds = time.perf_counter() - start
    by_task: dict[str, list[Outcome]] = defaultdict(list)
    for o in outcomes:
        by_task[o.task].append(o)
    return {
        "overall": tally(outcomes),
        "per_task": {t: tally(os) for t, os in sorted(by_task.items())},
        "ms_per_sentence": round(1000 * seconds / max(len(outcomes), 1), 2),
        "outcomes": outcomes,
    }


def _share(right: int, of: int) -> str:
    return f"{right}/{of} ({right / of:.3f})" if of else "-"


def table(name: str, report: dict) -> str:
    """The part's table: one row overall, one per task."""
    rows = [("all", report["overall"]), *report["per_task"].items()]
    width = max(len(r[0]) for r in rows)
    lines = [f"== {name}: {report['ms_per_sentence']} ms per sentence (encoder load included)",
             f"{'task':<{width}}  {'mapped right':>16}  {'refused right':>14}  {'right':>16}"]
    for label, t in rows:
        lines.append(f"{label:<{width}}  {_share(t['mapped_right'], t['mapped']):>16}  "
                     f"{_share(t['refused_right'], t['refusals']):>14}  {_share(t['right'], t['total']):>16}")
    return "\n".join(lines)


def misses(report: dict) -> list[str]:
    """One line per wrong outcome."""
    return [f"  [{o.task}] {o.text!r}: expected {o.expected}, got {o.got}"
            for o in report["outcomes"] if not o.ok]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the first 20 sentences of each part")
    parser.add_argument("--parts", nargs="+", choices=PARTS, default=list(PARTS))
    parser.add_argument("--misses", action="store_true", help="list every wrong outcome")
    args = parser.parse_args()
    limit = 20 if args.quick else None
    reports = {name: score(load_part(name)[:limit]) for name in args.parts}
    for name, report in reports.items():
        print(table(name, report))
        if args.misses:
            print("\n".join(misses(report)) or "  no misses")
    out_dir = RESULTS / "quick" if args.quick else RESULTS
    out_dir.mkdir(parents=True, exist_ok=True)
    payload = {n: {**r, "outcomes": [asdict(o) for o in r["outcomes"]]} for n, r in reports.items()}
    (out_dir / "instructions.json").write_text(json.dumps(payload, indent=1) + "\n")
    print(f"wrote {out_dir / 'instructions.json'}")


if __name__ == "__main__":
    main()
