"""Low-level Lytro container pieces: magics, section names (sha1) and the generic writer.

See :mod:`lfgraph_plugins.lytro.container` for the layout; this module has no dependency on
the reader so both :mod:`~lfgraph_plugins.lytro.container` and
:mod:`~lfgraph_plugins.lytro.illum_lfr` build on it.
"""

from __future__ import annotations

import hashlib
import json
import struct
from pathlib import Path
from typing import Mapping, Sequence

FILE_MAGIC = b"\x89LFP\r\n\x1a\n\x00\x00\x00\x01"
LFM_MAGIC = b"\x89LFM\r\n\x1a\n\x00\x00\x00\x00"
LFC_MAGIC = b"\x89LFC\r\n\x1a\n\x00\x00\x00\x00"
NAME_FIELD = 80  # "sha1-" + 40 hex digits + 35 zero bytes
HEADER = 16 + NAME_FIELD
ALIGN = 16
#: The frame refs a real Illum LFR names, in the camera's TOC.
ILLUM_FRAME_REFS = ("metadataRef", "privateMetadataRef", "imageRef", "aberrationCorrectionRef",
                    "aberrationCorrectionMetadataRef", "hotPixelRef", "exposureHistogramRef",
                    "geometryCorrectionRef", "reconstructionFilterRef", "reconstructionFilterMetadataRef")
ILLUM_TOC_SCHEMA = "http://schema.lytro.com/lfp/picture/2.1.4/picture_schema.json"
ILLUM_CONTENT_SECTIONS = 11  # 10 frame refs + 1 thumbnail; imageio's reader expects exactly this


def sha1_ref(payload: bytes) -> str:
    """Return the Lytro section name of ``payload``: ``"sha1-<40 lowercase hex>"``."""
    return "sha1-" + hashlib.sha1(payload).hexdigest()


def encode_payload(payload: bytes | str | Mapping | list) -> bytes:
    """Return section bytes: bytes as given, str as UTF-8, anything else as ASCII JSON."""
    if isinstance(payload, (bytes, bytearray, memoryview)):
        return bytes(payload)
    if isinstance(payload, str):
        return payload.encode("utf-8")
    return json.dumps(payload, indent="\t", separators=(",", " : ")).encode("ascii")


def section_bytes(magic: bytes, payload: bytes) -> bytes:
    name = sha1_ref(payload).encode("ascii")
    head = magic + struct.pack(">I", len(payload)) + name + b"\0" * (NAME_FIELD - len(name))
    pad = -(len(head) + len(payload)) % ALIGN
    return head + payload + b"\0" * pad


def write_container(path: str | Path, toc: Mapping | bytes, payloads: Sequence[bytes | str | Mapping],
                    *, toc_index: int = 0) -> list[str]:
    """Write a container with a TOC and content sections, in the given order.

    Parameters
    ----------
    path : str or Path
        Output file.
    toc : mapping or bytes
        The LFM JSON (encoded as ASCII JSON) or its bytes. Name sections by :func:`sha1_ref`.
    payloads : sequence
        LFC payloads in file order: bytes, str (UTF-8) or JSON-able mappings / lists.
    toc_index : int, keyword-only
        Position of the LFM among the sections: 0 (first, as the F01 writes) … ``len(payloads)``
        (last, as the Illum writes).

    Returns
    -------
    list of str
        The sha1 names of ``payloads``, in order.
    """
    encoded = [encode_payload(p) for p in payloads]
    if not 0 <= toc_index <= len(encoded):
        raise ValueError(f"toc_index {toc_index} is outside 0…{len(encoded)}")
    parts = [section_bytes(LFC_MAGIC, p) for p in encoded]
    parts.insert(toc_index, section_bytes(LFM_MAGIC, encode_payload(toc)))
    Path(path).write_bytes(FILE_MAGIC + b"\0\0\0\0" + b"".join(parts))
    return [sha1_ref(p) for p in encoded]
