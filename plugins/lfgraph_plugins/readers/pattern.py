"""Kernel: find the views of a folder from a file-name pattern and check they form a full grid.

A pattern is a Python format string whose fields name the view indices, e.g.
``2067_{row:02d}_{col:02d}.png``, ``IMG_0001_{frame:03d}_{row:02d}_{col:02d}.png`` or
``{row}_{col}.png``:

* ``{row}`` (vertical view index → ``u``) and ``{col}`` (horizontal → ``v``) are required, once
  each; any other field (``{frame:03d}``) must match digits but is ignored;
* ``{name}`` matches one or more digits, ``{name:0Nd}`` exactly ``N`` digits (``{name:0N}`` too);
* ``/`` may be used for a sub-folder (``views/{row}_{col}.png``); ``{{`` / ``}}`` are literal braces.

The indices found must fill the rectangle ``index_base … index_base + n − 1`` on both axes.
"""

from __future__ import annotations

import glob
import re
import string
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lfgraph.core.objectpath import as_path
from lfgraph.errors import InputError
from lfgraph_plugins.readers.bounds import MAX_VIEWS

_SPEC = re.compile(r"^(?:0(?P<width>\d+)d?|d?)$")
MAX_LISTED = 12


@dataclass(frozen=True)
class ViewPattern:
    """A compiled view-name pattern (see the module docstring)."""

    text: str
    regex: re.Pattern
    glob: str
    parts: tuple[tuple[str, str | None, str], ...]  # (literal, field, spec)

    def name(self, row: int, col: int) -> str:
        """The file name (relative path) of view ``(row, col)``; other fields print as ``*``."""
        out = []
        for literal, field, spec in self.parts:
            out.append(literal)
            if field == "row":
                out.append(format(row, spec))
            elif field == "col":
                out.append(format(col, spec))
            elif field is not None:
                out.append("*")
        return "".join(out)


def compile_pattern(pattern: str) -> ViewPattern:
    """Compile a view-name pattern.

    Parameters
    ----------
    pattern : str
        Python format string with ``{row}`` and ``{col}`` fields.

    Returns
    -------
    ViewPattern

    Raises
    ------
    ValueError
        When the pattern is malformed, lacks ``row`` / ``col``, repeats a field, uses an
        unsupported format spec, or puts two unbounded fields side by side.
    """
    try:
        parsed = list(string.Formatter().parse(pattern))
    except ValueError as exc:
        raise ValueError(f"view pattern {pattern!r} is not a valid format string: {exc}") from None
    regex, glob_text, parts, seen = [], [], [], []
    previous_unbounded = False
    for literal, field, spec, conversion in parsed:
        regex.append(re.escape(literal))
        glob_text.append(glob.escape(literal))
        if field is None:
            parts.append((literal, None, ""))
            continue
        if not field.isidentifier():
            raise ValueError(f"view pattern {pattern!r}: field {{{field}}} must be a plain name like {{row}}")
        if field in seen:
            raise ValueError(f"view pattern {pattern!r}: field {{{field}}} appears twice")
        if conversion:
            raise ValueError(f"view pattern {pattern!r}: conversion !{conversion} is not supported")
        match = _SPEC.match(spec or "")
        if match is None:
            raise ValueError(
                f"view pattern {pattern!r}: format {{{field}:{spec}}} is not supported "
                f"(use {{{field}}} or a zero-padded width such as {{{field}:02d}})"
            )
        width = match.group("width")
        unbounded = width is None
        if unbounded and previous_unbounded and not literal:
            raise ValueError(
                f"view pattern {pattern!r}: fields {{{seen[-1]}}} and {{{field}}} touch; give them "
                f"a zero-padded width ({{{seen[-1]}:02d}}{{{field}:02d}}) or a separator"
            )
        previous_unbounded = unbounded
        seen.append(field)
        regex.append(f"(?P<{field}>\\d+)" if unbounded else f"(?P<{field}>\\d{{{int(width)}}})")
        glob_text.append("*")
        parts.append((literal, field, spec or ""))
    for needed in ("row", "col"):
        if needed not in seen:
            raise ValueError(f"view pattern {pattern!r} has no {{{needed}}} field (it needs {{row}} and {{col}})")
    glob_joined = re.sub(r"\*+", "*", "".join(glob_text))  # adjacent fields: one '*'
    return ViewPattern(pattern, re.compile("".join(regex)), glob_joined, tuple(parts))


@dataclass(frozen=True)
class ViewGrid:
    """The views of a folder as a grid of files.

    Attributes
    ----------
    paths : numpy.ndarray
        ``(n_u, n_v)`` object array of :class:`pathlib.Path`, ``u`` = view row.
    rows, cols : tuple of int
        The file-name indices along ``u`` and ``v`` (after any transpose).
    """

    paths: np.ndarray
    rows: tuple[int, ...]
    cols: tuple[int, ...]

    @property
    def shape(self) -> tuple[int, int]:
        return self.paths.shape

    def files(self) -> list[Path]:
        """All view files, row-major in ``(u, v)``."""
        return list(self.paths.ravel())


def scan_view_grid(
    folder: str | Path,
    pattern: str,
    *,
    views: tuple[int, int] | None = None,
    index_base: int = 1,
    transpose: bool = False,
) -> ViewGrid:
    """Find the view files of ``folder`` and check they form a complete rectangular grid.

    Parameters
    ----------
    folder : path-like
        The folder holding the views (files not matching ``pattern`` are ignored).
    pattern : str
        View-name pattern (see the module docstring).
    views : (int, int), keyword-only, optional
        Expected ``[n_rows, n_cols]`` of the output light field (``u``, ``v``); by default the
        grid is inferred from the largest indices found.
    index_base : int, keyword-only
        Index of the first row / column in the file names (1 by default).
    transpose : bool, keyword-only
        The file's ``{row}`` field is in fact the horizontal index (``v``) and ``{col}`` the
        vertical one (``u``).

    Returns
    -------
    ViewGrid

    Raises
    ------
    FileNotFoundError
        When ``folder`` does not exist.
    ValueError
        When nothing matches, two files give the same view, an index is below ``index_base``,
        the grid is incomplete (the missing file names are listed) or has a size other than
        ``views``.
    """
    folder = as_path(folder)
    if not folder.exists():
        raise FileNotFoundError(f"{folder}: view folder not found")
    if not folder.is_dir():
        raise InputError(f"{folder}: is not a folder (a view-folder source needs the folder of the views)")
    compiled = compile_pattern(pattern)
    found = _matching_views(folder, compiled)
    n_file_rows, n_file_cols = _grid_size(folder, compiled, found, views=views, index_base=index_base,
                                          transpose=transpose)
    _check_complete(folder, compiled, found, (n_file_rows, n_file_cols), index_base=index_base)
    grid = np.empty((n_file_rows, n_file_cols), dtype=object)
    for (r, c), path in found.items():
        grid[r - index_base, c - index_base] = path
    rows = tuple(range(index_base, index_base + n_file_rows))
    cols = tuple(range(index_base, index_base + n_file_cols))
    if transpose:
        return ViewGrid(np.ascontiguousarray(grid.T), cols, rows)
    return ViewGrid(grid, rows, cols)


def _matching_views(folder: Path, compiled: ViewPattern) -> dict[tuple[int, int], Path]:
    """The files of ``folder`` matching the pattern, by their ``(row, col)`` indices (at least one)."""
    pattern = compiled.text
    found: dict[tuple[int, int], Path] = {}
    for path in sorted(folder.glob(compiled.glob)):
        match = compiled.regex.fullmatch(path.relative_to(folder).as_posix())
        if match is None or not path.is_file():
            continue
        key = (int(match["row"]), int(match["col"]))
        if key in found:
            raise InputError(
                f"{folder}: {found[key].name} and {path.name} both give view row {key[0]}, "
                f"col {key[1]} for pattern {pattern!r}"
            )
        found[key] = path
    if not found:
        raise InputError(f"{folder}: no file matches the view pattern {pattern!r}{_examples(folder)}")
    return found


def _grid_size(folder: Path, compiled: ViewPattern, found: dict[tuple[int, int], Path], *,
               views: tuple[int, int] | None, index_base: int, transpose: bool) -> tuple[int, int]:
    """The grid's ``(rows, cols)`` in file-name indices: from ``views`` or the largest indices found."""
    pattern = compiled.text
    low = sorted(k for k in found if min(k) < index_base)
    if low:
        raise InputError(
            f"{folder}: {found[low[0]].name} has row {low[0][0]}, col {low[0][1]}, below "
            f"index_base {index_base} (set index_base: 0 for 0-based names)"
        )
    file_rows = sorted({k[0] for k in found})
    file_cols = sorted({k[1] for k in found})
    n_file_rows = file_rows[-1] - index_base + 1
    n_file_cols = file_cols[-1] - index_base + 1
    if views is not None:
        n_u, n_v = (int(n) for n in views)
        if n_u < 1 or n_v < 1:
            raise ValueError(f"views = [{n_u}, {n_v}] must be positive")
        want_rows, want_cols = (n_v, n_u) if transpose else (n_u, n_v)
        if n_file_rows > want_rows or n_file_cols > want_cols:
            raise InputError(
                f"{folder}: wrong number of views: pattern {pattern!r} matches {len(found)} files with "
                f"rows {index_base}…{file_rows[-1]} and cols {index_base}…{file_cols[-1]}, but views = "
                f"[{n_u}, {n_v}] expects {n_u * n_v} ({_span(index_base, want_rows)} × {_span(index_base, want_cols)})"
            )
        n_file_rows, n_file_cols = want_rows, want_cols
    expected = n_file_rows * n_file_cols
    if expected > MAX_VIEWS or expected > 2 * len(found) + 16:  # before listing what is missing
        raise InputError(
            f"{folder}: pattern {pattern!r} asks for a {n_file_rows}×{n_file_cols} grid = {expected} views "
            f"(rows {index_base}…{index_base + n_file_rows - 1}, cols {index_base}…{index_base + n_file_cols - 1}) "
            f"but matches {len(found)} files (at most {MAX_VIEWS} views)")
    return n_file_rows, n_file_cols


def _check_complete(folder: Path, compiled: ViewPattern, found: dict[tuple[int, int], Path], size: tuple[int, int],
                    *, index_base: int) -> None:
    """Raise naming the missing files when ``found`` does not fill the ``size`` grid."""
    n_file_rows, n_file_cols = size
    missing = [
        (r, c)
        for r in range(index_base, index_base + n_file_rows)
        for c in range(index_base, index_base + n_file_cols)
        if (r, c) not in found
    ]
    if missing:
        names = ", ".join(compiled.name(r, c) for r, c in missing[:MAX_LISTED])
        more = f" and {len(missing) - MAX_LISTED} more" if len(missing) > MAX_LISTED else ""
        raise InputError(
            f"{folder}: {len(missing)} view(s) missing from the {n_file_rows}×{n_file_cols} grid "
            f"(found {len(found)} of {n_file_rows * n_file_cols}): {names}{more}"
        )


def _span(base: int, n: int) -> str:
    return f"{base}…{base + n - 1}"


def _examples(folder: Path) -> str:
    names = sorted(p.name for p in folder.iterdir())[:3]
    if not names:
        return " (the folder is empty)"
    return f" (the folder has e.g. {', '.join(names)})"
