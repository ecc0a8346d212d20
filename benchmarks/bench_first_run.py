"""Benchmark: the first ``lfgraph run pipelines/demo.yaml`` after a fresh install (target ≤ 30 s).

    python benchmarks/bench_first_run.py [--runs 3] [--fresh-clone]

A fresh install has an empty numba cache, so the first run compiles every kernel it uses. Each
run here starts ``lfgraph run`` in a fresh interpreter with a fresh workdir and
``NUMBA_CACHE_DIR`` pointing at

* ``cold``: a new, empty folder — what a user gets right after ``pip install`` (the JIT included);
* ``warm``: the folder a cold run filled — every later run (kernels load from the on-disk cache).

``--fresh-clone``: each cold run instead runs in a new ``git clone`` of this checkout's HEAD
(imported through ``PYTHONPATH``, ahead of the editable install): no ``__pycache__`` at all,
neither Python bytecode nor numba's cache, and numba writes its cache where it would for a user
— into the clone's ``__pycache__`` folders (``NUMBA_CACHE_DIR`` unset); the warm run reuses
that clone.

Runs alternate cold / warm so that a shared machine's load falls on both alike. Printed: the
median wall times, the JIT's share (cold − warm) and the per-stage seconds of the median cold run.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = 30.0


def run_demo(cache_dir: Path | None, workdir: Path, *, root: Path = ROOT) -> tuple[float, float, str]:
    """Wall seconds, CPU seconds (user + system of the child) and stdout of one run.

    ``cache_dir`` None: numba's own cache location (beside the modules of ``root``), and the
    code of ``root`` imported ahead of the installed package.
    """
    env = dict(os.environ)
    if cache_dir is None:
        env.pop("NUMBA_CACHE_DIR", None)
        env["PYTHONPATH"] = os.pathsep.join([str(root), str(root / "plugins"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    else:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "lfgraph", "run", "pipelines/demo.yaml", "--workdir", str(workdir),
                           "--no-progress"], cwd=root, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode != 0:
        raise SystemExit(f"lfgraph run failed ({done.returncode}):\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}")
    return seconds, cpu, done.stdout


def stage_seconds(summary: str) -> dict[str, float]:
    """``node → seconds`` from the run's summary grid (one capture)."""
    return {m[1]: float(m[2]) for m in re.finditer(r"^(\w+)\s+computed (\d+\.\d+)s", summary, re.M)}


def fresh_clone(dest: Path) -> Path:
    """``git clone`` of this checkout's HEAD into ``dest``; checks that its code is what imports."""
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(dest)], check=True)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(dest), str(dest / "plugins")]))
    where = subprocess.run([sys.executable, "-c", "import lfgraph, lfgraph_plugins; print(lfgraph.__file__); "
                            "print(lfgraph_plugins.__file__)"], cwd=dest, env=env, capture_output=True, text=True,
                           check=True).stdout.split()
    if not all(Path(p).is_relative_to(dest) for p in where):
        raise SystemExit(f"the clone's code does not import ahead of the installed package: {where}")
    return dest


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--fresh-clone", action="store_true", help="each cold run in a new git clone (no __pycache__)")
    args = ap.parse_args(argv)
    cold, warm, outputs, cold_cpu, warm_cpu = [], [], [], [], []
    with tempfile.TemporaryDirectory(prefix="lfgraph-first-run-") as tmp:
        tmp = Path(tmp)
        for k in range(args.runs):
            if args.fresh_clone:
                cache, root = None, fresh_clone(tmp / f"clone-{k}")
            else:
                cache, root = tmp / f"numba-cache-{k}", ROOT
                cache.mkdir()
            t, cpu, out = run_demo(cache, tmp / f"cold-{k}", root=root)
            cold.append(t)
            cold_cpu.append(cpu)
            outputs.append(out)
            t, cpu, _ = run_demo(cache, tmp / f"warm-{k}", root=root)
            warm.append(t)
            warm_cpu.append(cpu)
    med_cold, med_warm = statistics.median(cold), statistics.median(warm)
    where = "a fresh git clone each (no __pycache__)" if args.fresh_clone else "this checkout"
    print(f"lfgraph run pipelines/demo.yaml in {where}, fresh workdir each, median of {args.runs}:")
    print(f"  cold (empty numba cache, as after pip install): {med_cold:6.1f} s  [{', '.join(f'{t:.1f}' for t in cold)}]")
    print(f"  warm (numba cache filled by the cold run):      {med_warm:6.1f} s  [{', '.join(f'{t:.1f}' for t in warm)}]")
    print(f"  JIT compilation ≈ cold − warm = {med_cold - med_warm:.1f} s wall")
    cc, wc = statistics.median(cold_cpu), statistics.median(warm_cpu)
    print(f"  CPU time (user + system, less sensitive to other jobs): cold {cc:.1f} s, warm {wc:.1f} s, "
          f"JIT {cc - wc:.1f} s; on 2 idle cores the cold run needs ≥ {cc / 2:.1f} s wall")
    print(f"  load average now {os.getloadavg()[0]:.1f} (2 cores)")
    stages = stage_seconds(outputs[cold.index(med_cold)] if med_cold in cold else outputs[0])
    print("  cold run per stage (s): " + ", ".join(f"{k} {v:.1f}" for k, v in stages.items()))
    print(f"first run {med_cold:.1f} s — {'meets' if med_cold <= TARGET else 'MISSES'} the ≤ {TARGET:.0f} s target")
    return 0


if __name__ == "__main__":
    sys.exit(main())
