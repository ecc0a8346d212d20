"""Benchmark: start-up time of the CLI against ``python -c "import xarray, dask.array"``.

    python benchmarks/bench_startup.py [--runs 3]

Each command runs in a fresh interpreter (``sys.executable``), interleaved run by run so that a
shared machine's load falls on all of them alike; printed are the median wall times and each
command's ratio to the baseline's median. The target is ≤ 1.5× for ``lfgraph plugins``,
``lfgraph validate pipelines/demo.yaml`` and ``lfgraph --help``: registering plugins and checking a
pipeline import no numerical kernel (numba, OpenCV, SciPy, scikit-image, distributed,
matplotlib); those load when a stage runs.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = 1.5

COMMANDS = {
    "baseline: import xarray, dask.array": [sys.executable, "-c", "import xarray, dask.array"],
    "lfgraph plugins": [sys.executable, "-m", "lfgraph", "plugins"],
    "lfgraph validate pipelines/demo.yaml": [sys.executable, "-m", "lfgraph", "validate", "pipelines/demo.yaml"],
    "lfgraph --help": [sys.executable, "-m", "lfgraph", "--help"],
}


def wall(cmd: list[str]) -> float:
    """Seconds one command takes, start to exit; it must succeed."""
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr.strip()[-400:]}")
    return seconds


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs of each command (median quoted)")
    args = ap.parse_args(argv)
    for cmd in COMMANDS.values():  # warm the file cache (and .pyc files) once, untimed
        wall(cmd)
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    for _ in range(args.runs):
        for name, cmd in COMMANDS.items():
            times[name].append(wall(cmd))
    base_name = next(iter(COMMANDS))
    base = statistics.median(times[base_name])
    worst = 0.0
    print(f"start-up, median of {args.runs} (fresh interpreter each):")
    for name, ts in times.items():
        med = statistics.median(ts)
        ratio = med / base
        if name != base_name:
            worst = max(worst, ratio)
        runs = ", ".join(f"{t:.2f}" for t in ts)
        mark = "" if name == base_name else f"  ratio {ratio:.2f}× (target ≤ {TARGET}×)"
        print(f"  {name:40s} {med:6.2f} s  [{runs}]{mark}")
    print(f"worst ratio {worst:.2f}× — {'meets' if worst <= TARGET else 'MISSES'} the ≤ {TARGET}× target")
    return 0


if __name__ == "__main__":
    sys.exit(main())
