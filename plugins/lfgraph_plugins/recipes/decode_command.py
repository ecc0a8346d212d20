"""``lfgraph decode``: captures → views, refocused images and GIFs, with no YAML from the user.

The recipes plugin contributes the command (hook ``lfgraph_add_commands``). It resolves PATHs
(files, folders, globs) to captures (:mod:`.decode_inputs`: each one's reader guessed as
``lfgraph.open`` guesses it, ``--reader`` overrides; each one's name its file stem unless ``--out``
holds another capture of that name), asks the registered recipe ``decode`` for the pipeline's
stages, writes that pipeline and a catalog of the captures as YAML into ``--out``
(``decode.pipeline.yaml``, ``decode.catalog.yaml``: ``lfgraph run`` runs them again;
``decode.captures.json`` names every capture decoded there) and runs it on the engine exactly as
``lfgraph run`` would. Every problem with the input (nothing matches, no reader, no white image, a
corrupt archive, an unwritable ``--out`` or one holding the user's files, a bad ``--refocus``) is
found before anything is written into ``--out``.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

from lfgraph_plugins.recipes.decode_inputs import (CATALOG_NAME, RECORD_NAME, Capture, DecodeError, check_out_dir,
                                                   decoded_before, load_rois, parse_refocus, resolve_captures,
                                                   stem_name)

PIPELINE_NAME = "decode.pipeline.yaml"
RECIPE = "decode"


def add_parser(sub, context) -> None:
    """Add the ``decode`` subcommand to the ``lfgraph`` parser's subparsers (``lfgraph_add_commands``)."""
    p = context.add_parser(
        sub, "decode", help="decode captures to views, refocused images and GIFs (no YAML needed)",
        description="Decode PATH… (capture files, folders of captures, or globs) into --out: every view as\n"
                    "PNG (8-bit sRGB) or TIFF (16-bit linear) named view_RR_CC (0-based row along u, column\n"
                    "along v), images refocused at the α asked for, GIFs of a refocus sweep and of a circular\n"
                    "walk over the views, and with --rois each ROI's α. The reader is guessed from each file's\n"
                    "name and first bytes. The pipeline it runs is written to --out as decode.pipeline.yaml\n"
                    "(+ decode.catalog.yaml): `lfgraph run OUT/decode.pipeline.yaml` runs it again.\n\n"
                    "examples:\n"
                    "  lfgraph decode IMG_0001.LFR --white caldata-B5143301610.tar --out out --gif\n"
                    "  lfgraph decode 'captures/*.LFR' --white whiteimages/ --out out --refocus=-0.5,0,0.5\n"
                    "  lfgraph decode IMG_0001.LFR --out out --refocus sweep --views tiff --workers 2\n"
                    "  lfgraph decode IMG_0001.LFR --white caldata.tar --out out --print-pipeline")
    p.add_argument("paths", nargs="+", metavar="PATH", help="capture files, folders of captures or globs")
    p.add_argument("--white", type=Path, default=None, metavar="FOLDER|caldata-*.tar",
                   help="white images: a folder (*.RAW + *.TXT) or the camera's calibration tar, read in place")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--views", choices=("png", "tiff", "none"), default="png",
                   help="every view as 8-bit sRGB PNG (default), 16-bit linear TIFF, or none")
    p.add_argument("--refocus", default=None, metavar="A,B,…|sweep|START:STOP:STEP",
                   help="refocus at these α (pixels per view step; write --refocus=-0.5,0 when the first is negative), "
                        "at the recipe's sweep, or a range")
    p.add_argument("--gif", action="store_true", help="animated GIFs: refocus sweep and a circular walk over the views")
    p.add_argument("--depth", action="store_true",
                   help="a per-pixel α (depth) map: depth.zarr (alpha_map, confidence) and depth.files/alpha_map.png")
    p.add_argument("--rois", type=Path, default=None, metavar="FILE",
                   help="YAML/JSON {name: [y0, y1, x0, x1]}: search each ROI's α (results.csv)")
    p.add_argument("--reader", default=None, metavar="NAME", help="open every PATH with this reader (no guessing)")
    p.add_argument("--print-pipeline", action="store_true",
                   help="print the pipeline and catalog YAML it would run, and stop")
    p.add_argument("--scheduler", default=None, help="as for lfgraph run")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="as for lfgraph run")
    p.add_argument("--force", action="store_true", help="recompute every node")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=partial(cmd_decode, context=context))


def build_documents(captures: list[Capture], registry, *, white: Path | None, options, rois: dict | None):
    """The catalog and pipeline documents (plain dicts) that ``lfgraph decode`` runs."""
    try:
        recipe = registry.recipe(RECIPE)()
    except KeyError as exc:
        raise DecodeError(f"{exc.args[0]}: no installed plugin provides the '{RECIPE}' recipe "
                          f"(lfgraph plugins lists them)") from None
    entries, stage_sets = {}, {}
    for cap in captures:
        cls = registry.reader(cap.reader)
        try:
            args = cls.catalog_args(cap.path, white=white.resolve() if white is not None else None)
        except ValueError as exc:
            raise DecodeError(f"{cap.path}: {exc}") from None
        entry = {"description": f"{cap.path} (lfgraph decode)", "driver": cap.reader, "args": args}
        if rois:
            entry["metadata"] = {"rois": rois}
        entries[cap.name] = entry
        try:
            stages = recipe.stages(source_outputs=dict(cls.outputs), options=options)
        except ValueError as exc:
            raise DecodeError(f"{cap.path}: reader {cap.reader!r}: {exc}") from None
        stage_sets.setdefault(json.dumps(stages, sort_keys=True), []).append(cap)
    if len(stage_sets) > 1:
        groups = "; ".join(", ".join(f"{c.path.name} ({c.reader})" for c in caps) for caps in stage_sets.values())
        raise DecodeError(f"these captures need different pipelines (raw and decoded): {groups}; decode them separately")
    stages = json.loads(next(iter(stage_sets)))
    pipeline = {"catalog": CATALOG_NAME, "workdir": ".", "stages": stages}
    return {"captures": entries}, pipeline


def _dump(doc: dict, header: str) -> str:
    import yaml

    return f"# {header}\n" + yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=110)


def _setup_errors(plan) -> list[str]:
    """Problems found while planning (a reader's files: no white image, a corrupt archive …)."""
    from lfgraph.run.summary import one_line

    return [f"{capture}: {one_line(task.error)}" for (capture, node), task in plan.tasks.items() if task.error]


def cmd_decode(args, *, context) -> int:
    """Run ``lfgraph decode``; returns the exit code (0 ok, 1 a node failed, 2 bad input)."""
    try:
        return _decode(args, context.plugins().registry)
    except DecodeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        print("nothing was run.", file=sys.stderr)
        return 2


def _decode(args, registry) -> int:
    from lfgraph.run.schedulers import check_scheduler

    scheduler = args.scheduler or ("distributed" if args.workers else "threads")
    try:
        check_scheduler(scheduler)
    except ValueError as exc:
        raise DecodeError(f"--scheduler: {exc}") from None
    if args.workers is not None and args.workers < 1:
        raise DecodeError(f"--workers must be at least 1, got {args.workers}")
    refocus = parse_refocus(args.refocus)
    out = check_out_dir(args.out)
    if args.white is not None and not args.white.exists():
        raise DecodeError(f"--white {args.white}: no such file or folder")
    rois = load_rois(args.rois) if args.rois is not None else None
    before = decoded_before(out)
    captures = resolve_captures(args.paths, registry, reader=args.reader, taken=before)
    texts = _documents(args, captures, registry, out=out, refocus=refocus, rois=rois)
    record = {name: path for name, path in before.items() if path} | {c.name: str(c.path) for c in captures}
    texts[RECORD_NAME] = json.dumps(record, indent=1) + "\n"
    for cap in captures:
        base = stem_name(cap.path)
        if cap.name != base and base in before:  # the same stem: another capture holds that folder
            other = f"another capture with the same name, {before[base]}" if before[base] else \
                "results of a capture lfgraph decode has no record of"
            print(f"note: {cap.path} is decoded into {out / cap.name}/: {out / base}/ holds {other}", file=sys.stderr)
    if args.print_pipeline:
        print(f"# --- {out / PIPELINE_NAME}\n{texts[PIPELINE_NAME]}\n# --- {out / CATALOG_NAME}\n{texts[CATALOG_NAME]}",
              end="")
        return 0
    _write_documents(out, texts)
    return _run(out, registry, args, scheduler)


def _documents(args, captures, registry, *, out: Path, refocus, rois) -> dict[str, str]:
    """The pipeline and catalog YAML, compiled once (in a temporary folder) to find every problem."""
    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.plugins.recipes import RecipeOptions

    options = RecipeOptions(views="" if args.views == "none" else args.views, refocus=refocus, gif=args.gif,
                            rois=bool(rois), extra={"depth": True} if args.depth else {})
    catalog, pipeline = build_documents(captures, registry, white=args.white, options=options, rois=rois)
    texts = {CATALOG_NAME: _dump(catalog, "lfgraph decode: the captures (a data catalog)"),
             PIPELINE_NAME: _dump(pipeline, f"lfgraph decode: run again with `lfgraph run {out / PIPELINE_NAME}`")}
    with tempfile.TemporaryDirectory(prefix="lfgraph-decode-") as tmp:
        for name, text in texts.items():
            Path(tmp, name).write_text(text, encoding="utf-8")
        plan = compile_pipeline(Path(tmp) / PIPELINE_NAME, registry, workdir=out)
    problems = _setup_errors(plan)
    if problems:
        raise DecodeError("\n  ".join(["cannot decode:"] + problems))
    return texts


def _write_documents(out: Path, texts: dict[str, str]) -> None:
    """Mark ``out`` lfgraph's and write the documents (a user's file of the same name is refused)."""
    from lfgraph.store.integrity import StoreError
    from lfgraph.store.ownership import check_workdir_file, prepare_workdir, record_workdir_file

    try:  # a new, empty or lfgraph-marked folder only: nothing of the user's is overwritten
        prepare_workdir(out)
        for name in texts:
            check_workdir_file(out, name)
        for name in texts:
            record_workdir_file(out, name)
        for name, text in texts.items():
            (out / name).write_text(text, encoding="utf-8")
    except StoreError as exc:
        raise DecodeError(f"--out {exc}") from None
    except OSError as exc:
        raise DecodeError(f"--out {out}: cannot write there: {exc.strerror or exc}") from None


def _run(out: Path, registry, args, scheduler: str) -> int:
    """Run the written pipeline on the engine, as ``lfgraph run`` would; print where everything went."""
    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.run.execute import run_plan
    from lfgraph.run.outcomes import FAILED
    from lfgraph.run.results import gather_rows, write_results_csv
    from lfgraph.run.summary import format_summary

    plan = compile_pipeline(out / PIPELINE_NAME, registry)
    start = time.perf_counter()
    results = run_plan(plan, scheduler=scheduler, workers=args.workers, force=args.force,
                       progress=False if args.no_progress else None)
    wall = time.perf_counter() - start
    csv_path = write_results_csv(plan.workdir, gather_rows(plan, results))
    print(format_summary(results, wall=wall))
    print("\n".join(where_everything_went(plan, results, csv_path=csv_path)))
    return 1 if any(r.status == FAILED for r in results) else 0


def where_everything_went(plan, results, *, csv_path: Path | None = None) -> list[str]:
    """Lines naming, per capture, each node's files and the light-field stores."""
    from lfgraph.run.outcomes import COMPUTED, REUSED
    from lfgraph.run.results import open_unchunked

    ok = {(r.capture, r.node) for r in results if r.status in (COMPUTED, REUSED)}
    lines = ["outputs:"]
    for capture in plan.captures:
        lines.append(f"  {capture}:")
        first = len(lines)
        for node in plan.node_order:
            if (capture, node) not in ok:
                continue
            task = plan.tasks[(capture, node)]
            folder = task.context.artifact_dir
            files = sorted(p.name for p in folder.iterdir() if p.is_file() and not p.name.startswith(".")) \
                if folder.is_dir() else []
            if node != "source" and files:
                shown = ", ".join(files) if len(files) <= 3 else f"{files[0]} … {files[-1]}"
                lines.append(f"    {node}: {len(files)} file{'s' if len(files) != 1 else ''} in {folder}/ ({shown})")
            try:
                if "lf" in open_unchunked(task.store):
                    lines.append(f"    {node}: light field {task.store} (lfgraph.open or xarray.open_zarr)")
            except (OSError, ValueError, KeyError):
                pass
        if len(lines) == first:
            lines.append("    nothing (it failed: see above)")
    if csv_path is not None:
        lines.append(f"  per capture × ROI: {csv_path}")
    lines.append(f"  run again: lfgraph run {plan.pipeline_file}")
    return lines
