"""Lytro LFP / LFR containers: a verifying reader and a writer.

Layout (F01 ``.lfp`` and Illum ``.LFR`` alike)::

    file header   89 4C 46 50 0D 0A 1A 0A 00 00 00 01   + 4-byte big-endian length (0)
    section       89 4C 46 4D|43 0D 0A 1A 0A 00 00 00 00  ("LFM" table of contents | "LFC" content)
                  4-byte big-endian payload length
                  80-byte name field: "sha1-<40 hex>" (the SHA-1 of the payload), then zeros
                  payload, then zero padding to a 16-byte boundary
    … sections until end of file

The LFM payload is JSON naming the other sections by sha1. Two shapes of it exist:

* **Illum LFR**: ``frames[0].frame.{metadataRef, privateMetadataRef, imageRef, …}`` plus
  ``thumbnails[0].imageRef``; the camera writes the 11 LFC sections first and the LFM last.
* **F01 LFP**: ``picture.frameArray[0].frame.{metadataRef, privateMetadataRef, imageRef}``,
  the LFM first. Processed pictures (``-stk.lfp``, ``-dm.lfp``) keep these refs but not the
  sections: their content is JPEG / H.264 focal stacks and depth maps named under
  ``picture.accelerationArray``.

:func:`read_container` assumes no section order: it reads every section to the end of the
file, verifies every SHA-1 and resolves the TOC by sha1. Anything malformed is an error naming
the section index and byte offset; sections it does not interpret are listed, not dropped.
Writing: :func:`write_container` (any TOC, any order) and :func:`write_lfr` (Illum layout).
"""

from __future__ import annotations

import hashlib
import json
import re
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lfgraph.core.objectpath import as_path
from lfgraph.errors import MAX_JSON_DEPTH, json_depth_problem
from lfgraph_plugins.lytro.bounds import MAX_CONTAINER_BYTES
from lfgraph_plugins.lytro.errors import LytroFormatError
from lfgraph_plugins.lytro.illum_lfr import write_lfr
from lfgraph_plugins.lytro.sections import (FILE_MAGIC, HEADER, LFC_MAGIC, LFM_MAGIC, sha1_ref,
                                            write_container)


_SHA1 = re.compile(r"^sha1-[0-9a-fA-F]{40}$")
_NONZERO = re.compile(rb"[^\x00]")
_KINDS = {LFM_MAGIC[:4]: "LFM", LFC_MAGIC[:4]: "LFC"}


@dataclass(frozen=True)
class Section:
    """One section of a container."""

    index: int           # 0-based, in file order (the file header is not a section)
    kind: str            # "LFM" or "LFC"
    sha1: str            # "sha1-<40 lowercase hex>"
    offset: int          # byte offset of the section magic
    payload_offset: int  # byte offset of the payload
    length: int          # payload length in bytes

    def to_dict(self) -> dict:
        return {"index": self.index, "kind": self.kind, "sha1": self.sha1, "offset": self.offset,
                "payload_offset": self.payload_offset, "length": self.length}


@dataclass
class LytroContainer:
    """A parsed, verified container (see :func:`read_container`).

    Attributes
    ----------
    toc : dict
        The LFM JSON.
    sections : list of Section
        All sections in file order, SHA-1 verified.
    refs : dict
        TOC key path (``"frames[0].frame.imageRef"``) → sha1, for every sha1 the TOC names.
    missing_refs : dict
        The refs whose section is not in the file (derivation refs, which name other files,
        are excluded).
    frame_path : str or None
        TOC path of the frame dict (``"frames[0].frame"`` or ``"picture.frameArray[0].frame"``).
    metadata, private_metadata : dict or None
        The frame's metadata JSON (via ``metadataRef``) and private metadata, if present.
    unused_sections : list of dict
        Sections this reader does not interpret (all but the TOC, metadata, private metadata and
        raw image), each with its TOC path(s) (empty when unreferenced) and detected content.
    """

    path: Path
    data: bytes
    sections: list[Section]
    toc: dict
    toc_section: Section
    refs: dict[str, str]
    missing_refs: dict[str, str]
    frame_path: str | None
    metadata: dict | None = None
    private_metadata: dict | None = None
    unused_sections: list[dict] = field(default_factory=list)
    _by_sha1: dict[str, Section] = field(default_factory=dict, repr=False)

    def section(self, sha1: str) -> Section | None:
        """Return the section with this sha1 (first if duplicated), or ``None``."""
        return self._by_sha1.get(sha1.lower())

    def payload(self, sha1: str) -> bytes:
        """Return the payload of the section named ``sha1``."""
        sec = self.section(sha1)
        if sec is None:
            raise LytroFormatError(f"{self.path}: no section {sha1} among the {len(self.sections)} sections")
        return self.data[sec.payload_offset:sec.payload_offset + sec.length]

    def json_payload(self, sha1: str) -> Any:
        """Return the payload of section ``sha1`` parsed as JSON."""
        sec = self.section(sha1)
        where = f" (section {sec.index}, payload at byte offset {sec.payload_offset})" if sec else ""
        return _parse_json(self.payload(sha1), f"{self.path}: section {sha1}{where}")

    @property
    def frame(self) -> dict:
        """The frame dict of the TOC (``{}`` when the TOC has none)."""
        return _get_path(self.toc, self.frame_path) if self.frame_path else {}

    @property
    def has_raw(self) -> bool:
        """Whether the frame's ``imageRef`` section is present."""
        ref = self.frame.get("imageRef")
        return isinstance(ref, str) and self.section(ref) is not None

    @property
    def raw_payload(self) -> bytes | None:
        """The raw image payload, or ``None`` when the file holds no raw frame."""
        return self.payload(self.frame["imageRef"]) if self.has_raw else None

    def require_raw(self) -> bytes:
        """Return the raw image payload or raise :class:`LytroFormatError` saying why there is none."""
        if self.has_raw:
            return self.raw_payload
        if not self.frame_path:
            why = "its table of contents names no frame (no frames[0].frame or picture.frameArray[0].frame)"
        elif "imageRef" not in self.frame:
            why = f"{self.frame_path} has no imageRef"
        else:
            why = (f"{self.frame_path}.imageRef {self.frame['imageRef']} is not among its "
                   f"{len(self.sections)} sections")
        counts: dict[str, int] = {}
        for s in self.unused_sections:
            counts[s["content"]] = counts.get(s["content"], 0) + 1
        held = ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))
        accel = ", ".join(self.accelerations())
        hint = f"; it holds {held} sections" if held else ""
        hint += f" ({accel}: a processed picture, not a raw capture)" if accel else ""
        raise LytroFormatError(f"{self.path}: no raw frame: {why}{hint}")

    def accelerations(self) -> list[str]:
        """The ``type`` of each processed-content entry (``picture.accelerationArray``)."""
        arr = _get_path(self.toc, "picture.accelerationArray") or []
        return [a["type"] for a in arr if isinstance(a, dict) and isinstance(a.get("type"), str)]

    def image_sections(self) -> list[dict]:
        """The sections holding images (JPEG/PNG/H.264/raw arrays), with declared representation."""
        return [s for s in self.describe() if s["content"] != "json" and s["kind"] == "LFC"]

    def describe(self) -> list[dict]:
        """One dict per section: index, kind, sha1, offset, length, TOC paths, content, role."""
        paths: dict[str, list[str]] = {}
        for p, sha in self.refs.items():
            paths.setdefault(sha.lower(), []).append(p)
        reps = _representations(self.toc)
        out = []
        for sec in self.sections:
            payload = self.data[sec.payload_offset:sec.payload_offset + min(sec.length, 16)]
            d = sec.to_dict()
            d.update(paths=paths.get(sec.sha1, []), content=_sniff(payload),
                     representation=reps.get(sec.sha1), role=self._role(sec))
            out.append(d)
        return out

    def _role(self, sec: Section) -> str | None:
        if sec is self.toc_section:
            return "toc"
        for key, role in (("metadataRef", "metadata"), ("privateMetadataRef", "privateMetadata"),
                          ("imageRef", "raw")):
            ref = self.frame.get(key)
            if isinstance(ref, str) and ref.lower() == sec.sha1:
                return role
        return None


def read_container(path: str | Path) -> LytroContainer:
    """Read and verify a Lytro LFP / LFR container.

    Parameters
    ----------
    path : str or Path
        The ``.lfp`` / ``.LFR`` file.

    Returns
    -------
    LytroContainer

    Raises
    ------
    LytroFormatError
        Wrong file magic; a section that is truncated (its index, offset, bytes expected and
        available), has an unknown magic or a malformed name, or whose SHA-1 does not match its
        payload; no or unparsable table of contents.
    """
    path = as_path(path)
    where = str(path)
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise FileNotFoundError(f"{where}: Lytro file not found") from None
    if size > MAX_CONTAINER_BYTES:  # refused before reading a byte (a sparse 100 GiB file too)
        raise LytroFormatError(f"{where}: file is {size / 1024**3:.1f} GiB, larger than any Lytro capture "
                               f"(at most {MAX_CONTAINER_BYTES / 1024**3:g} GiB read)")
    data = path.read_bytes()
    if len(data) < 16:
        raise LytroFormatError(f"{where}: truncated file header: 16 bytes expected, {len(data)} available")
    if data[:8] != FILE_MAGIC[:8]:
        raise LytroFormatError(f"{where}: not a Lytro LFP/LFR container: starts with {data[:8].hex(' ')}, "
                               f"expected {FILE_MAGIC[:8].hex(' ')}")
    if data[8:12] != FILE_MAGIC[8:12]:
        raise LytroFormatError(f"{where}: unsupported LFP version {data[8:12].hex(' ')} (expected 00 00 00 01)")
    pos = 16 + struct.unpack(">I", data[12:16])[0]
    sections: list[Section] = []
    while True:
        found = _NONZERO.search(data, pos)  # skip the zero padding between sections
        if found is None:
            break
        pos = found.start()
        sections.append(_read_section(data, pos, len(sections), where))
        last = sections[-1]
        pos = last.payload_offset + last.length
    return _resolve(path, data, sections)


def _read_section(data: bytes, pos: int, index: int, where: str) -> Section:
    at = f"{where}: section {index} at offset {pos}"
    avail = len(data) - pos
    if avail < 16:
        raise LytroFormatError(f"{at}: truncated section header: 16 bytes expected, {avail} available")
    magic = data[pos:pos + 12]
    kind = _KINDS.get(magic[:4])
    if kind is None or magic[4:] != LFM_MAGIC[4:]:
        raise LytroFormatError(f"{at}: not a section magic (\\x89LFM or \\x89LFC): found {magic.hex(' ')}")
    length = struct.unpack(">I", data[pos + 12:pos + 16])[0]
    if avail < HEADER:
        raise LytroFormatError(f"{at} ({kind}): truncated section header: {HEADER} bytes expected, "
                               f"{avail} available")
    name = data[pos + 16:pos + HEADER].split(b"\0", 1)[0].decode("ascii", "replace")
    if not _SHA1.match(name):
        raise LytroFormatError(f"{at} ({kind}): name field is not 'sha1-<40 hex digits>': {name!r}")
    start = pos + HEADER
    if len(data) - start < length:
        raise LytroFormatError(f"{at} ({kind} {name}): truncated payload: {length:,} bytes expected, "
                               f"{len(data) - start:,} available")
    digest = "sha1-" + hashlib.sha1(memoryview(data)[start:start + length]).hexdigest()
    if digest != name.lower():
        raise LytroFormatError(f"{at} ({kind}): sha1 mismatch: the header names {name}, the "
                               f"{length:,}-byte payload hashes to {digest}")
    return Section(index, kind, name.lower(), pos, start, length)


def _resolve(path: Path, data: bytes, sections: list[Section]) -> LytroContainer:
    tocs = [s for s in sections if s.kind == "LFM"]
    if not tocs:
        raise LytroFormatError(f"{path}: no LFM table of contents among its {len(sections)} sections")
    toc_sec = tocs[0]
    toc = _parse_json(data[toc_sec.payload_offset:toc_sec.payload_offset + toc_sec.length],
                      f"{path}: table of contents (section {toc_sec.index} at offset {toc_sec.offset})")
    if not isinstance(toc, dict):
        raise LytroFormatError(f"{path}: table of contents is not a JSON object")
    refs = dict(_walk_refs(toc, ""))
    by_sha1: dict[str, Section] = {}
    for s in sections:
        by_sha1.setdefault(s.sha1, s)
    missing = {p: r for p, r in refs.items() if r.lower() not in by_sha1 and "derivation" not in p.lower()}
    frame_path = next((p for p in ("frames[0].frame", "picture.frameArray[0].frame")
                       if isinstance(_get_path(toc, p), dict)), None)
    c = LytroContainer(path=path, data=data, sections=sections, toc=toc, toc_section=toc_sec,
                       refs=refs, missing_refs=missing, frame_path=frame_path, _by_sha1=by_sha1)
    for key, attr in (("metadataRef", "metadata"), ("privateMetadataRef", "private_metadata")):
        ref = c.frame.get(key)
        if isinstance(ref, str) and c.section(ref) is not None:
            setattr(c, attr, c.json_payload(ref))
    c.unused_sections = [d for d in c.describe() if d["role"] is None]
    return c


def _parse_json(payload: bytes, what: str) -> Any:
    try:
        doc = json.loads(payload.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise LytroFormatError(f"{what}: not valid JSON ({exc})") from None
    except RecursionError:
        raise LytroFormatError(f"{what}: JSON nested too deep to parse (expected at most "
                               f"{MAX_JSON_DEPTH} levels)") from None
    problem = json_depth_problem(doc)
    if problem:
        raise LytroFormatError(f"{what}: JSON {problem} (real Lytro metadata is < 10 deep)")
    return doc


def _walk_refs(node: Any, prefix: str):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _walk_refs(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _walk_refs(v, f"{prefix}[{i}]")
    elif isinstance(node, str) and _SHA1.match(node):
        yield prefix, node


def _get_path(doc: Any, path: str) -> Any:
    for part in re.findall(r"[^.\[\]]+|\[\d+\]", path):
        if part.startswith("["):
            i = int(part[1:-1])
            doc = doc[i] if isinstance(doc, list) and i < len(doc) else None
        else:
            doc = doc.get(part) if isinstance(doc, dict) else None
    return doc


def _representations(toc: dict) -> dict[str, str]:
    """sha1 → declared representation, from TOC dicts holding both a ref and ``representation``."""
    out: dict[str, str] = {}

    def visit(node):
        if isinstance(node, dict):
            rep = node.get("representation")
            for key in ("imageRef", "blockOfImagesRef"):
                if isinstance(rep, str) and isinstance(node.get(key), str):
                    out.setdefault(node[key].lower(), rep)
            for v in node.values():
                visit(v)
        elif isinstance(node, list):
            for v in node:
                visit(v)

    visit(toc)
    return out


def _sniff(head: bytes) -> str:
    if head.startswith(b"\xff\xd8\xff"):
        return "jpeg"
    if head.startswith(b"\x89PNG"):
        return "png"
    if head.startswith(b"\x00\x00\x00\x01") or head.startswith(b"\x00\x00\x01"):
        return "h264"
    if head.lstrip()[:1] in (b"{", b"["):
        return "json"
    return "binary"


__all__ = ["LytroContainer", "LytroFormatError", "Section", "read_container", "sha1_ref",
           "write_container", "write_lfr"]
