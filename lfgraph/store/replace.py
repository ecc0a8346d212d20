"""Replacing a path without losing the old one: a node's store or side-file folder is written
beside it under a hidden temporary name and renamed into place, and whatever a dead writer left
is tidied up.

Temporaries are hidden siblings named ``.{name}.{kind}~{host}~{pid}~{token}`` (``kind`` is
``tmp``, ``old`` or ``pending``). Every writer holds the node's write lock
(:mod:`lfgraph.core.locks`), so whoever holds it knows the node's temporaries are a dead
writer's: :func:`recover_stale` removes them (only those carrying lfgraph's marker) and puts back
a previous store or side-file folder that was moved aside. A node's side-file folder is rewritten
under :func:`replacing_folder`: a failing stage leaves the previous side files as they were, and
a writer that was killed leaves a ``pending`` mark that makes the node recompute instead of being
reused.
"""

from __future__ import annotations

import contextlib
import glob
import json
import os
import shutil
import socket
import uuid
from pathlib import Path
from typing import Iterator

from lfgraph.core.locks import try_writing, writing
from lfgraph.store.integrity import read_marker
from lfgraph.store.ownership import check_replaceable, finish_files_folder, write_marker


def replace_path(new: Path, path: Path) -> None:
    """Rename ``new`` onto ``path``; whatever was at ``path`` is removed only once that worked."""
    old = None
    if os.path.lexists(path):
        old = sibling(path, "old")
        path.rename(old)
    try:
        new.rename(path)
    except BaseException:
        if old is not None:
            old.rename(path)  # the previous complete store goes back in place
        raise
    if old is not None:
        remove(old)


@contextlib.contextmanager
def replacing_folder(path: Path) -> Iterator[Path]:
    """Let the block write a fresh ``path`` (a node's side files) without losing the old one.

    Under the node's lock, the existing folder (which must be lfgraph's, see
    :func:`lfgraph.store.ownership.check_replaceable`) is moved aside and a fresh one, marked
    ``writing``, is made. If the block raises, what it wrote is removed and the old folder is
    put back; if it succeeds, the files it wrote are listed in the marker (an empty folder is
    removed) and the old folder is removed. While the block runs a ``pending`` mark lies beside
    the folder: a writer that is killed leaves it, and :func:`artifacts_pending` then tells the
    engine not to reuse the node.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with writing(path):
        recover_stale(path)
        check_replaceable(path, "files")
        for mark in _pending_marks(path):  # a killed writer's mark: this run recomputes the node
            remove(mark)
        mark = sibling(path, "pending")
        mark.write_text(json.dumps({"written_by": "lfgraph", "kind": "pending"}))
        old = None
        try:
            if os.path.lexists(path):
                old = sibling(path, "old")
                path.rename(old)
            path.mkdir()
            write_marker(path, "files", state="writing")
            yield path
            finish_files_folder(path)
        except BaseException:
            remove(path)
            if old is not None:
                old.rename(path)
            remove(mark)
            raise
        if old is not None:
            remove(old)
        remove(mark)


def artifacts_pending(path: Path) -> bool:
    """True when a writer of the artifact folder ``path`` was interrupted (its mark is left)."""
    return bool(_pending_marks(path))


def recover_stale(path: Path) -> None:
    """Tidy what dead writers left beside ``path``, if no live writer holds its lock.

    Their temporaries (only those lfgraph provably wrote: a folder with lfgraph's marker, an
    empty folder) are removed; a previous store or folder they had moved aside is put back
    when ``path`` is missing (the writer died between the two renames), else removed.
    ``pending`` marks are left to :func:`replacing_folder`. Anything else named like a
    temporary is left alone.
    """
    path = Path(path)
    if not _siblings(path):
        return
    with try_writing(path) as held:
        if not held:  # a live writer of this node: its temporaries are in use
            return
        for entry, kind, _host, _pid in _siblings(path):
            if kind == "pending" or not _lfgraph_temporary(entry):
                continue
            if kind == "old" and not os.path.lexists(path):
                with contextlib.suppress(OSError):
                    entry.rename(path)
                    continue
            remove(entry)


def _lfgraph_temporary(entry: Path) -> bool:
    """True for a temporary lfgraph provably wrote: a folder with its marker, or an empty folder."""
    if entry.is_symlink() or not entry.is_dir():
        return False
    if read_marker(entry) is not None:
        return True
    return not any(entry.iterdir())


HOST = socket.gethostname().replace("~", "_") or "localhost"
_KINDS = ("tmp", "old", "pending")


def sibling(path: Path, kind: str) -> Path:
    """A fresh hidden temporary beside ``path``: ``.{name}.{kind}~{host}~{pid}~{token}``."""
    return path.with_name(f".{path.name}.{kind}~{HOST}~{os.getpid()}~{uuid.uuid4().hex[:8]}")


def _siblings(path: Path) -> list[tuple[Path, str, str, int]]:
    out = []
    for entry in Path(path.parent).glob(f".{glob.escape(path.name)}.*~*~*~*"):
        parts = entry.name[len(path.name) + 2:].split("~")
        if len(parts) == 4 and parts[0] in _KINDS and parts[2].isdigit():
            out.append((entry, parts[0], parts[1], int(parts[2])))
    return out


def _pending_marks(path: Path) -> list[Path]:
    """Pending marks lfgraph wrote beside ``path`` (a file holding its JSON)."""
    marks = []
    for entry, kind, _, _ in _siblings(path):
        if kind != "pending" or entry.is_symlink() or not entry.is_file():
            continue
        try:
            doc = json.loads(entry.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(doc, dict) and doc.get("written_by") == "lfgraph":
            marks.append(entry)
    return marks


def remove(path: Path) -> None:
    """Delete a file or folder (tree), ignoring what is already gone."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            path.unlink()
