"""Benchmark: ``lfgraph decode`` on a synthetic Illum capture against the same stages called directly.

    python benchmarks/bench_decode_command.py [--size full|ROWS,COLS] [--runs 3]

The capture (``.LFR`` + white-image folder) is rendered once by the project's synthetic camera
(``--size full``: the 7728 × 5368 Illum sensor; ``ROWS,COLS``: a crop of that many lenslets).
Methods, each in its own subprocess so a run's imports and JIT warm-up count as a user's would:

* ``decode``: ``lfgraph decode CAPTURE --white FOLDER --out DIR --gif --refocus sweep --force
  --no-progress`` — reader guess, recipe, YAML, compile, the engine's threaded run with a zarr
  store per node, ``results.csv`` and the summary;
* ``direct``: the same stages (``lytro-lfr`` reader kernel, ``lenslet-grid``, ``lenslet-decode``,
  ``export-views``, ``focal-stack`` at α = −2 : 0.2 : 2, ``export-png``, ``export-gif``) called
  one after the other in a plain script on in-memory datasets — no stores, no graph.

Printed: the median wall time of each (medians of ``--runs``) and the ratio decode / direct: what
the one command costs over hand-written code doing the same work.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

DIRECT = r"""
import sys, tempfile, time
from pathlib import Path
t0 = time.perf_counter()
from lfgraph.plugins.stage import StageContext
from lfgraph_plugins.lytro.capture import load_lfr
from lfgraph_plugins.lenslet.stage import LensletGrid
from lfgraph_plugins.decode.stage import LensletDecode
from lfgraph_plugins.export.stage import ExportPng
from lfgraph_plugins.export.views_stage import ExportGif, ExportViews
from lfgraph_plugins.refocus.stage import FocalStack
lfr, white, out = sys.argv[1:4]
def ctx(node):
    return StageContext(capture="capture", node=node, artifact_dir=Path(out) / f"{node}.files")
raw = load_lfr(lfr, white_images=white)
grid = LensletGrid().run({"raw": raw}, LensletGrid.Params(), ctx("grid"))
lf = LensletDecode().run({"raw": raw, "grid": grid}, LensletDecode.Params(), ctx("decode"))
ExportViews().run({"lf": lf}, ExportViews.Params(), ctx("views"))
stack = FocalStack().run({"lf": lf}, FocalStack.Params(alpha={"start": -2.0, "stop": 2.0, "step": 0.2}), ctx("stack"))
ExportPng().run({"images": stack}, ExportPng.Params(variables=["focal_stack"]), ctx("refocused"))
ExportGif().run({"stack": stack, "lf": lf}, ExportGif.Params(), ctx("gif"))
print(time.perf_counter() - t0)
"""


def _capture(folder: Path, size) -> tuple[Path, Path]:
    sys.path.insert(0, str(ROOT / "plugins"))
    from lfgraph_plugins.synthetic_camera.files import write_synthetic_capture
    from lfgraph_plugins.synthetic_camera.reader import SyntheticLytroParams, resolve_camera

    params = SyntheticLytroParams(size=size)
    paths = write_synthetic_capture(folder, resolve_camera(params), params.scene, ideal_lf=False)
    return paths["lfr"], paths["white_images"]


def _run_decode(lfr: Path, white: Path, out: Path) -> float:
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "lfgraph", "decode", str(lfr), "--white", str(white), "--out",
                           str(out), "--gif", "--refocus", "sweep", "--force", "--no-progress"],
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"lfgraph decode failed:\n{done.stdout}\n{done.stderr}")
    return wall


def _run_direct(lfr: Path, white: Path, out: Path) -> float:
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", DIRECT, str(lfr), str(white), str(out)], capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"direct script failed:\n{done.stderr}")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="full", help="'full' or ROWS,COLS of lenslets")
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    size = "full" if args.size == "full" else tuple(int(t) for t in args.size.split(","))
    with tempfile.TemporaryDirectory(prefix="bench-decode-command-") as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        lfr, white = _capture(tmp / "capture", size)
        print(f"capture {size}: rendered in {time.perf_counter() - t0:.1f} s ({lfr.stat().st_size / 1e6:.1f} MB)")
        times = {"decode": [], "direct": []}
        for i in range(args.runs):  # interleaved, so load changes hit both alike
            times["decode"].append(_run_decode(lfr, white, tmp / "out"))
            times["direct"].append(_run_direct(lfr, white, tmp / f"direct{i}"))
            print(f"run {i + 1}: decode {times['decode'][-1]:.2f} s, direct {times['direct'][-1]:.2f} s", flush=True)
        med = {k: statistics.median(v) for k, v in times.items()}
        print(json.dumps({"size": args.size, "runs": args.runs, "median_s": {k: round(v, 3) for k, v in med.items()}}))
        print(f"lfgraph decode {med['decode']:.2f} s vs direct stage calls {med['direct']:.2f} s: "
              f"ratio {med['decode'] / med['direct']:.2f}× (medians of {args.runs}, wall incl. start-up)")


if __name__ == "__main__":
    main()
