"""``make bench`` / ``make bench-quick``: every benchmark module under bench/ in turn, each in its own
process.

    .venv/bin/python -m bench [--quick] [MODULE ...]

Each module runs with no arguments (full size: results in bench/results/<name>.json) or, with
``--quick``, at toy size (results in bench/results/quick/, not versioned), to check that the suite
runs. MODULE names limit the run to those modules. Prints each module's wall time; exits non-zero
naming the modules that failed.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def modules() -> list[str]:
    """The benchmark modules: every bench/*.py but the package's own files."""
    return sorted(p.stem for p in HERE.glob("*.py") if not p.stem.startswith("_"))


def main() -> None:
    known = modules()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="toy size, results in bench/results/quick/")
    parser.add_argument("names", nargs="*", metavar="MODULE",
                        help=f"only these modules (of {', '.join(known)})")
    args = parser.parse_args()
    unknown = sorted(set(args.names) - set(known))
    if unknown:
        parser.error(f"unknown modules {unknown}; known: {known}")
    failed, seconds = [], {}
    for name in args.names or known:
        print(f"== bench.{name}{' --quick' if args.quick else ''}", flush=True)
        began = time.perf_counter()
        code = subprocess.run([sys.executable, "-m", f"bench.{name}", *(["--quick"] if args.quick else [])],
                              cwd=HERE.parent).returncode
        seconds[name] = time.perf_counter() - began
        if code != 0:
            failed.append(name)
        print(f"== bench.{name}: {'failed' if code else 'ok'} in {seconds[name]:.0f} s", flush=True)
    for name, s in seconds.items():
        print(f"{name:16s} {s:7.0f} s{'  FAILED' if name in failed else ''}")
    if failed:
        sys.exit(f"benchmarks failed: {', '.join(failed)}")


if __name__ == "__main__":
    main()
