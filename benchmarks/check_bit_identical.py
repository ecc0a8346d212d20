"""Are the stores of a git revision and of the working tree bit-identical?

Runs the given pipelines (default: demo, full-capture and vr-scene, at the size they ship) twice,
each into a fresh temporary workdir — once with the code of ``--base`` (checked out with
``git worktree add --detach`` into a temporary folder) and once with this working tree — by
``python -m lfgraph run PIPELINE --workdir DIR`` with ``PYTHONPATH`` set to that side's
``lfgraph`` and ``plugins``. Then every zarr store of the two workdirs is compared array by array:
the same stores, the same arrays, and for each the same dtype, shape and bytes (NaNs included,
bit for bit). ``results.csv`` is compared byte for byte too. Exit status 0 when everything is
identical, 1 when anything differs (each difference is printed), 2 when a run failed.

    python benchmarks/check_bit_identical.py --base main
    python benchmarks/check_bit_identical.py --base 22270fb --pipelines pipelines/demo.yaml
    python benchmarks/check_bit_identical.py --base COMMIT~1 --head COMMIT   # one commit's effect

Run it niced on a shared machine; the three pipelines take minutes per side.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import zarr

REPO = Path(__file__).resolve().parents[1]
DEFAULT_PIPELINES = ("pipelines/demo.yaml", "pipelines/full-capture.yaml", "pipelines/vr-scene.yaml")


def run_side(root: Path, pipeline: str, workdir: Path) -> float:
    """Run ``pipeline`` with the code under ``root`` into ``workdir``; return the wall seconds."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), str(root / "plugins")])}
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "lfgraph", "run", str(root / pipeline), "--workdir", str(workdir),
                           "--no-progress"], cwd=root, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{root} {pipeline}: exit {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return time.perf_counter() - start


def arrays_of(store: Path) -> dict[str, zarr.Array]:
    """Every array of a zarr store by its path in the hierarchy."""
    group = zarr.open_group(str(store), mode="r")
    return {path: array for path, array in group.arrays()} | {
        f"{name}/{path}": array for name, sub in group.groups() for path, array in arrays_of(store / name).items()}


def same_values(a: np.ndarray, b: np.ndarray) -> bool:
    """Bit for bit (a NaN equals the same NaN); object arrays (strings) element by element."""
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if a.dtype.kind == "O":
        return a.tolist() == b.tolist()
    return np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes()


def compare_workdirs(base: Path, work: Path) -> tuple[list[str], int, int]:
    """Differences between the two workdirs' stores; also the stores and arrays compared."""
    problems: list[str] = []
    stores_a = {p.relative_to(base) for p in base.rglob("*.zarr") if p.is_dir()}
    stores_b = {p.relative_to(work) for p in work.rglob("*.zarr") if p.is_dir()}
    for missing in sorted(stores_a ^ stores_b):
        problems.append(f"store {missing} only in {'base' if missing in stores_a else 'working tree'}")
    n_arrays = 0
    for rel in sorted(stores_a & stores_b):
        a, b = arrays_of(base / rel), arrays_of(work / rel)
        for name in sorted(set(a) ^ set(b)):
            problems.append(f"{rel}: array {name} only in {'base' if name in a else 'working tree'}")
        for name in sorted(set(a) & set(b)):
            n_arrays += 1
            if not same_values(a[name][...], b[name][...]):
                problems.append(f"{rel}: array {name} differs ({a[name].dtype} {a[name].shape} vs "
                                f"{b[name].dtype} {b[name].shape})")
    csv_a, csv_b = base / "results.csv", work / "results.csv"
    if csv_a.is_file() != csv_b.is_file() or (csv_a.is_file() and csv_a.read_bytes() != csv_b.read_bytes()):
        problems.append("results.csv differs")
    return problems, len(stores_a & stores_b), n_arrays


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="main", help="git revision to compare against (default main)")
    parser.add_argument("--head", default=None, help="git revision to compare (default: this working tree)")
    parser.add_argument("--pipelines", nargs="+", default=list(DEFAULT_PIPELINES), help="pipeline files, relative to the repository")
    parser.add_argument("--keep", action="store_true", help="keep the temporary folder (printed)")
    args = parser.parse_args(argv)
    revision = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", args.base], check=True,
                              capture_output=True, text=True).stdout.strip()
    tmp = Path(tempfile.mkdtemp(prefix="lfgraph-bit-identical-"))
    checkout, head = tmp / "base", REPO
    checkouts = [(checkout, revision)]
    if args.head is not None:
        head = tmp / "head"
        checkouts.append((head, subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", args.head], check=True,
                                               capture_output=True, text=True).stdout.strip()))
    for folder, rev in checkouts:
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "--quiet", str(folder), rev], check=True)
    status = 0
    try:
        against = f"{args.head} ({checkouts[1][1]})" if args.head is not None else f"working tree {REPO}"
        print(f"base {args.base} ({revision}) vs {against}; load {os.getloadavg()[0]:.1f}")
        for pipeline in args.pipelines:
            name = Path(pipeline).stem
            try:
                t_base = run_side(checkout, pipeline, tmp / "runs-base" / name)
                t_work = run_side(head, pipeline, tmp / "runs-work" / name)
            except RuntimeError as exc:
                print(f"{pipeline}: RUN FAILED\n{exc}")
                status = 2
                continue
            problems, n_stores, n_arrays = compare_workdirs(tmp / "runs-base" / name, tmp / "runs-work" / name)
            verdict = "bit-identical" if not problems else f"{len(problems)} difference(s)"
            print(f"{pipeline}: {n_stores} stores, {n_arrays} arrays: {verdict} "
                  f"(base {t_base:.0f} s, other side {t_work:.0f} s)")
            for line in problems:
                print(f"  {line}")
            status = max(status, 1 if problems else 0)
    finally:
        for folder, _ in checkouts:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(folder)], check=False)
        if args.keep:
            print(f"kept {tmp}")
        else:
            import shutil

            shutil.rmtree(tmp, ignore_errors=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
