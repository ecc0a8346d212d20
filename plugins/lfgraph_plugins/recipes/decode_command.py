"""``lfgraph decode``: captures → views, refocused images and GIFs, with no YAML from the user.

The command resolves PATHs (files, folders, globs) to captures, picks each one's reader by asking
every installed reader :meth:`lfgraph.Reader.guess_can_open` (``--reader`` overrides), asks the
registered recipe ``decode`` for the pipeline's stages, writes that pipeline and a catalog of the
captures as YAML into ``--out`` (``decode.pipeline.yaml``, ``decode.catalog.yaml``: ``lfgraph run``
runs them again) and runs it on the engine exactly as ``lfgraph run`` would. Every problem with the
input (nothing matches, no reader, no white image, a corrupt archive, an unwritable ``--out``) is
found before anything is written into ``--out``.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import re
import sys
import tempfile
import time
from dataclasses import dataclass
from functools import partial
from pathlib import Path

PIPELINE_NAME = "decode.pipeline.yaml"
CATALOG_NAME = "decode.catalog.yaml"
RECIPE = "decode"
_GLOB_CHARS = re.compile(r"[*?\[]")


class DecodeError(ValueError):
    """Bad input to ``lfgraph decode``: one message naming the path and the cause."""


@dataclass(frozen=True)
class Capture:
    """One capture to decode: its catalog name, path and reader id."""

    name: str
    path: Path
    reader: str


def add_parser(sub, context) -> None:
    """Add the ``decode`` subcommand to the ``lfgraph`` parser's subparsers (``lfgraph_add_commands``)."""
    p = sub.add_parser(
        "decode", help="decode captures to views, refocused images and GIFs (no YAML needed)",
        formatter_class=context.formatter_class, epilog=context.epilog,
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


def parse_refocus(text: str | None):
    """``None``, ``"sweep"``, ``A,B,…`` → a tuple of α, ``START:STOP:STEP`` → ``{start, stop, step}``."""
    if text is None:
        return None
    text = text.strip()
    if text == "sweep":
        return "sweep"
    try:
        if ":" in text:
            from lfgraph.params import AlphaRange

            start, stop, step = (float(t) for t in text.split(":"))
            AlphaRange(start=start, stop=stop, step=step)  # checks the order and the step
            return {"start": start, "stop": stop, "step": step}
        values = tuple(float(t) + 0.0 for t in text.split(",") if t.strip())  # + 0.0: no "-0"
    except (ValueError, TypeError) as exc:
        raise DecodeError(f"--refocus {text!r}: not 'sweep', a list of α such as -0.5,0,0.5, or START:STOP:STEP "
                          f"({exc})") from None
    if not values or not all(abs(a) < 1e6 for a in values):
        raise DecodeError(f"--refocus {text!r}: no usable α value")
    return values


def _readers_by_guess(path: Path, registry) -> list[str]:
    out = []
    for rid, cls in registry.readers.items():
        try:
            if cls.guess_can_open(path):
                out.append(rid)
        except Exception:  # noqa: BLE001 - a third-party guess that fails is a "no"
            continue
    return out


def _reader_list(registry) -> str:
    return ", ".join(sorted(registry.readers))


def resolve_captures(paths: list[str], registry, *, reader: str | None = None) -> list[Capture]:
    """PATHs → captures, each with the reader that opens it.

    Raises
    ------
    DecodeError
        A glob matching nothing, a path that does not exist, a file no reader opens, a folder
        holding nothing any reader opens, an unknown ``--reader``.
    """
    if reader is not None:
        try:
            registry.reader(reader)
        except KeyError as exc:
            raise DecodeError(f"--reader: {exc.args[0]} (readers: {_reader_list(registry)})") from None
    found: list[tuple[Path, str]] = []
    for text in paths:
        expanded = os.path.expanduser(text)
        if _GLOB_CHARS.search(expanded) and not os.path.exists(expanded):
            matches = sorted(glob.glob(expanded, recursive=True))
            if not matches:
                raise DecodeError(f"{text}: no file or folder matches this pattern")
            candidates = [Path(m) for m in matches]
        else:
            candidates = [Path(expanded)]
        from_glob = candidates != [Path(expanded)]
        for path in candidates:
            found += _captures_at(path, registry, reader=reader, from_glob=from_glob)
        if from_glob and not found:
            raise DecodeError(f"{text}: none of the {len(candidates)} matches is a capture an installed reader can open "
                              f"(readers: {_reader_list(registry)}; use --reader NAME)")
    captures, names = [], set()
    for path, rid in dict.fromkeys(found):
        base = re.sub(r"[^A-Za-z0-9_+-]+", "_", path.stem if path.is_file() else path.name).strip("_") or "capture"
        name, n = base, 1
        while name in names:
            n += 1
            name = f"{base}-{n}"
        names.add(name)
        captures.append(Capture(name, path.resolve(), rid))
    return captures


def _captures_at(path: Path, registry, *, reader: str | None, from_glob: bool) -> list[tuple[Path, str]]:
    if not path.exists():
        raise DecodeError(f"{path}: no such file or folder")
    if reader is not None:
        return [(path, reader)]
    hits = _readers_by_guess(path, registry)
    if hits:
        return [(path, hits[0])]
    if path.is_dir():
        inside = []
        for child in sorted(path.iterdir()):
            child_hits = _readers_by_guess(child, registry)
            if child_hits:
                inside.append((child, child_hits[0]))
        if not inside:
            raise DecodeError(f"{path}: no capture in this folder that an installed reader can open "
                              f"(readers: {_reader_list(registry)}; use --reader NAME)")
        return inside
    if from_glob:
        return []  # a glob's other matches (a sidecar, a README) are not captures
    raise DecodeError(f"{path}: no installed reader can open this file (guessed by name and first bytes; "
                      f"readers: {_reader_list(registry)}; use --reader NAME)")


def check_out_dir(out: Path) -> Path:
    """Raise :class:`DecodeError` unless ``out`` can be created and written (nothing is created)."""
    out = out.expanduser().resolve()
    probe = out
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise DecodeError(f"--out {out}: cannot write there: {probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise DecodeError(f"--out {out}: cannot write there: no write permission on {probe}")
    return out


def load_rois(path: Path) -> dict[str, list[int]]:
    """A ROI file: YAML or JSON ``{name: [y0, y1, x0, x1]}`` (or ``{rois: {...}}``)."""
    import yaml

    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise DecodeError(f"--rois {path}: cannot read it: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise DecodeError(f"--rois {path}: not valid YAML/JSON: {exc}") from None
    if isinstance(doc, dict) and isinstance(doc.get("rois"), dict):
        doc = doc["rois"]
    if not isinstance(doc, dict) or not doc:
        raise DecodeError(f"--rois {path}: expected a mapping {{name: [y0, y1, x0, x1]}}")
    rois = {}
    for name, box in doc.items():
        if not (isinstance(box, list) and len(box) == 4 and all(isinstance(c, int) and not isinstance(c, bool) for c in box)):
            raise DecodeError(f"--rois {path}: ROI {name!r} must be [y0, y1, x0, x1] (4 whole numbers), got {box!r}")
        y0, y1, x0, x1 = box
        if not (0 <= y0 < y1 and 0 <= x0 < x1):
            raise DecodeError(f"--rois {path}: ROI {name!r} = {box} is empty or negative (need 0 ≤ y0 < y1, 0 ≤ x0 < x1)")
        rois[str(name)] = box
    return rois


def build_documents(captures: list[Capture], registry, *, white: Path | None, options, rois: dict | None):
    """The catalog and pipeline documents (plain dicts) that ``lfgraph decode`` runs."""
    try:
        recipe = registry.recipe(RECIPE)()
    except KeyError as exc:
        raise DecodeError(f"{exc.args[0]}: no installed plugin provides the '{RECIPE}' recipe "
                          f"(lfgraph plugins lists them)") from None
    sources, stage_sets = {}, {}
    for cap in captures:
        cls = registry.reader(cap.reader)
        try:
            args = cls.catalog_args(cap.path, white=white.resolve() if white is not None else None)
        except ValueError as exc:
            raise DecodeError(f"{cap.path}: {exc}") from None
        entry = {"description": f"{cap.path} (lfgraph decode)", "driver": cap.reader, "args": args}
        if rois:
            entry["metadata"] = {"rois": rois}
        sources[cap.name] = entry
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
    return {"sources": sources}, pipeline


def _dump(doc: dict, header: str) -> str:
    import yaml

    return f"# {header}\n" + yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=110)


def _setup_errors(plan) -> list[str]:
    """Problems found while planning (a reader's files: no white image, a corrupt archive …)."""
    from lfgraph.summary import one_line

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
    from lfgraph.compile import compile_pipeline
    from lfgraph.execute import check_scheduler, run_plan
    from lfgraph.outcomes import FAILED
    from lfgraph.recipes import RecipeOptions
    from lfgraph.summary import format_summary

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
    captures = resolve_captures(args.paths, registry, reader=args.reader)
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
    if args.print_pipeline:
        print(f"# --- {out / PIPELINE_NAME}\n{texts[PIPELINE_NAME]}\n# --- {out / CATALOG_NAME}\n{texts[CATALOG_NAME]}",
              end="")
        return 0
    from lfgraph.integrity import StoreError
    from lfgraph.ownership import check_workdir_file, prepare_workdir, record_workdir_file

    try:  # a new, empty or lfgraph-marked folder only: nothing of the user's is overwritten
        prepare_workdir(out)
        for name in texts:
            check_workdir_file(out, name)
        for name in texts:
            record_workdir_file(out, name)
    except StoreError as exc:
        raise DecodeError(f"--out {exc}") from None
    except OSError as exc:
        raise DecodeError(f"--out {out}: cannot write there: {exc.strerror or exc}") from None
    try:
        for name, text in texts.items():
            (out / name).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise DecodeError(f"--out {out}: cannot write there: {exc.strerror or exc}") from None
    plan = compile_pipeline(out / PIPELINE_NAME, registry)
    start = time.perf_counter()
    results = run_plan(plan, scheduler=scheduler, workers=args.workers, force=args.force,
                       progress=False if args.no_progress else None)
    wall = time.perf_counter() - start
    from lfgraph.results import gather_rows, write_results_csv

    rows = gather_rows(plan, results)
    csv_path = write_results_csv(plan.workdir, rows)
    print(format_summary(results, wall=wall))
    print("\n".join(where_everything_went(plan, results, csv_path=csv_path)))
    return 1 if any(r.status == FAILED for r in results) else 0


def where_everything_went(plan, results, *, csv_path: Path | None = None) -> list[str]:
    """Lines naming, per capture, each node's files and the light-field stores."""
    from lfgraph.outcomes import COMPUTED, REUSED
    from lfgraph.results import open_unchunked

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
