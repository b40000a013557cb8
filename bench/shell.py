"""How interactive `langcompo shell` is: start-up, and per typed step the time to the generation's
summary, to the printed result, and the files written after it.

    .venv/bin/python -m bench.shell [--quick] [--model tasks/models/ball_in_box] [--steps 5] [--seed 0]

Drives the shell as a user does, through :meth:`Shell.handle` (the loop's one call per typed line),
with a console that stamps every line it prints: ``summary_s`` is typed line -> "found ..." line,
``result_s`` typed line -> "success/failure in ..." line, ``files_after_s`` the wait after the result
until the step's panel and video are on disk (written in the background; a user typing the next
line does not wait for them). The same ``--steps`` prompts run twice on the same scene (``reset``
to the seed between): once with video, once without; the generations are identical (same image,
same seed). The first step of a shell pays one-off costs (lavapipe compiling the cameras' shaders,
torch's first calls): medians and maxima are over the steps after it, the first reported apart.
Writes bench/results/shell.json with the machine's load average. ``--quick``: two steps each way,
into bench/results/quick/.
"""

from __future__ import annotations

import argparse
import io
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from rich.console import Console

from langcompo.io import write_json
from langcompo.pipeline import SHIPPED
from langcompo.pipeline.config import inference_threads
from langcompo.shell import Shell, open_shell

RESULTS = Path(__file__).resolve().parent / "results"
ROOT = Path(__file__).resolve().parents[1]
# The shipped ball_in_box scene of seed 0 holds: baseball, grey tray, red ball, blue ball, green box.
LINES = ("put the red ball in the green box", "blue ball, grey tray", "baseball, green box",
         "red ball, grey tray", "move the blue ball into the green box")


class StampedStream(io.StringIO):
    """A console file that records (seconds since ``mark``, line) for every line printed."""

    def __init__(self) -> None:
        super().__init__()
        self.mark = time.perf_counter()
        self.lines: list[tuple[float, str]] = []

    def write(self, text: str) -> int:
        now = time.perf_counter() - self.mark
        self.lines += [(now, line) for line in text.splitlines() if line.strip()]
        return super().write(text)


def first_after(stream: StampedStream, since: float, word: str) -> float | None:
    return next((t for t, line in stream.lines if t >= since and line.startswith(word)), None)


def type_line(shell: Shell, stream: StampedStream, line: str) -> dict:
    """One typed line, timed; waits for its background files afterwards (timed apart)."""
    began = time.perf_counter() - stream.mark
    shell.handle(line)
    ended = time.perf_counter() - stream.mark
    shell.session.flush()
    flushed = time.perf_counter() - stream.mark
    row = shell.session.scene.steps[-1]
    summary = first_after(stream, began, "found ")
    result = first_after(stream, began, "success in") or first_after(stream, began, "failure in")
    return {"line": line, "success": row.success, "found": row.found, "began": began,
            "summary_s": None if summary is None else summary - began,
            "result_s": (result if result is not None else ended) - began,
            "files_after_s": flushed - ended,
            "summary_after_plan_s": None if summary is None else summary - began - row.timings["plan_s"],
            **{k: round(v, 3) for k, v in row.timings.items()}}


def stats(rows: list[dict], key: str) -> dict:
    values = np.array([r[key] for r in rows if r[key] is not None], dtype=float)
    return {"median": float(np.median(values)), "max": float(values.max())} if values.size else {}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two steps with video, two without")
    parser.add_argument("--model", type=Path, default=SHIPPED)
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.quick:
        args.steps = 2  # the first step with video pays the one-off costs; medians need one more
    results = (RESULTS / "quick" if args.quick else RESULTS) / "shell.json"
    model = args.model.resolve()
    model = model.relative_to(ROOT) if model.is_relative_to(ROOT) else model  # results name no local folders
    torch.set_num_threads(inference_threads())  # as the shell's generations run
    lines = [LINES[k % len(LINES)] for k in range(args.steps)]
    load_before = os.getloadavg()
    stream = StampedStream()
    console = Console(file=stream, width=200, color_system=None)
    with tempfile.TemporaryDirectory() as tmp:
        began = time.perf_counter()
        shell = open_shell("ball_in_box", args.model, seed=args.seed, out_dir=Path(tmp), console=console)
        startup = time.perf_counter() - began
        typed = time.perf_counter() - stream.mark
        # as the loop does at its first prompt; the first line follows at once (the worst case)
        shell.session.warm_up()
        try:
            runs = {}
            for video in (True, False):
                shell.video = video
                shell.handle(f"reset {args.seed}")
                runs["video" if video else "no_video"] = [type_line(shell, stream, line) for line in lines]
        finally:
            shell.session.close()
    out = {
        "command": f"python -m bench.shell --model {model} --steps {args.steps} --seed {args.seed}",
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, torch threads "
                   f"{torch.get_num_threads()}",
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "load_average_before": [round(x, 2) for x in load_before],
        "load_average_after": [round(x, 2) for x in os.getloadavg()],
        "video": shell.session.video.to_dict(),
        "startup_s": startup,
        "targets": {"summary_s": 1.0, "result_s_video": 5.0},
    }
    for name, rows in runs.items():
        rest = rows[1:] if name == "video" else rows  # the video run's first step is the shell's first
        if name == "video":  # from the first prompt shown, the one-off warm-up included
            rows[0]["result_from_prompt_s"] = rows[0]["result_s"] + rows[0]["began"] - typed
        out[name] = {"first_step": rows[0] if name == "video" else None,
                     **{key: stats(rest, key) for key in ("summary_s", "summary_after_plan_s", "result_s",
                                                          "files_after_s", "plan_s",
                                                          "execute_s", "frames_s")},
                     "steps": rows}
    print(f"start-up {startup:.1f} s; load average {load_before[0]:.2f} -> {os.getloadavg()[0]:.2f}")
    first = out["video"]["first_step"]
    print(f"first step (one-off costs): summary {first['summary_s']:.1f} s, result {first['result_s']:.1f} "
          f"s; {first['result_from_prompt_s']:.1f} s from the first prompt shown (the warm-up included)")
    for name in runs:
        r = out[name]
        print(f"{name:>8}: summary median {r['summary_s']['median']:.2f} s "
              f"(max {r['summary_s']['max']:.2f}), "
              f"result median {r['result_s']['median']:.2f} s (max {r['result_s']['max']:.2f}), files after "
              f"{r['files_after_s']['median']:.2f} s; plan {r['plan_s']['median']:.2f} s, execute "
              f"{r['execute_s']['median']:.2f} s of which video frames {r['frames_s']['median']:.2f} s")
    write_json(results, out)


if __name__ == "__main__":
    main()
