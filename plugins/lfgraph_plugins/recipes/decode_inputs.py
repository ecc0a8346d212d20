"""What ``lfgraph decode`` is asked to decode, checked before anything is written into ``--out``.

PATHs (files, folders, globs) become captures, each with the reader that opens it (guessed by
:func:`lfgraph.opening.guess_readers`, the guess ``lfgraph.open`` makes too) and a name — its file
stem, unless ``--out`` already holds another capture of that name (:func:`name_captures`). The
``--refocus`` text, the ROI file and the ``--out`` folder are checked here too.
"""

from __future__ import annotations

import glob
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

CATALOG_NAME = "decode.catalog.yaml"
#: Capture name → capture path of every capture decoded into ``--out`` (all runs).
RECORD_NAME = "decode.captures.json"
_GLOB_CHARS = re.compile(r"[*?\[]")


class DecodeError(ValueError):
    """Bad input to ``lfgraph decode``: one message naming the path and the cause."""


@dataclass(frozen=True)
class Capture:
    """One capture to decode: its catalog name, path and reader id."""

    name: str
    path: Path
    reader: str


def parse_refocus(text: str | None):
    """``None``, ``"sweep"``, ``A,B,…`` → a tuple of α, ``START:STOP:STEP`` → ``{start, stop, step}``.

    Every α finite and within ±:data:`~lfgraph.params.MAX_ABS_ALPHA`, at most
    :data:`~lfgraph.params.MAX_ALPHAS` of them, no empty item: else a :class:`DecodeError` naming
    ``--refocus``, the value and the bound (checked before anything is written).
    """
    from lfgraph.params import MAX_ABS_ALPHA, MAX_ALPHAS, AlphaRange

    if text is None:
        return None
    text = text.strip()
    if text == "sweep":
        return "sweep"
    what = f"--refocus {text if len(text) <= 60 else text[:57] + '...'!r}"
    items = text.split(":") if ":" in text else text.split(",")
    if ":" in text and len(items) != 3:
        raise DecodeError(f"{what}: a range is START:STOP:STEP (3 numbers), got {len(items)} parts")
    values = []
    for item in items:
        if not item.strip():
            raise DecodeError(f"{what}: an empty item (two separators in a row, or one at an end)")
        try:
            value = float(item) + 0.0  # + 0.0: no "-0"
        except ValueError:
            raise DecodeError(f"{what}: not 'sweep', a list of α such as -0.5,0,0.5, or START:STOP:STEP "
                              f"({item.strip()!r} is not a number)") from None
        if not abs(value) <= MAX_ABS_ALPHA:  # also NaN
            raise DecodeError(f"{what}: {item.strip()} is not a finite α within ±{MAX_ABS_ALPHA:g}")
        values.append(value)
    if ":" in text:
        start, stop, step = values
        try:
            AlphaRange(start=start, stop=stop, step=step)  # the order, the step and the count
        except ValueError as exc:
            reason = exc.errors()[0]["msg"].removeprefix("Value error, ") if hasattr(exc, "errors") else str(exc)
            raise DecodeError(f"{what}: {reason}") from None
        return {"start": start, "stop": stop, "step": step}
    if len(values) > MAX_ALPHAS:
        raise DecodeError(f"{what}: {len(values)} α values, at most {MAX_ALPHAS} (each is one refocused image)")
    return tuple(values)


def _reader_list(registry) -> str:
    return ", ".join(sorted(registry.readers))


def resolve_captures(paths: list[str], registry, *, reader: str | None = None,
                     taken: dict[str, str] | None = None) -> list[Capture]:
    """PATHs → captures, each with the reader that opens it, named by :func:`name_captures`.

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
    return name_captures(list(dict.fromkeys(found)), taken or {})


def stem_name(path: Path) -> str:
    """A capture's default name: its file stem (a folder's name), as a catalog key."""
    return re.sub(r"[^A-Za-z0-9_+-]+", "_", path.stem if path.is_file() else path.name).strip("_") or "capture"


def name_captures(found: list[tuple[Path, str]], taken: dict[str, str]) -> list[Capture]:
    """Name each capture by its file stem, never by a name that ``taken`` gives another capture.

    ``taken`` maps the names already used in ``--out`` to the capture paths they hold
    (:func:`decoded_before`): a capture keeps its own earlier name, and another with the same stem
    (cameras restart ``IMG_0001`` on every card) gets ``IMG_0001-2``, its own output folder.
    """
    captures, used = [], set()
    own = {Path(p): n for n, p in taken.items()}
    for path, rid in found:
        path = path.resolve()
        base = stem_name(path)
        name, n = own.get(path, base), 1
        while name in used or (name in taken and Path(taken[name]) != path):
            n += 1
            name = f"{base}-{n}"
        used.add(name)
        captures.append(Capture(name, path, rid))
    return captures


def _captures_at(path: Path, registry, *, reader: str | None, from_glob: bool) -> list[tuple[Path, str]]:
    from lfgraph.opening import guess_readers

    if not path.exists():
        raise DecodeError(f"{path}: no such file or folder")
    if reader is not None:
        return [(path, reader)]
    hits = guess_readers(path, registry)
    if hits:
        return [(path, hits[0])]
    if path.is_dir():
        inside = []
        for child in sorted(path.iterdir()):
            child_hits = guess_readers(child, registry)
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
    """Raise :class:`DecodeError` unless ``out`` can be created and written (nothing is created).

    An existing ``out`` must be empty or a folder lfgraph made (its workdir marker): a folder of the
    user's own files is refused, naming it, before anything is read or written.
    """
    from lfgraph.store.integrity import MARKER, read_marker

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
    if probe == out and any(out.iterdir()) and (read_marker(out) or {}).get("kind") != "workdir":
        raise DecodeError(f"--out {out}: a folder that holds files lfgraph did not write (no {MARKER}); "
                          "lfgraph decode writes only into a new or empty folder or one an earlier lfgraph decode "
                          f"made: name a new folder, e.g. --out {out / 'decoded'}")
    return out


def decoded_before(out: Path) -> dict[str, str]:
    """Capture name → capture path of everything decoded into ``out`` before (:data:`RECORD_NAME`,
    or the catalog an earlier ``lfgraph decode`` wrote), so a new capture never takes another's
    folder; a capture folder in ``out`` with no record maps to ``""`` (taken by a capture unknown)."""
    import yaml

    record, recorded = out / RECORD_NAME, {}
    try:
        if record.is_file():
            doc = json.loads(record.read_text(encoding="utf-8"))
            recorded = {str(k): str(v) for k, v in doc.items()} if isinstance(doc, dict) else {}
        elif (out / CATALOG_NAME).is_file():
            catalog = yaml.safe_load((out / CATALOG_NAME).read_text(encoding="utf-8")) or {}
            entries = catalog.get("captures") or catalog.get("sources") or {}  # an older lfgraph's key
            recorded = {str(n): str(s["args"]["path"]) for n, s in entries.items()
                        if isinstance(s, dict) and isinstance(s.get("args"), dict) and "path" in s["args"]}
        folders = [d.name for d in out.iterdir() if d.is_dir() and not d.name.startswith((".", "_"))] \
            if out.is_dir() else []
    except (OSError, ValueError, yaml.YAMLError) as exc:
        raise DecodeError(f"--out {out}: cannot read what was decoded there before ({record.name}): {exc}") from None
    return {**{name: "" for name in folders}, **recorded}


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
