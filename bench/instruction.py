"""Share of plain-English instructions mapped to exactly the expected per-slot prompts.

    .venv/bin/python -m bench.instruction [--set tests/segment/data/instructions.yaml]

Runs :func:`langcompo.segment.instruction.instruction_prompts` on every sentence of the test set
(each with its task and expected prompts, or ``refuse: true``) and reports, per task and overall,
the share mapped exactly, the share of refusals refused, the mean time per sentence, and every
miss. Writes ``bench/results/instruction.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from pathlib import Path

import yaml

from langcompo.errors import InstructionError
from langcompo.segment.instruction import instruction_prompts
from langcompo.sim.spec import load_task

RESULTS = Path(__file__).parent / "results"
DEFAULT_SET = Path(__file__).resolve().parent.parent / "tests" / "segment" / "data" / "instructions.yaml"


def measure(entries: list[dict]) -> dict:
    """Per-sentence outcomes and the shares, per task and overall."""
    rows, per_task = [], defaultdict(lambda: [0, 0])
    start = time.perf_counter()
    for entry in entries:
        try:
            got: list[str] | str = instruction_prompts(load_task(entry["task"]), entry["text"])
        except InstructionError as exc:
            got = f"refused: {exc}"
        ok = isinstance(got, str) if entry.get("refuse") else got == entry["prompts"]
        rows.append(
            {
                "task": entry["task"],
                "text": entry["text"],
                "expected": entry.get("prompts", "refused"),
                "got": got,
                "ok": ok,
            }
        )
        if not entry.get("refuse"):
            per_task[entry["task"]][0] += ok
            per_task[entry["task"]][1] += 1
    seconds = time.perf_counter() - start
    mapped = [r for r in rows if r["expected"] != "refused"]
    refused = [r for r in rows if r["expected"] == "refused"]
    return {
        "sentences": len(mapped),
        "mapped_exactly": sum(r["ok"] for r in mapped) / len(mapped),
        "refusals": len(refused),
        "refused": sum(r["ok"] for r in refused) / max(len(refused), 1),
        "per_task": {t: round(ok / n, 3) for t, (ok, n) in sorted(per_task.items())},
        "ms_per_sentence": round(1000 * seconds / len(rows), 2),
        "misses": [r for r in rows if not r["ok"]],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", type=Path, default=DEFAULT_SET)
    args = parser.parse_args()
    report = measure(yaml.safe_load(args.set.read_text())["sentences"])
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "instruction.json").write_text(json.dumps(report, indent=1) + "\n")
    print(
        f"mapped exactly: {report['mapped_exactly']:.3f} of {report['sentences']} sentences; "
        f"refusals refused: {report['refused']:.2f} of {report['refusals']}; "
        f"{report['ms_per_sentence']} ms each "
        f"(encoder load included)"
    )
    for task, share in report["per_task"].items():
        print(f"  {task}: {share:.3f}")
    for miss in report["misses"]:
        print(f"  miss [{miss['task']}] {miss['text']!r}: expected {miss['expected']}, got {miss['got']}")


if __name__ == "__main__":
    main()
