"""The ``lfgraph`` command: run, validate, plugins, catalog, inspect."""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

from lfgraph.config.errors import ConfigErrors


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lfgraph`` console script; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return args.func(args)
    except ConfigErrors as exc:
        for err in exc.errors:
            print(f"error: {err}", file=sys.stderr)
        print(f"{len(exc.errors)} error(s); nothing was run.", file=sys.stderr)
        return 2


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lfgraph", description="Light-field batch engine.")
    sub = p.add_subparsers(dest="command")

    run = sub.add_parser("run", help="run a pipeline over its captures",
                         description="Compile PIPELINE into one Dask graph over all selected captures and run it.")
    run.add_argument("pipeline", type=Path, help="pipeline YAML file (e.g. pipelines/demo.yaml)")
    run.add_argument("--scheduler", default=None,
                     help="threads (default), processes, synchronous, distributed (LocalCluster) "
                          "or a scheduler address tcp://HOST:PORT")
    run.add_argument("--workers", type=int, default=None,
                     help="number of workers; alone it starts a dask.distributed LocalCluster")
    run.add_argument("--force", action="store_true", help="recompute every node")
    run.add_argument("--fail-fast", action="store_true", help="stop at the first failing node")
    run.add_argument("--sources", default=None, help="comma-separated catalog sources (overrides the pipeline)")
    run.add_argument("--workdir", type=Path, default=None, help="override the pipeline's workdir")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("-v", "--verbose", action="store_true", help="print tracebacks of failures")
    run.set_defaults(func=_cmd_run)

    val = sub.add_parser("validate", help="check a pipeline and its catalog without running",
                         description="Report every problem of PIPELINE with file:line:col.")
    val.add_argument("pipeline", type=Path)
    val.set_defaults(func=_cmd_validate)

    plug = sub.add_parser("plugins", help="list plugins, their stages and readers, and load errors",
                          description="List discovered plugins (entry-point group 'lfgraph').")
    plug.set_defaults(func=_cmd_plugins)

    cat = sub.add_parser("catalog", help="list the sources of a data catalog",
                         description="List the sources of CATALOG (default data-catalog.yaml).")
    cat.add_argument("catalog", type=Path, nargs="?", default=Path("data-catalog.yaml"))
    cat.set_defaults(func=_cmd_catalog)

    ins = sub.add_parser("inspect", help="show a store's dims, shapes, chunks, attrs and provenance",
                         description="Describe an lfgraph zarr store.")
    ins.add_argument("store", type=Path)
    ins.set_defaults(func=_cmd_inspect)
    return p


def _load_registry():
    from lfgraph.plugins import load_plugins

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plugins = load_plugins()
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    return plugins


def _cmd_validate(args) -> int:
    from lfgraph.compile import compile_pipeline

    plan = compile_pipeline(args.pipeline, _load_registry().registry)
    print(f"{args.pipeline}: ok — {len(plan.captures)} capture(s) × {len(plan.node_order)} node(s) "
          f"= {len(plan.tasks)} tasks; workdir {plan.workdir}")
    return 0


def _cmd_run(args) -> int:
    from lfgraph.compile import compile_pipeline
    from lfgraph.execute import FAILED, NodeFailed, run_plan
    from lfgraph.summary import format_summary

    sources = args.sources.split(",") if args.sources else None
    plan = compile_pipeline(args.pipeline, _load_registry().registry, sources=sources, workdir=args.workdir)
    scheduler = args.scheduler or ("distributed" if args.workers else "threads")
    start = time.perf_counter()
    try:
        results = run_plan(plan, scheduler=scheduler, workers=args.workers, force=args.force,
                           fail_fast=args.fail_fast, progress=False if args.no_progress else None)
    except NodeFailed as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(format_summary(results, wall=time.perf_counter() - start))
    if args.verbose:
        for r in results:
            if r.status == FAILED:
                print(r.detail, file=sys.stderr)
    _print_results(plan, results)
    return 1 if any(r.status == FAILED for r in results) else 0


def _print_results(plan, results) -> None:
    from lfgraph.execute import COMPUTED, REUSED
    from lfgraph.store import open_store

    ok = {(r.capture, r.node) for r in results if r.status in (COMPUTED, REUSED)}
    lines = []
    for capture in plan.captures:
        for node in plan.node_order:
            task = plan.tasks[(capture, node)]
            if (capture, node) not in ok:
                continue
            try:
                text = task.stage.summarize(open_store(task.store), task.context)
            except Exception as exc:  # noqa: BLE001 - a summary must never break the run's exit
                text = [f"(summary failed: {exc})"]
            lines += [f"{capture}/{node}: {t}" for t in text]
    if lines:
        print("\n".join(["", "results:"] + lines))
    print(f"\noutputs: {plan.workdir}/<capture>/<node>.zarr (open with xarray.open_zarr); "
          f"files in <node>.files/")


def _cmd_plugins(args) -> int:
    plugins = _load_registry()
    reg = plugins.registry
    for info in plugins.infos:
        print(f"{info.name} ({info.value}) [{info.distribution} {info.version}]: {info.status}"
              + (f" — {info.error}" if info.error else ""))
        for kind, table in (("reader", reg.readers), ("stage", reg.stages)):
            for sid, cls in sorted(table.items()):
                if reg.owner.get(f"{kind}:{sid}") == info.name:
                    extra = f" patterns {list(cls.patterns)}" if getattr(cls, "patterns", ()) else ""
                    ins = f" inputs {list(cls.inputs)}" if cls.inputs else ""
                    print(f"    {kind} {sid} v{cls.version}{ins}{extra}: {cls.description}")
    for problem in reg.errors:
        print(f"registration error: {problem}")
    return 0


def _cmd_catalog(args) -> int:
    from lfgraph.compile import display_path
    from lfgraph.config.errors import ConfigErrors as _CE
    from lfgraph.config.models import CatalogSpec, template_catalog_dir, validate_model
    from lfgraph.config.yamlpos import load_yaml

    doc = load_yaml(args.catalog, display=display_path(args.catalog))
    errors = []
    catalog = validate_model(CatalogSpec, doc.data, doc, (), errors)
    if catalog is None:
        raise _CE(errors)
    base = args.catalog.resolve().parent
    for name, src in catalog.sources.items():
        print(f"{name}: driver {src.driver} — {src.description}")
        print(f"    args: {json.dumps(template_catalog_dir(src.args, base))}")
        if src.metadata:
            print(f"    metadata: {', '.join(sorted(src.metadata))}")
    return 0


def _cmd_inspect(args) -> int:
    from lfgraph.store import read_attrs

    import xarray as xr

    attrs = read_attrs(args.store)
    if attrs is None:
        print(f"error: {args.store}: not a zarr store", file=sys.stderr)
        return 1
    ds = xr.open_zarr(str(args.store))
    print(f"{args.store}: {'complete' if attrs.get('lfgraph:complete') else 'INCOMPLETE'}")
    print("dims: " + ", ".join(f"{d}={n}" for d, n in ds.sizes.items()))
    for name, var in ds.variables.items():
        chunks = var.encoding.get("chunks") or var.encoding.get("preferred_chunks")
        print(f"  {name}{tuple(var.dims)} {var.dtype} shape {tuple(var.shape)} chunks {chunks}")
    for key, value in attrs.items():
        text = json.dumps(value) if not isinstance(value, str) else value
        print(f"  @{key}: {text if len(text) < 400 else text[:400] + ' …'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
