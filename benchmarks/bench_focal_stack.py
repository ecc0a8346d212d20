"""Benchmark: the paper's 20-slice focal stack of a 13×13×434×625×3 float32 light field.

    python benchmarks/bench_focal_stack.py [--runs 3] [--scipy-alphas 2] [--no-loaded]

Methods (timed interleaved, run by run, in one subprocess, as the machine is shared; then each
run once more in its own subprocess for its ``ru_maxrss`` peak):

* ``kernel``: :func:`lfgraph_plugins.refocus.shift_sum.focal_stack` (numba, separable, tiled);
* ``cv2``: the straightforward loop, ``cv2.warpAffine`` (INTER_LINEAR, BORDER_REPLICATE) of every
  view, summed, slice by slice: the baseline of the speed ratio;
* ``scipy``: the same loop with ``scipy.ndimage.shift`` (order=1, mode='nearest'). It is slow, so
  it is timed on ``--scipy-alphas`` slices only and its per-slice time is extrapolated to 20.

Then the kernel and the cv2 loop again with one and with two busy loops ``python3 -c 'while
True: pass'`` beside them (started and killed by the benchmark; each also ends itself after
:data:`BUSY_LIMIT_S`); a summary line gives the three ratios with the load average of each.
Also printed: the memory-bandwidth bound — bytes
the workload must move (the light field read once, the stack written once) ÷ the read bandwidth
measured in the same process (``np.sum`` over the light field on as many threads) — and how far
the kernel is from it.

Printed: median wall time of ≥ 3 runs, per-slice time, the ratio against the cv2 loop, the
largest difference of each stack from the cv2 and scipy results (scipy interpolates exactly in
float64; OpenCV ≥ 4.11 in float32, older versions round sample positions to 1/32 px), and peak
memory above the light field (output stack included), as a multiple of its
size (peak RSS of the run minus RSS after the light field was built).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SHAPE = (13, 13, 434, 625, 3)
DISPARITY = 1.0  # pixels per view step of the synthetic scene


def build_light_field(seed: int = 0) -> np.ndarray:
    """A textured light field: a multi-scale noise texture, view (u, v) displaced by
    round(DISPARITY·(u, v)) px, plus 1 % sensor noise. Built view by view (no LF-size temporaries)."""
    import scipy.ndimage as ndi

    from lfgraph.model import view_offsets

    nu, nv, ny, nx, nc = SHAPE
    rng = np.random.default_rng(seed)
    m = int(np.ceil(DISPARITY * (nu - 1) / 2)) + 1
    base = rng.random((ny + 2 * m, nx + 2 * m, nc), dtype=np.float32)
    tex = 0.6 * ndi.gaussian_filter(base, (1.0, 1.0, 0)) + 0.4 * ndi.gaussian_filter(base, (5.0, 5.0, 0))
    tex = (tex - tex.min()) / np.ptp(tex)
    lf = np.empty(SHAPE, np.float32)
    off = view_offsets(nu)
    for i, du in enumerate(off):
        for j, dv in enumerate(off):
            sy, sx = int(round(DISPARITY * du)), int(round(DISPARITY * dv))
            lf[i, j] = tex[m - sy : m - sy + ny, m - sx : m - sx + nx]
            lf[i, j] += 0.01 * rng.standard_normal((ny, nx, nc), dtype=np.float32)
    return lf


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _stack_kernel(lf, alphas, u, v):
    from lfgraph_plugins.refocus.shift_sum import focal_stack

    return focal_stack(lf, alphas=alphas, u=u, v=v)[0]


def _stack_cv2(lf, alphas, u, v):
    from lfgraph_plugins.refocus.reference import shift_and_sum

    return shift_and_sum(lf, alphas, u, v)  # cv2.warpAffine of every view


def _shift_scipy(view, dy, dx):
    import scipy.ndimage as ndi

    return ndi.shift(view, (-dy, -dx, 0), order=1, mode="nearest")


def _stack_scipy(lf, alphas, u, v):
    from lfgraph_plugins.refocus.reference import shift_and_sum

    return shift_and_sum(lf, alphas, u, v, shift=_shift_scipy)


METHODS = {"kernel": _stack_kernel, "cv2": _stack_cv2, "scipy": _stack_scipy}


def _alphas(n: int) -> np.ndarray:
    from lfgraph.params import AlphaRange
    from lfgraph_plugins.refocus.grid import PAPER_ALPHA

    alphas = AlphaRange(**PAPER_ALPHA).values()
    if n < len(alphas):
        alphas = alphas[np.linspace(0, len(alphas) - 1, n).round().astype(int)]
    return alphas


def _warm_up(u, v) -> float:
    t0 = time.perf_counter()
    for fn in METHODS.values():
        fn(np.zeros((3, 3, 8, 8, 3), np.float32), _alphas(2), u[:3], v[:3])  # JIT load, imports
    return time.perf_counter() - t0


def read_bandwidth(array: np.ndarray, threads: int, *, repeats: int = 3) -> float:
    """Bytes per second with which ``threads`` threads read ``array`` (``np.sum`` of equal row
    blocks; NumPy releases the GIL), best of ``repeats``: the machine's memory read bandwidth."""
    from concurrent.futures import ThreadPoolExecutor

    flat = array.reshape(-1)
    parts = np.array_split(flat, threads)
    best = np.inf
    with ThreadPoolExecutor(max_workers=threads) as pool:
        for _ in range(repeats):
            t = time.perf_counter()
            list(pool.map(np.sum, parts))
            best = min(best, time.perf_counter() - t)
    return flat.nbytes / best


def timing_worker(runs: int, n_scipy: int, out_dir: str) -> None:
    """Time all methods in one process, interleaved run by run (the machine is shared: load
    changes then hit every method alike); save each method's last stack to ``out_dir``."""
    import cv2
    import numba

    from lfgraph.model import view_offsets

    u = v = view_offsets(SHAPE[0])
    warmup = _warm_up(u, v)
    lf = build_light_field()
    sets = {"kernel": _alphas(20), "cv2": _alphas(20), "scipy": _alphas(n_scipy)}
    methods = {m: fn for m, fn in METHODS.items() if m != "scipy" or n_scipy > 0}
    times = {m: [] for m in methods}
    stacks = {}
    bandwidth = read_bandwidth(lf, numba.get_num_threads())
    for _ in range(runs):
        for m, fn in methods.items():
            t = time.perf_counter()
            stacks[m] = fn(lf, sets[m], u, v)
            times[m].append(time.perf_counter() - t)
    for m, st in stacks.items():
        np.save(Path(out_dir) / f"{m}.npy", st)
    print(json.dumps({"times": times, "alphas": {m: a.tolist() for m, a in sets.items()}, "warmup": warmup,
                      "load": os.getloadavg()[0],
                      "bandwidth": bandwidth,
                      "lf_bytes": lf.nbytes, "numba_threads": numba.get_num_threads(),
                      "numba_layer": numba.threading_layer(), "cv2_threads": cv2.getNumThreads()}))


def memory_worker(method: str, n_alphas: int) -> None:
    """One run of one method in a fresh process: peak RSS above the RSS with the LF built."""
    from lfgraph.model import view_offsets

    u = v = view_offsets(SHAPE[0])
    _warm_up(u, v)
    lf = build_light_field()
    rss0 = _rss_bytes()
    METHODS[method](lf, _alphas(n_alphas), u, v)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(json.dumps({"extra_bytes": peak - rss0}))


def _run(args: list[str]) -> dict:
    res = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True)
    if res.returncode:
        raise SystemExit(f"worker {args} failed:\n{res.stderr}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--scipy-alphas", type=int, default=2, help="slices the slow scipy loop is timed on")
    ap.add_argument("--timing-worker", metavar="DIR", help=argparse.SUPPRESS)
    ap.add_argument("--memory-worker", choices=sorted(METHODS), help=argparse.SUPPRESS)
    ap.add_argument("--no-loaded", action="store_true", help="skip the runs with one and two busy loops beside")
    args = ap.parse_args()
    if args.timing_worker:
        timing_worker(args.runs, args.scipy_alphas, args.timing_worker)
        return
    if args.memory_worker:
        memory_worker(args.memory_worker, 20 if args.memory_worker != "scipy" else args.scipy_alphas)
        return
    runs = max(3, args.runs)
    with tempfile.TemporaryDirectory() as tmp:
        print(f"timing kernel, cv2 (20 slices) and scipy ({args.scipy_alphas} slices), {runs} interleaved runs …", flush=True)
        rec = _run(["--timing-worker", tmp, "--runs", str(runs), "--scipy-alphas", str(args.scipy_alphas)])
        stacks = {m: np.load(Path(tmp) / f"{m}.npy") for m in METHODS}
    extra = {}
    for m in METHODS:
        print(f"peak memory of {m} (own process) …", flush=True)
        extra[m] = _run(["--memory-worker", m, "--scipy-alphas", str(args.scipy_alphas)])["extra_bytes"]
    report(rec, stacks, extra, runs)
    rows = [{"busy": 0, "ratio": float(np.median(rec["times"]["cv2"]) / np.median(rec["times"]["kernel"])),
             "load": rec["load"]}]
    if not args.no_loaded:
        rows += [loaded(runs, n) for n in (1, 2)]
    print("\nsummary — 20-slice focal stack, cv2 loop ÷ kernel (median wall), goal ≥ 4× with 1 and 2 busy loops:")
    print("  " + "; ".join(f"{r['busy']} busy loop(s): {r['ratio']:.2f}× (load {r['load']:.1f})" for r in rows))


#: A busy loop (``python3 -c 'while True: pass'``) that ends itself after this many seconds
#: should the benchmark die without stopping it.
BUSY_LIMIT_S = 900


def busy_loops(n: int) -> list[subprocess.Popen]:
    """Start ``n`` busy loops, each ending itself after :data:`BUSY_LIMIT_S` (SIGALRM)."""
    code = f"import signal\nsignal.alarm({BUSY_LIMIT_S})\nwhile True: pass"
    return [subprocess.Popen([sys.executable, "-c", code]) for _ in range(n)]


def loaded(runs: int, n_busy: int) -> dict:
    """The kernel against the cv2 loop again, with ``n_busy`` busy loops beside them."""
    busy = busy_loops(n_busy)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            print(f"\nwith {n_busy} busy loop(s) beside (pids {', '.join(str(b.pid) for b in busy)}): kernel and "
                  f"cv2, {runs} interleaved runs …", flush=True)
            rec = _run(["--timing-worker", tmp, "--runs", str(runs), "--scipy-alphas", "0"])
    finally:
        for b in busy:
            b.kill()
            b.wait()
    med = {m: float(np.median(t)) for m, t in rec["times"].items()}
    print(f"{n_busy} busy: kernel {med['kernel']:.3f} s, cv2 {med['cv2']:.3f} s — {med['cv2'] / med['kernel']:.2f}× "
          f"(load {rec['load']:.1f}; per run: kernel {', '.join(f'{t:.3f}' for t in rec['times']['kernel'])}; "
          f"cv2 {', '.join(f'{t:.3f}' for t in rec['times']['cv2'])})")
    return {"busy": n_busy, "ratio": med["cv2"] / med["kernel"], "load": rec["load"], **med}


def report(rec: dict, stacks: dict, extra: dict, runs: int) -> None:
    """Print the comparison table."""
    lf_mb = rec["lf_bytes"] / 2**20
    alphas = np.asarray(rec["alphas"]["kernel"])
    idx = [int(np.argmin(np.abs(alphas - a))) for a in rec["alphas"]["scipy"]]
    per_slice = {m: float(np.median(t)) / len(rec["alphas"][m]) for m, t in rec["times"].items()}
    print(f"\nfocal stack of a {'×'.join(map(str, SHAPE))} float32 light field ({lf_mb:.0f} MiB), "
          f"{len(alphas)} slices α = {alphas[0]:g} : 0.21 : {alphas[-1]:g}; median of {runs} runs")
    print(f"kernel: numba {rec['numba_threads']} threads ({rec['numba_layer']}); cv2 threads {rec['cv2_threads']}; "
          f"warm-up (cached JIT load + imports) {rec['warmup']:.2f} s")
    print(f"{'method':<8} {'20-slice s':>11} {'s/slice':>8} {'vs cv2':>7} {'max|Δ| cv2':>11} "
          f"{'max|Δ| scipy':>13} {'peak extra':>16}")
    for m in METHODS:
        total = per_slice[m] * len(alphas)
        n = len(rec["alphas"][m])
        note = "" if n == len(alphas) else f"  (timed on {n} slices, extrapolated)"
        own = stacks[m][idx] if m != "scipy" else stacks[m]
        d_cv2 = np.abs(stacks[m] - stacks["cv2"]) if m != "scipy" else np.abs(own - stacks["cv2"][idx])
        d_sp = np.abs(own - stacks["scipy"])
        mb = extra[m] / 2**20
        print(f"{m:<8} {total:11.3f} {per_slice[m]:8.4f} {per_slice['cv2'] / per_slice[m]:6.2f}× "
              f"{d_cv2.max():11.2e} {d_sp.max():13.2e} {mb:7.0f} MiB {mb / lf_mb:4.2f}×{note}")
    print("per-run times (s): " + "; ".join(f"{m} " + ", ".join(f"{t:.3f}" for t in ts) for m, ts in rec["times"].items()))
    need = rec["lf_bytes"] + stacks["kernel"].nbytes  # read the light field once, write the stack once
    bound = need / rec["bandwidth"]
    kernel = per_slice["kernel"] * len(alphas)
    print(f"memory-bandwidth bound: {need / 2**20:.0f} MiB (light field read once + stack written) ÷ "
          f"{rec['bandwidth'] / 1e9:.1f} GB/s measured read bandwidth ({rec['numba_threads']} threads) = "
          f"{bound:.3f} s; the kernel takes {kernel / bound:.1f}× that (it is compute-bound: "
          f"{len(alphas)} α × every view's 4 bilinear taps per output pixel)")
    print("max|Δ| scipy compares on the scipy slices only; peak extra = peak RSS − RSS after building the LF "
          "(one run per method in its own process, output included).")


if __name__ == "__main__":
    main()
