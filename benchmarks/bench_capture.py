"""Benchmark: one full-size synthetic Illum capture end to end, and a batch sharing a white image.

    python benchmarks/bench_capture.py                   # one capture, 3 timed runs per mode (≈ 4 min on 2 cores)
    python benchmarks/bench_capture.py --runs 1          # one timed run per mode
    python benchmarks/bench_capture.py --batch 8 --workers 2   # also 8 captures on a 2-worker LocalCluster
    python benchmarks/bench_capture.py --persist-all     # every node stored (before `persist: false`)

The pipeline is ``source (synthetic-lytro, 7728×5368) → lenslet-decode → vignetting-correction
→ distortion-correction → alpha-search → biqa`` (the nodes of ``pipelines/full-capture.yaml``,
the paper's §2–3 chain), synchronous scheduler (one capture; the kernels use both cores). The
source is rendered once first (like a capture read from the camera) and reused; each timed run
recomputes every other node in a fresh subprocess (imports, plugin loading, numba cache loads),
so its peak RSS (``ru_maxrss``) is the pipeline's. Per node it prints the kernel time (the
stage's pure functions: grid estimation, decode, dehaze, undistortion, α search, metrics),
store read (opening and loading the input stores), store write (``write_store``: encode,
compress, checksum, rename) and other (the stage wrapper around its kernels). ``cold`` runs
start without the white image's grid in the workdir's grid database, ``warm`` ones with it
(every capture after the first of a camera setting). The ratio is to the paper's 148 s per
capture (MATLAB).

Baseline, in the same run: a plain OpenCV pipeline (``capture_reference.py``: demosaic, one
bilinear ``cv2.remap`` of the raw into 15×15 views, one bilinear distortion ``cv2.remap`` of the
13×13 inner views, ``cv2.warpAffine`` shift-sums of the three ROIs at 23 α), timed in its own
process once per round, interleaved with lfgraph's runs. Printed: lfgraph's process CPU (imports
included) ÷ the reference's, cold and warm (goals ≤ 1.3× / ≤ 1.0×), the per-node CPU, and the
source node's wall (the render, first run) ÷ the reference's wall. The first run stores every
node (the reference reads the decode's grid from it); the timed runs do not.

``--batch N`` renders N captures (seeds 0…N−1: one camera setting, hence one noise-free white
image), then runs them on a fresh ``LocalCluster`` of ``--workers`` processes: captures per minute
(sources reused), peak RSS per worker (``client.run``), and how many grids were estimated.

Figures from a shared machine are noisy: quote medians and the printed load average.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import capture_reference as reference  # noqa: E402

PAPER_SECONDS = 148.0
#: The distortion node's coefficients (pipeline below), for the reference.
REFERENCE_K = {"k1": -0.02, "k2": 0.004}
#: What pipelines/full-capture.yaml says of its decode and vignetting nodes.
IN_MEMORY = "\n    persist: false"
NODES = ("decode", "vignetting", "corrected", "search", "biqa")
#: Kernel functions per stage (module, attribute): their time is the node's "kernel" column.
KERNELS = (
    ("lfgraph_plugins.lenslet.estimate", "estimate_grid"),
    ("lfgraph_plugins.decode.pipeline", "decode_lenslet"),
    ("lfgraph_plugins.aberration.vignetting", "correct_dim_views"),
    ("lfgraph_plugins.aberration.distortion", "undistort_views"),
    ("lfgraph_plugins.alpha_search.search", "search_alpha"),
    ("lfgraph_plugins.refocus.shift_sum", "focal_stack"),
    ("lfgraph_plugins.quality.metrics", "biqa_metrics"),
)


def pipeline_text(catalog: Path, workdir: Path, sources: list[str], extra: str = "") -> str:
    """The benchmark pipeline (``extra`` is appended to the intermediate nodes, e.g. a persist option)."""
    text = textwrap.dedent(f"""\
        catalog: {catalog}
        sources: [{", ".join(sources)}]
        workdir: {workdir}
        stages:
          decode:
            plugin: lenslet-decode
            inputs: {{raw: source}}
            params: {{contact_sheet: false}}@EXTRA@
          vignetting:
            plugin: vignetting-correction
            inputs: {{lf: decode}}
            params: {{drop_border: 1, threshold: 0.97}}@EXTRA@
          corrected:
            plugin: distortion-correction
            inputs: {{lf: vignetting}}
            params: {{k1: -0.02, k2: 0.004}}
          search:
            plugin: alpha-search
            inputs: {{lf: corrected}}
          biqa:
            plugin: biqa
            inputs: {{images: search}}
        """)
    return text.replace("@EXTRA@", extra)


def catalog_text(n: int) -> str:
    lines = ["sources:"]
    for i in range(n):
        lines.append(f"  capture-{i}: {{driver: synthetic-lytro, args: {{size: full, seed: {i}, ideal_lf: false}}}}")
    return "\n".join(lines) + "\n"


def _instrument() -> dict:
    """Patch the engine and the kernels to time store reads / writes and kernels per node."""
    import importlib

    import lfgraph.run.compute as compute
    import lfgraph.run.graph as graph
    import lfgraph.run.node as node

    times: dict[str, dict[str, float]] = {}
    state = {"node": None}

    def add(col, dt, cpu=None):
        node = times.setdefault(state["node"], {})
        node[col] = node.get(col, 0.0) + dt
        if cpu is not None:
            node[col + "_cpu"] = node.get(col + "_cpu", 0.0) + cpu

    real_exec, real_load, real_write = graph.execute_node, compute.open_input, node.write_store

    def execute_node(task, *a, **k):
        state["node"] = task.node
        t, c = time.perf_counter(), time.process_time()
        res = real_exec(task, *a, **k)
        add("total", time.perf_counter() - t, time.process_time() - c)
        return res

    def load_input(*a, **k):
        t = time.perf_counter()
        ds = real_load(*a, **k)
        ds = ds.load()  # the stage reads it all anyway: time the read (checksums verified) here
        add("read", time.perf_counter() - t)
        return ds

    def write_store(*a, **k):
        t = time.perf_counter()
        out = real_write(*a, **k)
        add("write", time.perf_counter() - t)
        return out

    graph.execute_node, node.write_store, compute.open_input = execute_node, write_store, load_input
    depth = {"n": 0}
    for mod_name, attr in KERNELS:
        mod = importlib.import_module(mod_name)
        real = getattr(mod, attr)

        def wrapped(*a, _real=real, **k):
            depth["n"] += 1
            t = time.perf_counter()
            try:
                return _real(*a, **k)
            finally:
                depth["n"] -= 1
                if depth["n"] == 0:
                    add("kernel", time.perf_counter() - t)

        for m in list(sys.modules.values()):  # also names bound by `from … import` at module level
            if getattr(m, "__name__", "").startswith("lfgraph_plugins") and getattr(m, attr, None) is real:
                setattr(m, attr, wrapped)
    return times


def child(pipeline: str, out: str) -> None:
    """One timed run (in a fresh process): every node but the source recomputed."""
    import resource

    t0, c0 = time.perf_counter(), time.process_time()
    times = _instrument()
    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.run.execute import run_plan
    from lfgraph.plugins.loading import load_plugins

    plan = compile_pipeline(pipeline, load_plugins().registry)
    t_start = time.perf_counter()
    results = run_plan(plan, scheduler="synchronous", progress=False)
    wall = time.perf_counter() - t_start
    bad = [r for r in results if r.status not in ("computed", "reused")]
    if bad:
        raise SystemExit(f"pipeline failed: {bad[0].node}: {bad[0].error}")
    doc = {"times": times, "wall": wall, "wall_with_imports": time.perf_counter() - t0,
           "cpu_with_imports": time.process_time() - c0, "load": os.getloadavg()[0],
           "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
           "status": {r.node: r.status for r in results}, "alpha": _alphas(plan)}
    Path(out).write_text(json.dumps(doc))


def _alphas(plan) -> dict:
    """α per ROI (grid argmax and refined) from the search store of the (single) capture."""
    import xarray as xr

    stores = sorted(Path(plan.workdir).glob("*/search.zarr")) if hasattr(plan, "workdir") else []
    if not stores:
        return {}
    ds = xr.open_zarr(stores[0])
    return {str(r): [float(b), float(a)] for r, b, a in zip(ds["roi"].values, ds["alpha_best"].values,
                                                            ds["alpha_refined"].values)}


def _clear(workdir: Path, captures: list[str], *, grids: bool) -> None:
    for c in captures:
        for node in NODES:
            for p in (workdir / c).glob(f"{node}.*"):
                shutil.rmtree(p) if p.is_dir() else p.unlink()
    if grids:
        shutil.rmtree(workdir / ".lfgraph-cache", ignore_errors=True)


def timed_run(pipeline: Path, workdir: Path, captures: list[str], *, grids: bool) -> dict:
    _clear(workdir, captures, grids=grids)
    out = workdir.parent / "bench-run.json"
    subprocess.run([sys.executable, __file__, "--child", str(pipeline), str(out)], check=True)
    return json.loads(out.read_text())


def table(runs: list[dict], label: str) -> None:
    def med(xs):
        return statistics.median(xs) if xs else 0.0

    print(f"\n{label}: median of {len(runs)} run(s)")
    print(f"{'node':<12}{'total':>8}{'kernel':>9}{'read':>8}{'write':>8}{'other':>8}")
    for node in NODES:
        cols = {c: med([r["times"].get(node, {}).get(c, 0.0) for r in runs]) for c in ("total", "kernel", "read", "write")}
        other = cols["total"] - cols["kernel"] - cols["read"] - cols["write"]
        print(f"{node:<12}{cols['total']:8.2f}{cols['kernel']:9.2f}{cols['read']:8.2f}{cols['write']:8.2f}{other:8.2f}")
    wall = med([r["wall"] for r in runs])
    whole = med([r["wall_with_imports"] for r in runs])
    rss = max(r["rss_mb"] for r in runs)
    print(f"pipeline wall {wall:.1f} s ({whole:.1f} s with imports and plugin loading); "
          f"paper {PAPER_SECONDS:.0f} s → {PAPER_SECONDS / whole:.1f}× faster; peak RSS {rss:.0f} MB")
    cpu = [r["cpu_with_imports"] for r in runs if "cpu_with_imports" in r]
    if cpu:
        node_cpu = "; ".join(f"{n} {med([r['times'].get(n, {}).get('total_cpu', 0.0) for r in runs]):.1f}"
                             for n in NODES)
        print(f"process CPU {med(cpu):.1f} s (per node: {node_cpu}); load average during the runs "
              f"{med([r['load'] for r in runs]):.1f}")


def _peak_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def batch(root: Path, n: int, workers: int, extra: str) -> None:
    import xarray as xr
    from distributed import Client, LocalCluster

    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.run.execute import run_plan
    from lfgraph.plugins.loading import load_plugins

    cat = root / "batch-catalog.yaml"
    cat.write_text(catalog_text(n))
    work = root / "batch-work"
    captures = [f"capture-{i}" for i in range(n)]
    pipe = root / "batch.yaml"
    pipe.write_text(pipeline_text(cat, work, captures, extra))
    src = root / "batch-sources.yaml"
    src.write_text(pipeline_text(cat, work, captures).split("stages:")[0] + "stages: {}\n")
    registry = load_plugins().registry
    t = time.perf_counter()
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        run_plan(compile_pipeline(src, registry), scheduler=cluster.scheduler_address, progress=False)
    print(f"\nbatch: {n} sources rendered in {time.perf_counter() - t:.1f} s (not counted below)")
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:  # fresh workers: their peak RSS is the processing's
        t = time.perf_counter()
        results = run_plan(compile_pipeline(pipe, registry), scheduler=cluster.scheduler_address, progress=False)
        wall = time.perf_counter() - t
        rss = client.run(_peak_mb)
    bad = [r for r in results if r.status != "computed" and r.node != "source"]
    estimated = sum(_grid_estimated(r, work) for r in results if r.node == "decode")
    print(f"batch: {n} captures on {workers} workers in {wall:.1f} s → {60 * n / wall:.1f} captures/min; "
          f"peak RSS per worker {', '.join(f'{v:.0f}' for v in rss.values())} MB; "
          f"grid estimated {estimated}× for {n} decodes; failed nodes {len(bad)}")


def _grid_estimated(result, work: Path) -> bool:
    """Whether this decode estimated its grid (not read from the grid database): from its summary
    line when it was not stored (``persist: false``), else from its store."""
    import xarray as xr

    store = work / result.capture / "decode.zarr"
    if store.exists():
        return xr.open_zarr(store).attrs["decode"]["grid_source"].startswith("estimated")
    return any("grid: estimated" in line for line in result.lines)


def main() -> None:
    if len(sys.argv) == 4 and sys.argv[1] == "--child":
        child(sys.argv[2], sys.argv[3])
        return
    if len(sys.argv) > 2 and sys.argv[1] == "--table":  # tables of saved child results: --table LABEL a.json …
        table([json.loads(Path(f).read_text()) for f in sys.argv[3:]], sys.argv[2])
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--modes", default="cold,warm", help="grid-database states to time: cold, warm or both")
    ap.add_argument("--batch", type=int, default=0, help="also a batch of N captures sharing one white image")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--keep", help="work folder to keep (default a temporary one)")
    ap.add_argument("--persist-all", action="store_true",
                    help="store every node (default: decode and vignetting `persist: false`, as in "
                         "pipelines/full-capture.yaml)")
    ap.add_argument("--extra", default=None, help="text appended to the decode and vignetting nodes instead")
    args = ap.parse_args()
    extra = "" if args.persist_all else IN_MEMORY if args.extra is None else args.extra.replace("\\n", "\n")
    print("decode and vignetting " + ("stored" if not extra else f"with{extra.strip()!r}"))
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (figures under load are noisy)")
    root = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench-capture-"))
    root.mkdir(parents=True, exist_ok=True)
    try:
        cat = root / "catalog.yaml"
        cat.write_text(catalog_text(1))
        work = root / "work"
        pipe = root / "pipeline.yaml"
        pipe.write_text(pipeline_text(cat, work, ["capture-0"], extra))
        everything = root / "pipeline-stored.yaml"  # the first run stores decode: the reference reads its grid
        everything.write_text(pipeline_text(cat, work, ["capture-0"], ""))
        t = time.perf_counter()
        first = timed_run(everything, work, ["capture-0"], grids=True)  # renders the source, warms the caches
        print(f"first run (source render + every node stored, numba caches): {time.perf_counter() - t:.1f} s")
        spec = root / "reference.json"
        spec_doc = reference.spec_for(work / "capture-0", **REFERENCE_K)
        spec.write_text(json.dumps(spec_doc))
        modes = [m for m in ("cold", "warm") if m in args.modes.split(",")]
        runs = {"first": first, "source_seconds": spec_doc["source_seconds"], **{m: [] for m in modes}}
        refs = []
        for _ in range(args.runs):  # interleaved: every mode and the reference once per round
            for mode in modes:
                runs[mode].append(timed_run(pipe, work, ["capture-0"], grids=mode == "cold"))
            refs.append(reference.run_reference(spec))
        for mode, label in (("cold", "cold grid database (grid estimated in decode)"),
                            ("warm", "warm grid database (grid reused by content)")):
            if mode in modes:
                table(runs[mode], label)
        reference.compare(runs, refs, spec_doc)
        (root / "bench-results.json").write_text(json.dumps(runs))
        if args.batch:
            batch(root, args.batch, args.workers, extra)
    finally:
        if not args.keep:
            shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
