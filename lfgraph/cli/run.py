"""``lfgraph run`` and ``lfgraph validate``: a pipeline over its captures, or only its check."""

from __future__ import annotations

import argparse
import json
import sys
import time
from functools import partial
from pathlib import Path

from lfgraph.config.errors import ConfigErrors
from lfgraph.hookspecs import CommandContext

#: Most stage result lines printed (the α per object …); the stores hold everything.
MAX_RESULT_LINES = 60


def positive_int(text: str) -> int:
    """``argparse`` type: a whole number ≥ 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def add_parsers(sub, context: CommandContext) -> None:
    """Add ``run`` and ``validate`` to the ``lfgraph`` subparsers."""
    run = context.add_parser(
        sub, "run", help="run a pipeline over its captures",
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
    run.add_argument("--workers", type=positive_int, default=None, metavar="N",
                     help="number of workers; alone it starts a dask.distributed LocalCluster")
    run.add_argument("--max-in-flight", type=positive_int, default=None, metavar="N",
                     help="run the batch in waves, at most N captures at a time (default: on dask.distributed "
                          "twice the cluster's worker threads; on a local scheduler the whole batch as one graph)")
    context.add_switches(run, {"--force": "recompute every node", "--fail-fast": "stop at the first failing node"})
    run.add_argument("--captures", default=None, metavar="A,B",
                     help="comma-separated captures of the catalog (overrides the pipeline's selection)")
    run.add_argument("--sources", default=None, help=argparse.SUPPRESS)  # the old name of --captures
    run.add_argument("--workdir", default=None,
                     help="override the pipeline's workdir: a folder, a file:// URL or object storage "
                          "(s3://bucket/prefix, memory://…; endpoint and keys from the AWS_* environment)")
    context.add_switches(run, {
        "--claim-workdir": "use a non-empty workdir without lfgraph's marker (e.g. one written by an older "
                           "lfgraph); lfgraph marks it and still never replaces a path it did not write",
        "--no-progress": "no progress report (default: a status line naming the running stage and capture "
                         "on a terminal, plain lines when stderr is a file or pipe)",
        "--dashboard": "print the dask dashboard address (a LocalCluster started here serves one; alone it "
                       "implies --scheduler distributed)"})
    run.add_argument("--performance-report", type=Path, default=None, metavar="FILE",
                     help="write dask's HTML performance report of the run to FILE (a dask.distributed run; "
                          "alone it implies --scheduler distributed)")
    context.add_switches(run, {
        "--profile": "per node, its wall time split into kernel / read / write / other: a table after the "
                     "summary, {workdir}/profile.csv and 'profile' in --json",
        "-v --verbose": "print tracebacks of failures",
        "--json": "print the summary (per node and the rows of results.csv) as JSON on stdout"})
    run.set_defaults(func=partial(_cmd_run, context=context))

    val = context.add_parser(
        sub, "validate", help="check a pipeline and its catalog without running",
        description="Check PIPELINE and its data catalog against the plugins without running anything:\n"
                    "every problem is reported at once as file:line:col key.path: message (with a\n"
                    "did-you-mean); exit code 2 if there is any. Captures whose input files cannot be\n"
                    "read are listed as warnings (they would fail at run time).")
    val.add_argument("pipeline", type=Path, help="pipeline YAML file")
    val.set_defaults(func=partial(_cmd_validate, context=context))


def _cmd_validate(args, *, context: CommandContext) -> int:
    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.plan.groups import describe_groups

    plan = compile_pipeline(args.pipeline, context.plugins().registry)
    for (capture, node), task in plan.tasks.items():
        if task.error:
            from lfgraph.run.summary import one_line  # the engine (zarr, dask) loads only when needed

            print(f"warning: {capture}/{node} will fail: {one_line(task.error)}", file=sys.stderr)
    print(f"{args.pipeline}: ok — {len(plan.captures)} capture(s) × {len(plan.node_order)} node(s) "
          f"= {len(plan.tasks)} tasks; workdir {plan.workdir}")
    for line in describe_groups(plan.groups):
        print(f"  {line}")
    return 0


def _scheduler_of(args) -> tuple[str, Path | None]:
    """The scheduler and the performance-report file asked for; ``ValueError`` naming the flag."""
    from lfgraph.run.schedulers import check_scheduler

    wants_cluster = args.workers or args.dashboard or args.performance_report
    scheduler = args.scheduler or ("distributed" if wants_cluster else "threads")
    try:
        check_scheduler(scheduler)
    except ValueError as exc:
        raise ValueError(f"--scheduler: {exc}") from None
    local = scheduler in ("threads", "processes", "synchronous")
    for flag, value in (("--dashboard", args.dashboard), ("--performance-report", args.performance_report)):
        if value and local:
            raise ValueError(f"{flag} needs a dask.distributed run, not --scheduler {scheduler} "
                             f"(use --workers N, --scheduler distributed or a scheduler address)")
    report_file = args.performance_report
    if report_file is not None:
        report_file = report_file.resolve()
        if not report_file.parent.is_dir():
            raise ValueError(f"--performance-report: {report_file.parent}: no such folder")
    return scheduler, report_file


def _captures_of(args) -> list[str] | None:
    """``--captures A,B`` as a list (``--sources``, its old name, warns); ``ValueError`` when both are given."""
    text = args.captures
    if args.sources is not None:
        if text is not None:
            raise ValueError("--sources is the old name of --captures: give only --captures")
        print("warning: --sources is the old name of --captures; it is read until the next release",
              file=sys.stderr)
        text = args.sources
    return None if text is None else [s.strip() for s in text.split(",") if s.strip()]


def _cmd_run(args, *, context: CommandContext) -> int:
    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.run.execute import run_plan
    from lfgraph.run.outcomes import NodeFailed
    from lfgraph.run.results import ResultsStream
    from lfgraph.run.schedulers import ClusterOptions
    from lfgraph.store.integrity import StoreError
    from lfgraph.run.summary import one_line

    try:
        scheduler, report_file = _scheduler_of(args)
        captures = _captures_of(args)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2

    def on_client(client):
        if args.dashboard:
            link = client.dashboard_link
            print(f"dashboard: {link}" if link else "dashboard: the scheduler serves none (bokeh missing there?)",
                  file=sys.stderr, flush=True)
    try:
        plan = compile_pipeline(args.pipeline, context.plugins().registry, captures=captures, workdir=args.workdir)
    except StoreError as exc:  # --workdir a URL lfgraph cannot run in
        print(f"error: --workdir {exc}\nnothing was run.", file=sys.stderr)
        return 2
    start = time.perf_counter()
    stream = ResultsStream(plan)  # results.csv rewritten as captures finish (in waves)
    try:
        results = run_plan(plan, scheduler=scheduler, workers=args.workers, force=args.force,
                           fail_fast=args.fail_fast, progress=False if args.no_progress else None,
                           cluster=ClusterOptions(dashboard=args.dashboard, performance_report=report_file,
                                                  on_client=on_client, max_in_flight=args.max_in_flight,
                                                  on_capture=stream.add),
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
    return _report_run(args, plan, results, wall=time.perf_counter() - start, report_file=report_file,
                       rows=stream.rows(complete=True))


def _report_run(args, plan, results, *, wall: float, report_file: Path | None, rows=None) -> int:
    """Print what a run did (lines, summary or JSON); return its exit code."""
    from lfgraph.run.outcomes import FAILED, INTERRUPTED, was_interrupted
    from lfgraph.run.summary import format_summary, one_line

    for r in results:
        if r.detail.startswith("recomputed:"):
            print(f"warning: {r.capture}/{r.node} {one_line(r.detail)}", file=sys.stderr)
    if args.verbose:
        for r in results:
            if r.status == FAILED:
                print(f"--- {r.capture}/{r.node}\n{r.detail or r.error}", file=sys.stderr)
    csv_path, rows = _write_results(plan, results, rows)
    profile = _write_profile(plan, results) if args.profile else None
    if args.json:
        from lfgraph.run.results import summary_dict

        summary = summary_dict(plan, results, wall=wall, rows=rows, csv_path=csv_path)
        print(json.dumps(summary if profile is None else {**summary, "profile": profile[1]}, indent=1))
    else:
        _print_results(plan, results)
        print(format_summary(results, wall=wall))
        print(f"outputs: {plan.workdir}/<capture>/<node>.zarr (open with xarray.open_zarr); "
              f"files in <node>.files/" + (f"; per capture × ROI: {csv_path}" if csv_path else ""))
        if profile is not None:
            from lfgraph.run.profile import format_profile

            print(format_profile(profile[1]) + (f"\nprofile: {profile[0]}" if profile[0] else ""))
    if report_file is not None:
        print(f"performance report: {report_file}", file=sys.stderr)
    if was_interrupted(results):
        n = sum(r.error == INTERRUPTED for r in results)
        print(f"interrupted: {n} node(s) did not start; the ones that had started finished and were "
              "stored; rerun to do the rest.", file=sys.stderr)
        return 130
    return 1 if any(r.status == FAILED for r in results) else 0


def _write_results(plan, results, rows=None):
    """``{workdir}/results.csv`` (one row per capture × ROI; ``rows`` if the run streamed them all);
    ``(None, rows)`` if it cannot be written."""
    from lfgraph.store.integrity import StoreError
    from lfgraph.run.results import gather_rows, write_results_csv

    rows = gather_rows(plan, results) if rows is None else rows
    try:
        return write_results_csv(plan.workdir, rows), rows
    except StoreError as exc:  # a results.csv lfgraph did not write
        print(f"error: {exc}", file=sys.stderr)
        return None, rows
    except Exception as exc:  # noqa: BLE001 - a disk error, or object storage unreachable (botocore's own classes)
        print(f"error: cannot write {plan.workdir / 'results.csv'}: {type(exc).__name__}: {exc}", file=sys.stderr)
        return None, rows


def _write_profile(plan, results):
    """``{workdir}/profile.csv`` and its rows; ``(None, rows)`` if it cannot be written."""
    from lfgraph.run.profile import profile_rows, write_profile_csv
    from lfgraph.store.integrity import StoreError

    rows = profile_rows(results)
    try:
        return write_profile_csv(plan.workdir, rows), rows
    except (StoreError, OSError) as exc:
        print(f"error: --profile: {exc}", file=sys.stderr)
        return None, rows


def _print_results(plan, results) -> None:
    """The stages' own result lines, before the summary (which stays on the last screen)."""
    from lfgraph.run.outcomes import COMPUTED, REUSED
    from lfgraph.store.remote import open_any_store as open_store  # a local folder or object storage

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


