"""The ``lfgraph`` command: run, validate, plugins, catalog, inspect."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path

from lfgraph.config.errors import ConfigErrors


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lfgraph`` console script; returns the exit code.

    Exit codes: 0 success, 1 a node failed (or the scheduler did), 2 bad config or usage
    (every problem listed with ``file:line:col``) or a workdir / path lfgraph will not write
    (named), 130 interrupted.
    """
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
    except KeyboardInterrupt:
        print("interrupted; complete stores are kept, nothing half-written is marked complete.",
              file=sys.stderr)
        return 130
    except BrokenPipeError:  # `lfgraph catalog | head`: the reader left; no traceback
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


_EPILOG = """exit codes: 0 ok; 1 a node or the scheduler failed; 2 bad config or usage (every problem is
listed as file:line:col key.path: message), or a workdir / path lfgraph will not write into
(named; nothing is run); 130 interrupted.
plugins: any distribution with an entry point in the group 'lfgraph';
LFGRAPH_DISABLE_PLUGINS=name,other skips some ('*' skips all)."""


def _version() -> str:
    """The installed distribution's version (the package's own when run from a source tree)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("lfgraph")
    except PackageNotFoundError:
        from lfgraph import __version__

        return __version__


def _parser() -> argparse.ArgumentParser:
    fmt = argparse.RawDescriptionHelpFormatter
    p = argparse.ArgumentParser(
        prog="lfgraph", formatter_class=fmt, epilog=_EPILOG,
        description="Light-field batch engine: pipeline YAML + data catalog → one Dask graph over "
                    "captures × stages → zarr stores {workdir}/{capture}/{node}.zarr.")
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser(
        "run", help="run a pipeline over its captures", formatter_class=fmt, epilog=_EPILOG,
        description="Compile PIPELINE into one Dask graph over all selected captures and run it.\n"
                    "Stores whose fingerprint is unchanged are reused; a failing capture is reported\n"
                    "and the others carry on (unless --fail-fast); the exit code is 1 if any failed.\n"
                    "A progress bar is drawn on stderr when it is a terminal; a summary per capture\n"
                    "and stage (computed / reused / failed, seconds, wall time) ends the run.\n\n"
                    "examples:\n"
                    "  lfgraph run pipelines/demo.yaml\n"
                    "  lfgraph run pipelines/demo.yaml --workers 2           # a LocalCluster\n"
                    "  lfgraph run pipelines/demo.yaml --scheduler tcp://10.0.0.5:8786")
    run.add_argument("pipeline", type=Path, help="pipeline YAML file (e.g. pipelines/demo.yaml)")
    run.add_argument("--scheduler", default=None,
                     help="threads (default), processes, synchronous, distributed (LocalCluster) "
                          "or a scheduler address tcp://HOST:PORT")
    run.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                     help="number of workers; alone it starts a dask.distributed LocalCluster")
    run.add_argument("--force", action="store_true", help="recompute every node")
    run.add_argument("--fail-fast", action="store_true", help="stop at the first failing node")
    run.add_argument("--sources", default=None, metavar="A,B",
                     help="comma-separated catalog sources (overrides the pipeline's selection)")
    run.add_argument("--workdir", type=Path, default=None, help="override the pipeline's workdir")
    run.add_argument("--claim-workdir", action="store_true",
                     help="use a non-empty workdir without lfgraph's marker (e.g. one written by an older "
                          "lfgraph); lfgraph marks it and still never replaces a path it did not write")
    run.add_argument("--no-progress", action="store_true",
                     help="no progress report (default: a status line naming the running stage and capture "
                          "on a terminal, plain lines when stderr is a file or pipe)")
    run.add_argument("--dashboard", action="store_true",
                     help="print the dask dashboard address (a LocalCluster started here serves one; "
                          "alone it implies --scheduler distributed)")
    run.add_argument("--performance-report", type=Path, default=None, metavar="FILE",
                     help="write dask's HTML performance report of the run to FILE (a dask.distributed run; "
                          "alone it implies --scheduler distributed)")
    run.add_argument("-v", "--verbose", action="store_true", help="print tracebacks of failures")
    run.add_argument("--json", action="store_true",
                     help="print the summary (per node and the rows of results.csv) as JSON on stdout")
    run.set_defaults(func=_cmd_run)

    val = sub.add_parser(
        "validate", help="check a pipeline and its catalog without running", formatter_class=fmt,
        epilog=_EPILOG,
        description="Check PIPELINE and its data catalog against the plugins without running anything:\n"
                    "every problem is reported at once as file:line:col key.path: message (with a\n"
                    "did-you-mean); exit code 2 if there is any. Captures whose input files cannot be\n"
                    "read are listed as warnings (they would fail at run time).")
    val.add_argument("pipeline", type=Path, help="pipeline YAML file")
    val.set_defaults(func=_cmd_validate)

    plug = sub.add_parser(
        "plugins", help="list plugins, their stages and readers, and load errors", formatter_class=fmt,
        epilog=_EPILOG,
        description="List the plugins discovered through the entry-point group 'lfgraph': version,\n"
                    "status (loaded / disabled / failed, with the error), and the stages and readers\n"
                    "each registered, with their inputs and file patterns.")
    plug.add_argument("--params", action="store_true",
                      help="also list each stage's and reader's parameters (type, default, description)")
    plug.set_defaults(func=_cmd_plugins)

    cat = sub.add_parser(
        "catalog", help="list (and check) the sources of a data catalog", formatter_class=fmt,
        epilog=_EPILOG,
        description="List the sources of CATALOG: driver, description, templated args and metadata\n"
                    "keys. Each source's driver and args are checked against the plugins; problems\n"
                    "are reported as file:line:col and give exit code 2.")
    cat.add_argument("catalog", type=Path, nargs="?", default=Path("data-catalog.yaml"),
                     help="data catalog YAML (default: data-catalog.yaml)")
    cat.set_defaults(func=_cmd_catalog)

    ins = sub.add_parser(
        "inspect", help="show a store's dims, shapes, chunks, attrs and provenance", formatter_class=fmt,
        epilog=_EPILOG,
        description="Describe an lfgraph zarr store: whether it is complete, its dims, each variable's\n"
                    "dims, dtype, shape and chunks, and its attrs including the provenance\n"
                    "(lfgraph:stage, params, fingerprint, inputs). The metadata is checked first:\n"
                    "a store asking for a data type or codec outside lfgraph's allow-list (object\n"
                    "dtypes, pickle, zarr v2) is refused, naming the array and codec; exit code 1.")
    ins.add_argument("store", type=Path, help="a store folder, e.g. work/demo/<capture>/<node>.zarr")
    ins.add_argument("--verify", action="store_true",
                     help="also check the manifest and every chunk's crc32c checksum; exit code 1 "
                          "naming the first corrupt chunk or file")
    ins.add_argument("--check", action="store_true",
                     help="for a light-field store: measure the parallax along u and v and check that "
                          "u moves the image in y and v in x (exit code 1 when the views look swapped)")
    ins.set_defaults(func=_cmd_inspect)

    from lfgraph.decode_command import add_parser as add_decode_parser

    add_decode_parser(sub, formatter_class=fmt, epilog=_EPILOG)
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
    from lfgraph.groups import describe_groups

    plan = compile_pipeline(args.pipeline, _load_registry().registry)
    for (capture, node), task in plan.tasks.items():
        if task.error:
            from lfgraph.summary import one_line  # the engine (zarr, dask) loads only when needed

            print(f"warning: {capture}/{node} will fail: {one_line(task.error)}", file=sys.stderr)
    print(f"{args.pipeline}: ok — {len(plan.captures)} capture(s) × {len(plan.node_order)} node(s) "
          f"= {len(plan.tasks)} tasks; workdir {plan.workdir}")
    for line in describe_groups(plan.groups):
        print(f"  {line}")
    return 0


def _cmd_run(args) -> int:
    from lfgraph.compile import compile_pipeline
    from lfgraph.execute import check_scheduler, run_plan
    from lfgraph.outcomes import FAILED, INTERRUPTED, NodeFailed, was_interrupted
    from lfgraph.summary import format_summary, one_line

    wants_cluster = args.workers or args.dashboard or args.performance_report
    scheduler = args.scheduler or ("distributed" if wants_cluster else "threads")
    try:
        check_scheduler(scheduler)
    except ValueError as exc:
        print(f"error: --scheduler: {exc}", file=sys.stderr)
        return 2
    local = scheduler in ("threads", "processes", "synchronous")
    for flag, value in (("--dashboard", args.dashboard), ("--performance-report", args.performance_report)):
        if value and local:
            print(f"error: {flag} needs a dask.distributed run, not --scheduler {scheduler} "
                  f"(use --workers N, --scheduler distributed or a scheduler address)", file=sys.stderr)
            return 2
    report_file = args.performance_report
    if report_file is not None:
        report_file = report_file.resolve()
        if not report_file.parent.is_dir():
            print(f"error: --performance-report: {report_file.parent}: no such folder", file=sys.stderr)
            return 2

    def on_client(client):
        if args.dashboard:
            link = client.dashboard_link
            print(f"dashboard: {link}" if link else "dashboard: the scheduler serves none (bokeh missing there?)",
                  file=sys.stderr, flush=True)
    sources = None
    if args.sources is not None:
        sources = [s.strip() for s in args.sources.split(",") if s.strip()]
    plan = compile_pipeline(args.pipeline, _load_registry().registry, sources=sources, workdir=args.workdir)
    start = time.perf_counter()
    from lfgraph.integrity import StoreError

    try:
        results = run_plan(plan, scheduler=scheduler, workers=args.workers, force=args.force,
                           fail_fast=args.fail_fast, progress=False if args.no_progress else None,
                           dashboard=args.dashboard, performance_report=report_file, on_client=on_client,
                           claim_workdir=args.claim_workdir)
    except StoreError as exc:  # workdir refused or a path lfgraph did not write: nothing was run
        print(f"error: {exc}\nnothing was run.", file=sys.stderr)
        return 2
    except NodeFailed as exc:
        print(f"error: {one_line(str(exc))}", file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ConfigErrors):
        raise
    except Exception as exc:  # noqa: BLE001 - the scheduler itself failed (unreachable, broken pool)
        print(f"error: the {scheduler} scheduler failed: {type(exc).__name__}: {one_line(str(exc))}",
              file=sys.stderr)
        return 1
    wall = time.perf_counter() - start
    for r in results:
        if r.detail.startswith("recomputed:"):
            print(f"warning: {r.capture}/{r.node} {one_line(r.detail)}", file=sys.stderr)
    if args.verbose:
        for r in results:
            if r.status == FAILED:
                print(f"--- {r.capture}/{r.node}\n{r.detail or r.error}", file=sys.stderr)
    csv_path, rows = _write_results(plan, results)
    if args.json:
        from lfgraph.results import summary_dict

        print(json.dumps(summary_dict(plan, results, wall=wall, rows=rows, csv_path=csv_path), indent=1))
    else:
        _print_results(plan, results)
        print(format_summary(results, wall=wall))
        print(f"outputs: {plan.workdir}/<capture>/<node>.zarr (open with xarray.open_zarr); "
              f"files in <node>.files/" + (f"; per capture × ROI: {csv_path}" if csv_path else ""))
    if report_file is not None:
        print(f"performance report: {report_file}", file=sys.stderr)
    if was_interrupted(results):
        n = sum(r.error == INTERRUPTED for r in results)
        print(f"interrupted: {n} node(s) did not start; the ones that had started finished and were "
              "stored; rerun to do the rest.", file=sys.stderr)
        return 130
    return 1 if any(r.status == FAILED for r in results) else 0


def _write_results(plan, results):
    """``{workdir}/results.csv`` (one row per capture × ROI); ``(None, rows)`` if it cannot be written."""
    from lfgraph.integrity import StoreError
    from lfgraph.results import gather_rows, write_results_csv

    rows = gather_rows(plan, results)
    try:
        return write_results_csv(plan.workdir, rows), rows
    except StoreError as exc:  # a results.csv lfgraph did not write
        print(f"error: {exc}", file=sys.stderr)
        return None, rows
    except OSError as exc:
        print(f"error: cannot write {plan.workdir / 'results.csv'}: {exc}", file=sys.stderr)
        return None, rows


#: Most stage result lines printed (the α per object …); the stores hold everything.
MAX_RESULT_LINES = 60


def _print_results(plan, results) -> None:
    """The stages' own result lines, before the summary (which stays on the last screen)."""
    from lfgraph.outcomes import COMPUTED, REUSED
    from lfgraph.store import open_store

    ok = {(r.capture, r.node): r for r in results if r.status in (COMPUTED, REUSED)}
    lines = []
    rows = list(dict.fromkeys(c for c, _ in plan.tasks))  # captures, then the groups
    for capture in rows:
        for node in plan.node_order:
            task = plan.tasks.get((capture, node))
            if task is None or (capture, node) not in ok:
                continue
            if not task.persist:  # no store: its lines came with the result
                lines += [f"{capture}/{node}: {t}" for t in ok[(capture, node)].lines]
                continue
            try:
                text = task.stage.summarize(open_store(task.store), task.context)
            except Exception as exc:  # noqa: BLE001 - a summary must never break the run's exit
                text = [f"(summary failed: {exc})"]
            lines += [f"{capture}/{node}: {t}" for t in text]
    if len(lines) > MAX_RESULT_LINES:
        extra = len(lines) - MAX_RESULT_LINES
        lines = lines[:MAX_RESULT_LINES] + [f"… and {extra} more result lines (lfgraph inspect a store)"]
    if lines:
        print("\n".join(["results:"] + lines + [""]))


def _cmd_plugins(args) -> int:
    plugins = _load_registry()
    reg = plugins.registry
    for info in plugins.infos:
        print(f"{info.name} ({info.value}) [{info.distribution} {info.version}]: {info.status}"
              + (f" — {info.error}" if info.error else ""))
        for kind in ("reader", "stage", "recipe"):
            for key, known in sorted(reg.providers.items()):
                for dist, plugin, cls in known:
                    if not key.startswith(kind + ":") or (plugin, dist) != (info.name, info.distribution):
                        continue
                    sid = cls.id if len(known) == 1 else f"{dist}:{cls.id} (AMBIGUOUS id {cls.id!r})"
                    extra = f" patterns {list(cls.patterns)}" if getattr(cls, "patterns", ()) else ""
                    ins = f" inputs {list(cls.inputs)}" if getattr(cls, "inputs", ()) else ""
                    print(f"    {kind} {sid} v{cls.version}{ins}{extra}: {cls.description}")
                    if getattr(args, "params", False) and hasattr(cls, "Params"):
                        for line in _param_lines(cls.Params):
                            print(f"        {line}")
    for problem in reg.errors:
        print(f"registration error: {problem}")
    return 0


def _type_name(tp) -> str:
    """A readable name for a type annotation: ``float | None``, ``'cubic' | 'linear'``, ``list[int]``."""
    import types
    import typing

    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Annotated:
        return _type_name(args[0])
    if origin in (typing.Union, types.UnionType):
        return " | ".join(_type_name(a) for a in args)
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin is not None:
        inner = ", ".join("..." if a is Ellipsis else _type_name(a) for a in args)
        return f"{getattr(origin, '__name__', str(origin))}[{inner}]" if inner else getattr(origin, "__name__", str(origin))
    if tp is type(None):
        return "None"
    return getattr(tp, "__name__", str(tp))


def _param_lines(model) -> list[str]:
    """``name: type = default — description`` for each field of a Params model."""
    lines = []
    for name, field in model.model_fields.items():
        kind = _type_name(field.annotation)
        default = "required" if field.is_required() else f"= {field.get_default(call_default_factory=True)!r}"
        text = f"{name}: {kind} {default}"
        if field.description:
            text += f" — {field.description}"
        lines.append(text if len(text) <= 160 else text[:157] + "...")
    return lines


def _cmd_catalog(args) -> int:
    from lfgraph.compile import check_readers, load_catalog
    from lfgraph.config.models import template_catalog_dir

    errors: list = []
    catalog_file = args.catalog.resolve()
    cat_doc, catalog = load_catalog(catalog_file, errors)
    if catalog is not None:
        check_readers(list(catalog.sources), catalog, cat_doc, _load_registry().registry,
                      catalog_file.parent, errors)
    if errors:
        raise ConfigErrors(errors)
    for name, src in catalog.sources.items():
        print(f"{name}: driver {src.driver} — {src.description}")
        print(f"    args: {json.dumps(template_catalog_dir(src.args, catalog_file.parent), default=str)}")
        if src.metadata:
            print(f"    metadata: {', '.join(sorted(map(str, src.metadata)))}")
    return 0


def _cmd_inspect(args) -> int:
    """A store's description, read under its read lock (a concurrent run cannot replace it meanwhile)."""
    import contextlib

    from lfgraph.locks import lock_path, reading

    lock = reading([args.store]) if args.store.parent.is_dir() and os.access(args.store.parent, os.W_OK) \
        and not lock_path(args.store).is_symlink() else contextlib.nullcontext()
    with lock:
        return _inspect(args)


def _inspect(args) -> int:
    from lfgraph.integrity import StoreError, UnsafeStore, check_metadata, check_store, verify_chunks
    from lfgraph.store import read_attrs

    import xarray as xr

    try:  # before anything is decoded: only allow-listed data types and codecs
        arrays = check_metadata(args.store)
    except UnsafeStore as exc:
        print(f"error: refused: {exc}", file=sys.stderr)
        return 1
    except StoreError as exc:
        print(f"error: {args.store}: not a zarr store ({exc.reason})", file=sys.stderr)
        return 1
    attrs = read_attrs(args.store) or {}
    try:
        marker = check_store(args.store)
        state = "complete" if attrs.get("lfgraph:complete") else "INCOMPLETE (not marked complete)"
    except StoreError as exc:
        marker, state = None, f"INCOMPLETE ({exc.reason})"
    if args.verify:
        if marker is None:
            print(f"error: verification failed: {args.store}: {state}", file=sys.stderr)
            return 1
        try:
            count = verify_chunks(args.store, arrays, marker["files"])
        except StoreError as exc:
            print(f"error: verification failed: {exc}", file=sys.stderr)
            return 1
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ds = xr.open_zarr(str(args.store), zarr_format=3)
    except Exception as exc:  # noqa: BLE001 - a damaged store is reported, not a traceback
        print(f"error: {args.store}: cannot open as a dataset: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    print(f"{args.store}: {state}")
    if args.verify:
        print(f"verified: {len(marker['files'])} files as listed, {count} chunks of {len(arrays)} arrays "
              "with matching crc32c checksums")
    print("dims: " + ", ".join(f"{d}={n}" for d, n in ds.sizes.items()))
    for name, var in ds.variables.items():
        chunks = var.encoding.get("chunks") or var.encoding.get("preferred_chunks")
        print(f"  {name}{tuple(var.dims)} {var.dtype} shape {tuple(var.shape)} chunks {chunks}")
    for key, value in attrs.items():
        text = json.dumps(value, default=str) if not isinstance(value, str) else value
        print(f"  @{key}: {text if len(text) < 400 else text[:400] + ' …'}")
    if getattr(args, "check", False):
        return _check_views(ds, args.store)
    return 0


def _check_views(ds, store) -> int:
    """``inspect --check``: the view orientation of a light-field store (lfgraph.orientation)."""
    from lfgraph.orientation import check_orientation

    try:
        found = check_orientation(ds)
    except ValueError as exc:
        print(f"error: {store}: cannot check the view orientation: {exc}", file=sys.stderr)
        return 1
    print(f"orientation: {found.describe()}")
    if found.verdict == "swapped":
        print(f"warning: {store}: the views look transposed; for a view-folder source set `transpose: true` "
              "in its catalog args (or swap {row} and {col} in its pattern)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
