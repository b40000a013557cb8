"""``make bench``: run every benchmark module under bench/ in turn (each writes bench/results/)."""

import subprocess
import sys
from pathlib import Path

if __name__ == "__main__":
    modules = sorted(p.stem for p in Path(__file__).parent.glob("*.py")
                     if not p.stem.startswith("_") and p.stem != "data")
    failed = []
    for name in modules:
        print(f"== bench.{name}", flush=True)
        if subprocess.run([sys.executable, "-m", f"bench.{name}"]).returncode != 0:
            failed.append(name)
    if failed:
        sys.exit(f"benchmarks failed: {', '.join(failed)}")
