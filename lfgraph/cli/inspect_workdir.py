"""``lfgraph inspect WORKDIR [--pipeline P.yaml]`` and ``lfgraph inspect STORE --png OUT.png``:
the command side (argument checks, output); the scan is :mod:`lfgraph.run.workdir_scan`, the
thumbnail the plugins' :func:`lfgraph.hookspecs.lfgraph_store_thumbnail`."""

from __future__ import annotations

import sys
from pathlib import Path

from lfgraph.hookspecs import CommandContext
from lfgraph.store.integrity import read_marker


def is_workdir(path: Path) -> bool:
    """True for a folder that is no zarr store (neither zarr metadata nor a store marker)."""
    path = Path(path)
    if not path.is_dir() or (path / "zarr.json").exists() or path.suffix == ".zarr":
        return False
    marker = read_marker(path)
    return marker is None or marker.get("kind") != "store"


def inspect_workdir(args, context: CommandContext) -> int:
    """Print the workdir's table; exit 1 for a folder lfgraph did not write, 2 for bad usage."""
    from lfgraph.run import workdir_scan as scan
    from lfgraph.store.integrity import StoreError

    if args.png is not None or args.verify or args.check:
        flag = "--png" if args.png is not None else "--verify" if args.verify else "--check"
        print(f"error: {flag} applies to one store, not to the workdir {args.store}", file=sys.stderr)
        return 2
    try:
        scan.check_workdir(args.store)
        if args.pipeline is None:
            states = scan.scan_stores(args.store)
        else:
            from lfgraph.plan.compile import compile_pipeline

            plan = compile_pipeline(args.pipeline, context.plugins().registry, workdir=args.store)
            states = scan.scan_plan(plan)
    except StoreError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(f"{args.store}: " + (f"against {args.pipeline}" if args.pipeline else "without a pipeline"))
    for line in scan.format_table(states):
        print(line)
    if args.pipeline is None:
        print(f"note: {scan.NEEDS_PIPELINE}")
    return 0


def write_thumbnail(store: Path, out: Path, context: CommandContext) -> int:
    """Open the store, ask the plugins for its thumbnail (first answer wins), write it as PNG."""
    import numpy as np
    from PIL import Image

    from lfgraph.store.integrity import StoreError
    from lfgraph.store.stores import open_store

    try:
        ds = open_store(store)
    except StoreError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    try:
        image = context.plugins().manager.hook.lfgraph_store_thumbnail(dataset=ds, store=store)
    except ValueError as exc:
        print(f"error: {store}: cannot draw a thumbnail: {exc}", file=sys.stderr)
        return 1
    if image is None:
        print(f"error: {store}: no installed plugin draws a thumbnail of this store (variables "
              f"{sorted(map(str, ds.data_vars))}; lfgraph plugins lists them)", file=sys.stderr)
        return 1
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        print(f"error: {store}: a plugin's thumbnail is {image.dtype} {image.shape}, not uint8 (y, x, 3)",
              file=sys.stderr)
        return 1
    try:
        Image.fromarray(image).save(out, format="PNG")
    except (OSError, ValueError) as exc:
        print(f"error: --png {out}: cannot write: {exc}", file=sys.stderr)
        return 1
    print(f"{out}: {image.shape[1]}×{image.shape[0]} thumbnail of {store}")
    return 0

