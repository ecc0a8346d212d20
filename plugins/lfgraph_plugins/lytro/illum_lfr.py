"""Writing an Illum-layout ``.LFR`` (the camera's section order and TOC shape).

The camera writes 11 LFC sections — the 10 frame refs of ``frames[0].frame``
(:data:`~lfgraph_plugins.lytro.sections.ILLUM_FRAME_REFS`) and one thumbnail JPEG — and then
the LFM table of contents::

    {"derivations": [], "views": [], "schema": ".../picture/2.1.4/picture_schema.json",
     "annotations": [], "thumbnails": [{"width", "height", "imageRef", "colorSpace", "representation"}],
     "frames": [{"assignedProperties": {}, "accelerations": [], "frame": {"metadataRef": …, …}}],
     "generators": [...]}

:func:`write_lfr` writes that layout from a metadata dict and a raw mosaic; imageio's
``lytro-lfr`` reader (which expects exactly 11 LFC sections, then the LFM) accepts its files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from lfgraph_plugins.lytro.sections import (ILLUM_CONTENT_SECTIONS, ILLUM_TOC_SCHEMA, encode_payload,
                                            sha1_ref, write_container)
from lfgraph_plugins.lytro.bitpack import pack_raw, unpack_raw
from lfgraph_plugins.lytro.raw import raw_format


def write_lfr(path: str | Path, *, metadata: dict, raw, private_metadata: dict | None = None,
              extra_sections: Iterable[tuple[str, bytes | Mapping]] = (), thumbnail: bytes | None = None,
              pad_for_imageio: bool = True) -> dict:
    """Write an Illum-layout LFR: 11 LFC sections (metadata, private metadata, raw, thumbnail, …)
    then the LFM table of contents shaped like the camera's.

    Parameters
    ----------
    path : str or Path
        Output ``.LFR`` file.
    metadata : dict
        Frame metadata JSON (e.g. :func:`lfgraph_plugins.lytro.illum_metadata.illum_picture_metadata`);
        it must give size, packing, mosaic and levels (see :func:`raw.raw_format`).
    raw : bytes or numpy.ndarray
        The packed payload, or a 2-D integer mosaic packed here at the metadata's bit depth.
    private_metadata : dict, optional
        Private metadata JSON (camera serial …); ``{}`` when omitted.
    extra_sections : iterable of (ref_name, payload), keyword-only
        More frame sections (e.g. ``("hotPixelRef", b"…")``), named in ``frames[0].frame``.
    thumbnail : bytes, optional
        A JPEG for ``thumbnails[0]``; by default a grey preview of the raw (≤ 704 px wide).
    pad_for_imageio : bool, keyword-only
        imageio's reader expects exactly 11 LFC sections before the LFM (as the camera writes).
        When fewer are given, add small JSON sections named under the TOC key
        ``lfgraphPadding`` (readers ignore them; :func:`read_container` lists them as unused).

    Returns
    -------
    dict
        The table of contents written.
    """
    fmt = raw_format(metadata, what=f"{path}: metadata")
    if not isinstance(raw, (bytes, bytearray, memoryview)):
        if tuple(raw.shape) != fmt.shape:
            raise ValueError(f"{path}: raw mosaic is {raw.shape[0]}×{raw.shape[1]} (rows×cols) but the "
                             f"metadata says {fmt.height}×{fmt.width}")
        mosaic, raw = raw, pack_raw(raw, bits=fmt.bits, endianness=fmt.endianness)
    else:
        mosaic, raw = None, bytes(raw)
        if len(raw) != fmt.payload_bytes:
            raise ValueError(f"{path}: raw payload is {len(raw):,} bytes but a {fmt.width}×{fmt.height} "
                             f"frame at {fmt.bits} bits needs {fmt.payload_bytes:,} bytes")
    if thumbnail is None:
        thumbnail, (tw, th) = _thumbnail(raw if mosaic is None else mosaic, fmt)
    else:
        tw, th = _jpeg_size(thumbnail)
    named = [("metadataRef", encode_payload(metadata)), ("privateMetadataRef", encode_payload(private_metadata or {})),
             ("imageRef", raw)]
    named += [(str(k), encode_payload(v)) for k, v in extra_sections]
    keys = [k for k, _ in named]
    if len(set(keys)) != len(keys):
        raise ValueError(f"{path}: duplicate frame refs in extra_sections: {sorted(keys)}")
    payloads = [p for _, p in named] + [thumbnail]
    padding = []
    while pad_for_imageio and len(payloads) + len(padding) < ILLUM_CONTENT_SECTIONS:
        padding.append(encode_payload({"generator": "lfgraph", "padding": len(padding),
                                "note": "filler section so the file has 11 content sections"}))
    toc = {"derivations": [], "views": [], "schema": ILLUM_TOC_SCHEMA, "annotations": [],
           "thumbnails": [{"width": tw, "height": th, "imageRef": sha1_ref(thumbnail),
                           "colorSpace": "sRGB", "representation": "jpeg"}],
           "frames": [{"assignedProperties": {}, "accelerations": [],
                       "frame": {k: sha1_ref(p) for k, p in named}}],
           "generators": ["lfgraph"]}
    if padding:
        toc["lfgraphPadding"] = [sha1_ref(p) for p in padding]
    write_container(path, toc, payloads + padding, toc_index=len(payloads) + len(padding))
    return toc


def _thumbnail(raw, fmt) -> tuple[bytes, tuple[int, int]]:
    import cv2

    if isinstance(raw, bytes):
        raw = unpack_raw(raw, width=fmt.width, height=fmt.height, bits=fmt.bits, endianness=fmt.endianness)
    black, white = min(fmt.black.values()), max(fmt.white.values())
    img = np.clip((raw.astype(np.float32) - black) / max(white - black, 1.0), 0, 1)
    scale = min(1.0, 704.0 / raw.shape[1])
    size = (max(1, round(raw.shape[1] * scale)), max(1, round(raw.shape[0] * scale)))
    img = cv2.resize(img, size, interpolation=cv2.INTER_AREA) if scale < 1 else img
    ok, buf = cv2.imencode(".jpg", (np.sqrt(img) * 255 + 0.5).astype(np.uint8))
    if not ok:
        raise ValueError("cannot encode the LFR thumbnail as JPEG")
    return buf.tobytes(), size


def _jpeg_size(jpeg: bytes) -> tuple[int, int]:
    import cv2

    img = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError("thumbnail: cannot decode the given bytes as an image (JPEG expected)")
    return img.shape[1], img.shape[0]
