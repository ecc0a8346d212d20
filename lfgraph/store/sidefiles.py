"""Side files verified like stores: a node's ``{node}.files`` folder records each file's size and
CRC-32C when the stage's files are committed, and a reuse re-checks them.

The marker of a side-file folder (``kind: files``, see :mod:`lfgraph.store.ownership`) holds
``files: {relative path: [size in bytes, crc32c of the whole file]}``. :func:`verify_files`
returns ``None`` when every recorded file is on disk as a regular file of that size and
checksum, else one line naming the first file that is missing or changed. A marker written by
an older lfgraph (``files`` a plain list, no sizes or checksums) cannot prove its files intact:
it is reported as such, so the node is recomputed once and gets a marker with checksums.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import crc32c as _crc32c

from lfgraph.store.integrity import list_files, read_marker

#: Bytes read at a time when checksumming a side file (the whole file is read, in pieces).
READ_PIECE = 1 << 20
#: Reason of an older marker (a list of names, no checksums): the node is recomputed once.
UNCHECKED = "recorded by an older lfgraph without checksums (recomputed once to record them)"


def file_crc32c(path: Path) -> int:
    """CRC-32C of the whole file at ``path``, read in pieces of :data:`READ_PIECE` bytes."""
    value = 0
    with open(path, "rb", buffering=0) as f:
        buf = bytearray(READ_PIECE)
        view = memoryview(buf)
        while True:
            n = f.readinto(buf)
            if not n:
                return value
            value = _crc32c.crc32c(view[:n], value)


def files_manifest(folder: Path) -> dict[str, list[int]]:
    """``{relative path: [size, crc32c]}`` of every file below ``folder`` except its marker."""
    folder = Path(folder)
    return {rel: [size, file_crc32c(folder / rel)] for rel, size in sorted(list_files(folder).items())}


def verify_files(folder: Path, written: int = 0) -> str | None:
    """``None`` when the side files ``folder``'s marker records are all intact; else why not.

    A folder that does not exist, or has no lfgraph marker, records nothing (the stage wrote no
    side files, or the folder is checked as not lfgraph's before a run writes anything) — unless
    ``written`` (the count the node's store records, ``lfgraph:side_files``) says the stage
    wrote files there: then the folder is reported missing.

    Returns
    -------
    str or None
        E.g. ``views.files/u03_v07.png missing``, ``… changed (size 512 bytes, 1,024
        recorded)``, ``… changed (checksum)``, or ``views.files/ recorded by an older lfgraph
        without checksums …`` (:data:`UNCHECKED`).
    """
    folder = Path(folder)
    marker = read_marker(folder)
    if marker is None and written > 0 and not os.path.lexists(folder):
        return f"{folder.name}/ missing (the stage wrote {written:,} file{'s' if written != 1 else ''} there)"
    if marker is None or marker.get("kind") != "files":
        return None
    if marker.get("state") == "writing":
        return f"{folder.name}/ interrupted while the stage wrote it"
    files = marker.get("files")
    if not isinstance(files, dict):
        return f"{folder.name}/ {UNCHECKED}" if files else None
    for rel, entry in sorted(files.items()):
        problem = _check_one(folder / rel, entry)
        if problem is not None:
            return f"{folder.name}/{rel} {problem}"
    return None


def _check_one(path: Path, entry) -> str | None:
    """Why the file at ``path`` is not the one recorded as ``[size, crc32c]``, or ``None``."""
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return "missing"
    except OSError as exc:
        return f"unreadable ({exc.strerror or exc})"
    if not stat.S_ISREG(info.st_mode):
        return "changed (no longer a regular file)"
    if not (isinstance(entry, (list, tuple)) and len(entry) == 2):
        return "changed (its marker entry is not [size, crc32c])"
    size, crc = entry
    if info.st_size != size:
        return f"changed (size {info.st_size:,} bytes, {size:,} recorded)"
    try:
        if file_crc32c(path) != crc:
            return "changed (checksum mismatch: its bytes are not those the stage wrote)"
    except OSError as exc:
        return f"unreadable ({exc.strerror or exc})"
    return None
