"""Lytro raw payloads: the raw format described by the metadata (bit packing: :mod:`.bitpack`).

:func:`raw_format` reads what a decoder needs from a frame's metadata JSON, accepting the
three shapes met in practice: the Illum picture metadata (``image.pixelFormat``,
``image.mosaic``, ``image.pixelPacking``), the white-image / F01 shape (``image.rawDetails.*``)
and a whole white-image ``.TXT`` document (``master.picture.frameArray[0].frame.metadata``).

Bayer pattern strings name the colours of the 2 × 2 sites ``(0,0) (0,1) (1,0) (1,1)``:
the Illum's ``tile "r,gr:gb,b"`` with upper-left pixel ``"gr"`` is ``"GRBG"``; the F01's
upper-left ``"b"`` is ``"BGGR"``. Per-channel values (black, white, white balance) are
returned both by Lytro channel name (``r, gr, gb, b``) and as 2 × 2 per-site lists.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import numpy as np

from lfgraph.model import (ATTR_RAW_BAYER, ATTR_RAW_BIT_DEPTH, ATTR_RAW_BLACK, ATTR_RAW_CCM,
                           ATTR_RAW_EXPOSURE_BIAS, ATTR_RAW_WHITE, ATTR_RAW_WHITE_BALANCE)
from lfgraph_plugins.lytro.bounds import MAX_IMAGE_SIDE
from lfgraph_plugins.lytro.bitpack import packed_size, unpack_raw
from lfgraph_plugins.lytro.errors import LytroFormatError

ILLUM_SHAPE = (5368, 7728)  # (rows, cols)
F01_SHAPE = (3280, 3280)

_CHANNEL_LETTER = {"r": "R", "gr": "G", "gb": "G", "b": "B"}
_LYTRO_CHANNELS = ("r", "gr", "gb", "b")


# --------------------------------------------------------------------------- metadata

def lookup(doc: Mapping[str, Any], paths: str | Iterable[str], *, what: str = "metadata",
           required: bool = True) -> Any:
    """Return the value at the first dotted key path present in ``doc``.

    Parameters
    ----------
    doc : mapping
        A JSON document.
    paths : str or iterable of str
        Dotted paths (``"image.pixelFormat.black"``) tried in order.
    what : str, keyword-only
        Name of the document for the error message.
    required : bool, keyword-only
        When False, return ``None`` instead of raising.

    Raises
    ------
    ValueError
        Naming every key path tried, when none is present and ``required``.
    """
    return _find(doc, paths, what=what, required=required)[1]


def _find(doc: Any, paths: str | Iterable[str], *, what: str, required: bool) -> tuple[str | None, Any]:
    """``(path, value)`` at the first dotted key path present in ``doc``; ``(None, None)`` if none."""
    paths = [paths] if isinstance(paths, str) else list(paths)
    for path in paths:
        node: Any = doc
        for key in path.split("."):
            if isinstance(node, Mapping) and key in node:
                node = node[key]
            else:
                break
        else:
            return path, node
    if required:
        tried = " or ".join(repr(p) for p in paths)
        raise LytroFormatError(f"{what}: missing required key {tried}")
    return None, None


def _whole(doc, paths, *, what: str, lo: int, hi: int, required: bool = True) -> int | None:
    """A whole number in ``lo…hi`` at one of ``paths`` (a float with no fraction is accepted)."""
    path, value = _find(doc, paths, what=what, required=required)
    if path is None:
        return None
    ok = (isinstance(value, int) and not isinstance(value, bool)) or (
        isinstance(value, float) and np.isfinite(value) and value.is_integer())
    if not ok or not lo <= int(value) <= hi:
        raise LytroFormatError(f"{what}: {path} is {_show(value)}, expected a whole number {lo}…{hi}")
    return int(value)


def _real(doc, paths, *, what: str, required: bool = False) -> float | None:
    """A finite number at one of ``paths``."""
    path, value = _find(doc, paths, what=what, required=required)
    if path is None:
        return None
    return _number(value, what=f"{what}: {path}")


def _number(value: Any, *, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise LytroFormatError(f"{what} is {_show(value)}, expected a finite number")
    return float(value)


def _show(value: Any) -> str:
    text = repr(value) if not isinstance(value, (dict, list)) else f"a JSON {'object' if isinstance(value, dict) else 'list'}"
    return text if len(text) <= 60 else text[:57] + "..."


def frame_metadata(doc: Mapping[str, Any]) -> tuple[dict, dict | None]:
    """Return ``(metadata, private_metadata)`` of a frame document.

    A white-image ``.TXT`` (``master.picture.frameArray[0].frame``) is unwrapped; any other
    document is taken as the frame metadata itself (private metadata ``None``).
    """
    if not isinstance(doc, Mapping):
        raise LytroFormatError(f"the frame metadata is {_show(doc)}, expected a JSON object")
    frames = lookup(doc, "master.picture.frameArray", required=False)
    if isinstance(frames, list) and frames and isinstance(frames[0], Mapping) and "frame" in frames[0]:
        frame = frames[0]["frame"]
        if not isinstance(frame, Mapping) or not isinstance(frame.get("metadata") or {}, Mapping):
            raise LytroFormatError("master.picture.frameArray[0].frame.metadata is not a JSON object")
        return dict(frame.get("metadata") or {}), frame.get("privateMetadata")
    return dict(doc), None


def bayer_pattern(tile: str, upper_left: str) -> tuple[str, list[list[str]]]:
    """Return ``(pattern, sites)`` for a Lytro mosaic ``tile`` and its ``upperLeftPixel``.

    ``sites`` gives the Lytro channel name (``r, gr, gb, b``) of the 2 × 2 sites starting at
    pixel (0, 0); ``pattern`` their colours (``"GRBG"``), or ``"mono"`` for a monochrome tile.
    """
    if tile.strip().lower() in ("monochrome", "mono"):
        return "mono", [["l", "l"], ["l", "l"]]
    rows = [[c.strip().lower() for c in row.split(",")] for row in tile.split(":")]
    names = sorted(c for row in rows for c in row)
    if len(rows) != 2 or any(len(r) != 2 for r in rows) or names != sorted(_LYTRO_CHANNELS):
        raise ValueError(f"mosaic tile {tile!r} is not a 2×2 Bayer tile of r, gr, gb, b")
    ul = upper_left.strip().lower()
    where = [(i, j) for i in range(2) for j in range(2) if rows[i][j] == ul]
    if not where:
        raise ValueError(f"mosaic upperLeftPixel {upper_left!r} is not in the tile {tile!r}")
    i0, j0 = where[0]
    sites = [[rows[(i0 + y) % 2][(j0 + x) % 2] for x in range(2)] for y in range(2)]
    return "".join(_CHANNEL_LETTER[c] for row in sites for c in row), sites


@dataclass(frozen=True)
class RawFormat:
    """What a decoder needs to interpret a Lytro raw frame (see :func:`raw_format`)."""

    width: int
    height: int
    bits: int
    endianness: str
    pattern: str                      # "GRBG", "BGGR", … or "mono"
    sites: list                       # 2×2 Lytro channel names per CFA site
    black: dict                       # per Lytro channel name
    white: dict
    white_balance: dict | None = None
    ccm: list | None = None           # 3×3, row-major
    exposure_bias: float | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the frame."""
        return self.height, self.width

    @property
    def payload_bytes(self) -> int:
        """Size of the packed payload."""
        return packed_size(self.width * self.height, self.bits)

    def per_site(self, values: Mapping[str, float]) -> list[list[float]]:
        """Map per-channel values (``r, gr, gb, b``) to a 2 × 2 per-site list."""
        return [[float(values[c]) for c in row] for row in self.sites]

    def to_attrs(self) -> dict:
        """Return the JSON-serialisable attrs shared by the raw readers."""
        attrs = {ATTR_RAW_BAYER: self.pattern, ATTR_RAW_BLACK: self.per_site(self.black),
                 ATTR_RAW_WHITE: self.per_site(self.white), ATTR_RAW_BIT_DEPTH: int(self.bits)}
        if self.white_balance is not None:
            attrs[ATTR_RAW_WHITE_BALANCE] = self.per_site(self.white_balance)
        if self.ccm is not None:
            attrs[ATTR_RAW_CCM] = self.ccm
        if self.exposure_bias is not None:
            attrs[ATTR_RAW_EXPOSURE_BIAS] = float(self.exposure_bias)
        return attrs


def raw_format(doc: Mapping[str, Any], *, what: str = "metadata") -> RawFormat:
    """Read the raw frame format from Lytro metadata JSON.

    Parameters
    ----------
    doc : mapping
        Frame metadata (Illum picture shape or ``image.rawDetails`` shape) or a whole
        white-image ``.TXT`` document.
    what : str, keyword-only
        Name of the document for error messages.

    Returns
    -------
    RawFormat

    Raises
    ------
    ValueError
        Naming the key path of a missing required key (size, packing, mosaic, black, white).
    """
    try:
        md, _ = frame_metadata(doc)
    except LytroFormatError as exc:
        raise LytroFormatError(f"{what}: {exc}") from None
    width = _whole(md, ("image.width", "devices.sensor.pixelWidth"), what=what, lo=1, hi=MAX_IMAGE_SIDE)
    height = _whole(md, ("image.height", "devices.sensor.pixelHeight"), what=what, lo=1, hi=MAX_IMAGE_SIDE)
    bits_path, _ = _find(md, ("image.pixelPacking.bitsPerPixel", "image.rawDetails.pixelPacking.bitsPerPixel",
                              "devices.sensor.bitsPerPixel"), what=what, required=True)
    bits = _whole(md, bits_path, what=what, lo=1, hi=32)
    if bits not in (10, 12, 16):
        raise LytroFormatError(f"{what}: {bits_path} is {bits}, expected 10, 12 or 16 bits per pixel")
    endian_path, endian = _find(md, ("image.pixelPacking.endianness", "image.rawDetails.pixelPacking.endianness"),
                                what=what, required=False)
    if endian is None:
        endian = "big" if bits == 12 else "little"
    elif endian not in ("big", "little"):
        raise LytroFormatError(f"{what}: {endian_path} is {_show(endian)}, expected 'big' or 'little'")
    mosaic_path, mosaic = _find(md, ("image.mosaic", "image.rawDetails.mosaic", "devices.sensor.mosaic"),
                                what=what, required=True)
    if not isinstance(mosaic, Mapping):
        raise LytroFormatError(f"{what}: {mosaic_path} is {_show(mosaic)}, expected an object with tile and upperLeftPixel")
    tile = lookup(mosaic, "tile", what=f"{what} {mosaic_path}")
    upper_left = lookup(mosaic, "upperLeftPixel", what=f"{what} {mosaic_path}")
    if not isinstance(tile, str) or not isinstance(upper_left, str):
        raise LytroFormatError(f"{what}: {mosaic_path}.tile / upperLeftPixel are {_show(tile)} / {_show(upper_left)}, "
                               "expected strings such as 'r,gr:gb,b' and 'gr'")
    try:
        pattern, sites = bayer_pattern(tile, upper_left)
    except ValueError as exc:
        raise LytroFormatError(f"{what}: {mosaic_path}: {exc}") from None
    channels = ("l",) if pattern == "mono" else _LYTRO_CHANNELS
    levels = {}
    for name in ("black", "white"):
        path, value = _find(md, (f"image.pixelFormat.{name}", f"image.rawDetails.pixelFormat.{name}"),
                            what=what, required=True)
        levels[name] = _per_channel(value, channels, what=f"{what}: {path}")
    wb_path, wb = _find(md, ("algorithms.awb.computed.gain", "image.color.whiteBalanceGain"), what=what,
                        required=False)
    ccm_path, ccm = _find(md, ("image.color.ccm", "image.color.ccmRgbToSrgbArray"), what=what, required=False)
    if ccm is not None:
        if not isinstance(ccm, list) or len(ccm) != 9:
            raise LytroFormatError(f"{what}: {ccm_path} is {_show(ccm)}, expected a list of 9 numbers (3×3 row-major)")
        ccm = np.array([_number(c, what=f"{what}: {ccm_path}[{i}]") for i, c in enumerate(ccm)]).reshape(3, 3).tolist()
    bias = _real(md, "image.modulationExposureBias", what=what)
    return RawFormat(width=width, height=height, bits=bits, endianness=str(endian), pattern=pattern,
                     sites=sites, black=levels["black"], white=levels["white"],
                     white_balance=None if wb is None else _per_channel(wb, channels, what=f"{what}: {wb_path}"),
                     ccm=ccm, exposure_bias=bias)


def _per_channel(value: Any, channels: tuple[str, ...], *, what: str) -> dict:
    if isinstance(value, Mapping):
        missing = [c for c in channels if c not in value]
        if missing:
            raise LytroFormatError(f"{what}: missing required key(s) {', '.join(missing)}")
        return {c: _number(value[c], what=f"{what}.{c}") for c in channels}
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return {c: _number(value, what=what) for c in channels}
    raise LytroFormatError(f"{what} is {_show(value)}, expected a number or a per-channel mapping {{r, gr, gb, b}}")


def decode_payload(payload, doc: Mapping[str, Any], *, what: str = "raw payload") -> tuple[np.ndarray, RawFormat]:
    """Unpack ``payload`` with the format :func:`raw_format` reads from ``doc``."""
    fmt = raw_format(doc, what=f"{what} metadata")
    image = unpack_raw(payload, width=fmt.width, height=fmt.height, bits=fmt.bits,
                       endianness=fmt.endianness, what=what)
    return image, fmt
