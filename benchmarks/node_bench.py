"""Shared machinery of the per-node benchmarks (``bench_vignetting.py``, ``bench_distortion.py``,
``bench_alpha_search.py``): one full-size synthetic Illum capture, the old implementation
imported from git, and interleaved timing with process CPU, wall and load average.

* **Data**: the capture of ``bench_capture.py`` (synthetic-lytro ``size: full``, 7728×5368
  raw → 15×15 views of 434×625×3 float32) run once through ``lenslet-decode →
  vignetting-correction → distortion-correction`` by ``lfgraph run`` into ``--data``
  (default ``$TMPDIR/lfgraph-bench-nodes``), then reused; a node's input store is loaded into
  memory before timing (store reads are not the node's cost).
* **Baseline**: the modules of ``plugins/lfgraph_plugins/{aberration,alpha_search,views}`` at
  ``--baseline`` (default :data:`BASELINE`, the commit before the speed-ups) are extracted with
  ``git archive`` into a package ``lfgraph_baseline`` (imports of those three packages
  rewritten to it; everything else — lfgraph, refocus, quality — is today's). Old and new run in
  the same process, interleaved run by run, so both see the same machine load.
"""

from __future__ import annotations

import importlib
import io
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
#: The commit the speed-ups of issue 12 items 1 + 4 started from.
BASELINE = "076a819"
PACKAGES = ("aberration", "alpha_search", "views")
NODE_PARAMS = {  # bench_capture.py's pipeline
    "vignetting": {"drop_border": 1, "threshold": 0.97},
    "corrected": {"k1": -0.02, "k2": 0.004},
    "search": {},
}


def baseline_package(ref: str = BASELINE) -> str:
    """Extract the stage packages at ``ref`` as ``lfgraph_baseline`` and return its parent folder."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", ref], check=True, capture_output=True,
                         text=True).stdout.strip()
    parent = Path(tempfile.gettempdir()) / f"lfgraph-baseline-{sha}"
    pkg = parent / "lfgraph_baseline"
    if not (pkg / "done").exists():
        paths = [f"plugins/lfgraph_plugins/{p}" for p in PACKAGES]
        tar = subprocess.run(["git", "-C", str(ROOT), "archive", sha, *paths], check=True, capture_output=True).stdout
        pkg.mkdir(parents=True, exist_ok=True)
        (pkg / "__init__.py").write_text(f'"""The stage packages at commit {sha} (benchmark baseline)."""\n')
        with tarfile.open(fileobj=io.BytesIO(tar)) as t:
            for m in t.getmembers():
                if not m.isfile() or not m.name.endswith(".py"):
                    continue
                text = t.extractfile(m).read().decode()
                for p in PACKAGES:
                    text = text.replace(f"lfgraph_plugins.{p}", f"lfgraph_baseline.{p}")
                out = pkg / Path(m.name).relative_to("plugins/lfgraph_plugins")
                out.parent.mkdir(parents=True, exist_ok=True)
                out.write_text(text)
        (pkg / "done").write_text(sha)
    if str(parent) not in sys.path:
        sys.path.insert(0, str(parent))
    return sha


def old(module: str):
    """The baseline's ``module`` (e.g. ``"aberration.vignetting"``)."""
    return importlib.import_module(f"lfgraph_baseline.{module}")


def ensure_data(data: Path) -> Path:
    """Render and process the capture once (``lfgraph run``); return the capture's store folder."""
    import bench_capture

    work = data / "work"
    cap = work / "capture-0"
    if all((cap / f"{n}.zarr" / "zarr.json").exists() or (cap / f"{n}.zarr" / ".zattrs").exists()
           for n in ("decode", "vignetting", "corrected")):
        return cap
    data.mkdir(parents=True, exist_ok=True)
    (data / "catalog.yaml").write_text(bench_capture.catalog_text(1))
    text = bench_capture.pipeline_text(data / "catalog.yaml", work, ["capture-0"])
    text = text[: text.index("  search:")]  # the nodes whose stores are the benchmarks' inputs
    (data / "pipeline.yaml").write_text(text)
    print(f"building the full-size capture in {data} (render + decode + two nodes, ≈ 2 min on 2 cores) …", flush=True)
    subprocess.run([sys.executable, "-m", "lfgraph", "run", str(data / "pipeline.yaml")], check=True,
                   stdout=subprocess.DEVNULL)
    return cap


def load_store(cap: Path, node: str):
    """The node's store, loaded into memory (an in-memory xarray.Dataset)."""
    import xarray as xr

    return xr.open_zarr(cap / f"{node}.zarr").load()


def timed(fn):
    """``(result, wall s, process CPU s)`` of one call."""
    t, c = time.perf_counter(), time.process_time()
    res = fn()
    return res, time.perf_counter() - t, time.process_time() - c


def interleave(cases: dict, runs: int) -> dict:
    """Run every case once per round (after one untimed warm-up each); per case the runs' walls,
    CPUs, load averages and the last result."""
    out = {name: {"wall": [], "cpu": [], "load": [], "result": None} for name in cases}
    for name, fn in cases.items():
        out[name]["result"] = fn()  # warm-up: numba caches, page faults of first allocations
    for _ in range(runs):
        for name, fn in cases.items():
            out[name]["result"] = None  # free the last output before the next run
            res, wall, cpu = timed(fn)
            out[name].update(result=res)
            out[name]["wall"].append(wall)
            out[name]["cpu"].append(cpu)
            out[name]["load"].append(os.getloadavg()[0])
    return out


def report(timings: dict, pairs) -> None:
    """Print median wall, CPU and load per case, then ``old / new`` ratios for each ``(old, new)`` pair."""
    med = statistics.median
    print(f"{'case':<28}{'wall s':>9}{'CPU s':>9}{'load':>7}   (median of {len(next(iter(timings.values()))['wall'])})")
    for name, t in timings.items():
        print(f"{name:<28}{med(t['wall']):9.2f}{med(t['cpu']):9.2f}{med(t['load']):7.1f}")
    for a, b in pairs:
        ta, tb = timings[a], timings[b]
        print(f"{a} / {b}: wall {med(ta['wall']) / med(tb['wall']):.2f}×, CPU {med(ta['cpu']) / med(tb['cpu']):.2f}×")


def psnr(a, b) -> float:
    """PSNR (dB) of ``a`` against the reference ``b``, peak = max |b|; ``inf`` when identical."""
    import numpy as np

    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    mse = float(np.mean((a - b) ** 2))
    return float("inf") if mse == 0 else 10.0 * np.log10(float(np.max(np.abs(b))) ** 2 / mse)


def args(doc: str):
    import argparse

    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--data", type=Path, default=Path(tempfile.gettempdir()) / "lfgraph-bench-nodes",
                    help="folder of the full-size capture (built once, then reused)")
    ap.add_argument("--baseline", default=BASELINE, help="git commit of the old implementation")
    return ap.parse_args()


def context(node: str):
    from lfgraph import StageContext

    return StageContext(capture="capture-0", node=node)


def node_input(doc: str, node: str):
    """The command line, the baseline extracted and ``node``'s store loaded: ``(args, sha, dataset)``."""
    a = args(doc)
    sha = baseline_package(a.baseline)
    return a, sha, load_store(ensure_data(a.data), node)


def kernel_and_stage(sha: str, runs: int, *, kernel, old_kernel, stage, old_stage):
    """Time today's and the baseline's kernel and stage (zero-argument callables) interleaved, print
    the medians and the ratios old / new, stage / kernel; return ``(new, old)`` stage outputs."""
    old_k, old_s = f"kernel old {sha}", f"stage old {sha}"
    t = interleave({"kernel new": kernel, old_k: old_kernel, "stage new": stage, old_s: old_stage}, runs)
    report(t, [(old_k, "kernel new"), (old_s, "stage new"), ("stage new", "kernel new"), (old_s, old_k)])
    return t["stage new"]["result"], t[old_s]["result"]


def print_differences(new, old, variables) -> None:
    """The largest ``|new − old|`` of each variable (and the PSNR of ``lf``)."""
    import numpy as np

    for k in variables:
        d = float(np.max(np.abs(new[k].values - old[k].values)))
        extra = f", PSNR {psnr(new[k].values, old[k].values):.1f} dB" if k == "lf" else ""
        print(f"  {k}: max |new − old| {d:.3g}{extra}")
