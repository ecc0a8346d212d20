"""Benchmark: LFToolbox planar / hyperfan baselines on a 13×13×434×625×3 float32 light field.

    python benchmarks/bench_baselines.py [--runs 3] [--baseline-runs 3] [--small] [--busy]

For each filter (planar slope −0.3, hyperfan −0.3 → 1.0, BW 0.04, Gaussian, no padding) it times,
each in a fresh subprocess (peak memory = ``ru_maxrss`` of that process, input included):

* ``fast``: :func:`build_plane` / :func:`build_hyperfan` + :func:`filt4d_fft` (float32, half
  spectrum, pieces of the transform on a thread pool, one thread per core) on R, G, B with no
  weight (LFToolbox appends ones, whose filtered value without padding is the DC gain, so 3
  transforms);
* ``fast+w``: the same with an explicit weight channel that is not constant (ones with one
  sample at 0.5: 4 transforms, as LFToolbox does; a constant weight would take the DC shortcut);
* ``rfftn``: the plain float32 filter with the same H — per channel
  ``irfftn(rfftn(x, workers=-1) · H_half, workers=-1)`` ÷ H(0), clamped (what LFToolbox computes
  for an unpadded light field without weights): the baseline the issue names;
* ``baseline``: the straightforward implementation — H built on the full float64 grid, then
  ``real(numpy.fft.ifftn(numpy.fft.fftn(x)·H))`` in complex128 for ONE channel; its filtering
  time is extrapolated ×4 (R, G, B and the ones weight, as LFToolbox filters four channels).

Medians over the runs, ratio baseline / fast, and the float32 accuracy (max |fast − complex128|
on the channel both computed). ``--busy`` runs one busy loop (``python3 -c 'while True: pass'``)
beside the whole benchmark, as the issue asks. LFToolbox itself under Octave 7.3 on this machine: 41 s planar,
52 s hyperfan (build + filter, 4.7 GB peak; shared/design/lftoolbox-baselines.md).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import textwrap

SHAPE = (13, 13, 434, 625, 3)
SMALL = (5, 5, 60, 80, 3)
SLOPES = {"planar": (-0.3,), "hyperfan": (-0.3, 1.0)}
BW = 0.04
LFTOOLBOX_OCTAVE_S = {"planar": 41.0, "hyperfan": 52.0}

CHILD = textwrap.dedent(
    """
    import json, os, resource, sys, time
    import numpy as np
    from lfgraph_plugins.baselines import freq_filters as ff
    from lfgraph_plugins.baselines.freq_grid import normalized_freq_axis
    from lfgraph_plugins.baselines.filt4d import filt4d_fft, filter_channel_reference

    mode, kind, shape, slopes, bw, ref_path = json.loads(sys.argv[1])
    shape = tuple(shape)
    size = shape[:4]
    if mode.startswith("fast") or mode == "rfftn":  # compile the Numba kernels outside the timing
        tiny = np.zeros((3, 3, 8, 9, 3), np.float32)
        filt4d_fft(tiny, ff.build_hyperfan((3, 3, 8, 9), 0, 1, 0.1), weight=tiny[..., 0] + 1)
        filt4d_fft(tiny, ff.build_plane((3, 3, 8, 9), 0, 0.1))
    lf = np.random.default_rng(0).random(shape, dtype=np.float32)
    res = {}
    c0 = time.process_time()
    t0 = time.perf_counter()
    if mode.startswith("fast"):
        h = ff.build_plane(size, *slopes, bw) if kind == "planar" else ff.build_hyperfan(size, *slopes, bw)
        t1 = time.perf_counter()
        weight = None
        if mode == "fast+w":
            weight = np.ones(size, np.float32)
            weight[0, 0, 0, 0] = 0.5  # not constant: the weight is transformed too
        out, wout = filt4d_fft(lf, h, weight=weight)
        t2 = time.perf_counter()
        if ref_path and os.path.exists(ref_path):
            ref = np.load(ref_path)
            res["max_abs_diff"] = float(np.abs(out[..., 0] - np.clip(ref, 0, 1)).max())
        elif ref_path:  # no complex128 reference this run: the plain rfftn filter's output is it
            np.save(ref_path, out[..., 0])
    elif mode == "rfftn":  # the plain scipy.fft filter, float32, all cores, the same H
        import scipy.fft as sfft

        h = ff.build_plane(size, *slopes, bw) if kind == "planar" else ff.build_hyperfan(size, *slopes, bw)
        half = h.half.astype(np.float32)
        t1 = time.perf_counter()
        out = np.empty(shape, np.float32)
        dc = float(half[0, 0, 0, 0])  # the filtered ones weight of LFToolbox's normalisation
        for c in range(shape[4]):
            spec = sfft.rfftn(lf[..., c], workers=-1)
            spec *= half
            out[..., c] = np.clip(sfft.irfftn(spec, s=size, workers=-1) / dc, 0, 1)
            del spec
        t2 = time.perf_counter()
        if ref_path and os.path.exists(ref_path):
            ref = np.load(ref_path)
            res["max_abs_diff"] = float(np.abs(out[..., 0] - np.clip(ref, 0, 1)).max())
    else:  # the straightforward float64 / complex128 implementation
        f = [np.fft.ifftshift(normalized_freq_axis(n)) for n in size]
        wu, wv, wy, wx = np.meshgrid(*f, indexing="ij", sparse=True)  # ω over (u, v, y, x)
        g = lambda d: np.exp(-d / (bw**2 / np.log(np.sqrt(2))))

        def sym(h, dims):  # max(h, h reflected k -> (N - k) mod N over dims)
            idx = [(-np.arange(n)) % n if d in dims else np.arange(n) for d, n in enumerate(h.shape)]
            return np.maximum(h, h[np.ix_(*idx)])

        def sym4(h):  # LFToolbox's three steps: all dims, then (v, x), then (u, y)
            return sym(sym(sym(h, (0, 1, 2, 3)), (1, 3)), (0, 2))

        if kind == "planar":
            m = slopes[0]
            hh = sym4(g((wv + m * wx) ** 2 + (wu + m * wy) ** 2))
        else:
            m1, m2 = slopes
            c = 1 / np.sqrt(2)
            q1, q2, q3, q4 = c * (wu + wx), c * (wv + wy), c * (wv - wy), c * (wu - wx)
            cone = sym4(g((np.sqrt(q1**2 + q3**2) - np.sqrt(q2**2 + q4**2)) ** 2 / 2))

            def fan(a, x, dims):
                sg = np.where(x < 0, -1.0, 1.0)
                d = np.maximum(np.maximum(0, sg * (a + m1 * x)), np.maximum(0, -sg * (a + m2 * x))) ** 2
                return sym(g(d), dims)

            hh = cone * (fan(wv, wx, (1, 3)) * fan(wu, wy, (0, 2)))
        t1 = time.perf_counter()
        y = filter_channel_reference(lf[..., 0], hh)  # one channel (ones weight: no premultiply)
        t2 = time.perf_counter()
        if ref_path:
            np.save(ref_path, y.astype(np.float32))
    res.update(build=t1 - t0, filter=t2 - t1, cpu=time.process_time() - c0, peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    print(json.dumps(res))
    """
)


def _run(mode, kind, shape, ref_path=""):
    arg = json.dumps([mode, kind, list(shape), list(SLOPES[kind]), BW, ref_path])
    done = subprocess.run([sys.executable, "-c", CHILD, arg], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{mode} {kind} failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3, help="runs of the fast implementation (≥ 3)")
    ap.add_argument("--baseline-runs", type=int, default=3, help="runs of the complex128 baseline (one channel each)")
    ap.add_argument("--small", action="store_true", help=f"quick check on {SMALL} instead of {SHAPE}")
    ap.add_argument("--filters", default="planar,hyperfan")
    ap.add_argument("--busy", action="store_true", help="run one busy loop beside the benchmark")
    args = ap.parse_args(argv)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.busy else None
    try:
        _bench(args)
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()


def _bench(args) -> None:
    shape = SMALL if args.small else SHAPE
    ref_path = "/tmp/bench_baselines_ref.npy"
    print(f"light field {shape} float32, BW {BW}, Gaussian, no padding; medians of runs; peak = ru_maxrss")
    print(f"load average at start {os.getloadavg()[0]:.1f} (2 cores){'; one busy loop beside' if args.busy else ''}")
    for kind in args.filters.split(","):
        if os.path.exists(ref_path):
            os.remove(ref_path)
        base = [_run("baseline", kind, shape, ref_path if i == 0 else "") for i in range(args.baseline_runs)]
        fast, fastw, plain = [], [], []
        for i in range(args.runs):  # interleaved, run by run: the machine's load falls on all alike
            plain.append(_run("rfftn", kind, shape, ref_path if i == 0 else ""))
            fast.append(_run("fast", kind, shape, ref_path if i == 0 else ""))
            fastw.append(_run("fast+w", kind, shape))
        med = lambda rs, k: statistics.median(r[k] for r in rs)  # noqa: E731
        print(f"\n{kind} (slopes {SLOPES[kind]}), {len(base)} baseline / {len(fast)} fast runs")
        p_total = med(plain, "build") + med(plain, "filter")
        f_total = med(fast, "build") + med(fast, "filter")
        print(f"  plain scipy.fft.rfftn/irfftn float32 (workers=-1, same H, RGB): build {med(plain, 'build'):.2f} s + "
              f"filter {med(plain, 'filter'):.2f} s = {p_total:.2f} s [runs "
              + ", ".join(f"{r['build'] + r['filter']:.2f}" for r in plain)
              + f"]; peak {med(plain, 'peak_mb'):.0f} MB; CPU {med(plain, 'cpu'):.2f} s")
        print(f"  fast vs plain rfftn: wall ×{p_total / f_total:.2f} (filter alone ×{med(plain, 'filter') / med(fast, 'filter'):.2f}), "
              f"CPU ×{med(plain, 'cpu') / med(fast, 'cpu'):.2f}")
        if shape == SHAPE:
            print(f"  LFToolbox under Octave (measured earlier, build + filter): {LFTOOLBOX_OCTAVE_S[kind]:.0f} s "
                  f"→ ×{LFTOOLBOX_OCTAVE_S[kind] / f_total:.1f} vs fast (wall), "
                  f"×{LFTOOLBOX_OCTAVE_S[kind] / p_total:.1f} vs plain rfftn")
        for label, rs in (("fast (RGB, no weight)", fast), ("fast + a weight", fastw)):
            times = ", ".join(f"{r['build'] + r['filter']:.2f}" for r in rs)
            print(f"  {label:22s}: build {med(rs, 'build'):.2f} s + filter {med(rs, 'filter'):.2f} s = "
                  f"{med(rs, 'build') + med(rs, 'filter'):.2f} s [runs {times}]; peak {med(rs, 'peak_mb'):.0f} MB; "
                  f"CPU {med(rs, 'cpu'):.2f} s")
        if "max_abs_diff" in fast[0]:
            print(f"  max |fast − {'complex128' if base else 'plain rfftn'}| (channel R, clamped): {fast[0]['max_abs_diff']:.2e}")
        if not base:
            continue
        b_build, b_chan = med(base, "build"), med(base, "filter")
        b_total = b_build + 4 * b_chan
        b_cpu = b_build + 4 * (med(base, "cpu") - b_build)  # single-threaded: build CPU ≈ build wall time
        print(f"  baseline complex128 numpy.fft: build {b_build:.2f} s, filter {b_chan:.2f} s per channel "
              f"(one channel timed, ×4 extrapolated) → {b_total:.2f} s total; peak {med(base, 'peak_mb'):.0f} MB "
              f"(1 channel); fast ×{b_total / f_total:.1f} (wall), CPU ≈ {b_cpu:.1f} s")

if __name__ == "__main__":
    main()
    print(f"\nload average at end {os.getloadavg()[0]:.1f}")
