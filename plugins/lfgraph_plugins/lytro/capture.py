"""Kernel of the ``lytro-lfr`` reader: a Lytro capture (Illum ``.LFR`` / F01 raw ``.lfp``) as a
raw dataset, optionally with its white image from a white-image database.

Output (see :mod:`lfgraph_plugins.readers.raw_images` for the shared raw-dataset attrs):
``raw`` uint16 ``(row, col)`` unpacked from ``frame.imageRef`` with the packing, mosaic and
levels of ``frame.metadataRef``; attrs add ``camera`` (make, model, firmware, serial),
``lens`` (zoomStep, focusStep, focalLength, fNumber), ``camera_metadata`` /
``private_metadata`` (JSON strings), ``container`` (section count and the sections not
interpreted) and ``lenslet_hint`` (:func:`lenslet_hint`). With ``white_images``, variable ``white`` ``(row, col)`` is the white image the
database selects (serial → nearest zoomStep → nearest focusStep); its attrs describe it and
``white_image`` in the dataset attrs names it.
"""

from __future__ import annotations

import json
from pathlib import Path

import xarray as xr

from lfgraph.model import (ATTR_CAMERA, ATTR_RAW_CAMERA_METADATA, ATTR_RAW_DRIVER, ATTR_RAW_LENSLET_HINT,
                           ATTR_RAW_SOURCE_FILE, ATTR_RAW_WHITE_IMAGE, WHITE_VAR)
from lfgraph_plugins.lytro.container import LytroContainer, LytroFormatError, read_container
from lfgraph_plugins.readers.raw_images import raw_dataset
from lfgraph_plugins.lytro.raw import _real, decode_payload, lookup
from lfgraph_plugins.lytro.white_db import WhiteEntry, capture_keys, load_white_image, select_white_image


def select_white_for(container: LytroContainer, folder: str | Path) -> WhiteEntry:
    """Return the database entry matching a capture's serial, zoom and focus steps."""
    if container.metadata is None:
        raise LytroFormatError(f"{container.path}: no frame metadata section, cannot choose a white image")
    serial, zoom, focus = capture_keys(container.metadata, container.private_metadata, what=str(container.path))
    return select_white_image(folder, serial=serial, zoom_step=zoom, focus_step=focus)


def load_lfr(path: str | Path, *, white_images: str | Path | None = None) -> xr.Dataset:
    """Read a Lytro capture's raw frame (and its white image) as a raw dataset.

    Parameters
    ----------
    path : str or Path
        An Illum ``.LFR`` or an F01 raw ``.lfp``.
    white_images : str or Path, keyword-only, optional
        A white-image folder (see :mod:`lfgraph_plugins.lytro.white_db`).

    Raises
    ------
    LytroFormatError
        (an :class:`lfgraph.errors.InputError`) for every problem of the file: container errors,
        no raw frame / no metadata, a missing or mistyped metadata key (named by key path, with
        what was expected), a raw payload of the wrong size, no matching white image.
    FileNotFoundError
        The file is missing.
    """
    try:
        return _load_lfr(path, white_images=white_images)
    except (LytroFormatError, FileNotFoundError):
        raise
    except (ValueError, TypeError, KeyError, IndexError, AttributeError, RecursionError, OverflowError) as exc:
        # a case the checks above did not foresee still names the file
        raise LytroFormatError(f"{path}: cannot read this Lytro capture: {type(exc).__name__}: {exc}") from exc


def _load_lfr(path, *, white_images) -> xr.Dataset:
    c = read_container(path)
    payload = c.require_raw()
    if c.metadata is None:
        raise LytroFormatError(f"{path}: the frame's metadataRef section is missing: cannot unpack the raw frame")
    raw, fmt = decode_payload(payload, c.metadata, what=f"{path}: raw image")
    md, pm = c.metadata, c.private_metadata or {}
    camera = {k: lookup(md, f"camera.{k}", required=False) for k in ("make", "model", "firmware")}
    camera["serial"] = lookup(pm, "camera.serialNumber", required=False)
    lens = {k: lookup(md, f"devices.lens.{k}", required=False)
            for k in ("zoomStep", "focusStep", "focalLength", "fNumber")}
    unused = [{k: s[k] for k in ("index", "sha1", "length", "paths", "content")} for s in c.unused_sections]
    attrs = {ATTR_RAW_DRIVER: "lytro-lfr", ATTR_RAW_SOURCE_FILE: str(path), **fmt.to_attrs(),
             ATTR_CAMERA: {k: v for k, v in camera.items() if v is not None},
             "lens": {k: v for k, v in lens.items() if v is not None},
             ATTR_RAW_CAMERA_METADATA: json.dumps(md), "private_metadata": json.dumps(pm),
             "container": {"sections": len(c.sections), "unused_sections": unused}}
    hint = lenslet_hint(md, what=f"{path}: metadata")
    if hint:
        attrs[ATTR_RAW_LENSLET_HINT] = hint
    frames = {}
    if white_images is not None:
        entry = select_white_for(c, white_images)
        white, wattrs = load_white_image(entry, shape=raw.shape)
        frames[WHITE_VAR] = (white, wattrs)
        attrs[ATTR_RAW_WHITE_IMAGE] = {k: wattrs[k] for k in ("file", "serial", "zoomStep", "focusStep")}
    return raw_dataset(raw, attrs, frames=frames)


def lenslet_hint(metadata: dict, *, what: str = "metadata") -> dict:
    """Approximate lenslet grid from the metadata: ``{kind, pitch (px), rotation (rad)}`` or ``{}``.

    ``pitch = devices.mla.lensPitch / devices.sensor.pixelPitch`` (≈ 14.29 px on the Illum);
    ``kind`` is ``"hex"`` for a ``hex…`` tiling, else ``"square"``. Decode's grid estimation
    reads it as the ``lenslet_hint`` attr.
    """
    lens_pitch = _real(metadata, "devices.mla.lensPitch", what=what)
    pixel_pitch = _real(metadata, "devices.sensor.pixelPitch", what=what)
    if not lens_pitch or not pixel_pitch:
        return {}
    tiling = str(lookup(metadata, "devices.mla.tiling", required=False) or "")
    hint = {"kind": "hex" if tiling.lower().startswith("hex") else "square",
            "pitch": lens_pitch / pixel_pitch}
    rotation = _real(metadata, "devices.mla.rotation", what=what)
    if rotation is not None:
        hint["rotation"] = rotation
    return hint
