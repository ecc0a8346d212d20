"""Raw datasets from generic cameras: plain lenslet images and LibRaw-readable raw files.

(Moved from ``lfgraph_plugins.readers.raw_images``: nothing here is Lytro-specific, and the lenslet
decoder's generic camera reads through it, so it sits below both.)

Every raw reader of this package returns the same dataset shape (``lfgraph.model`` raw
convention): variable ``raw`` with dims ``("row", "col")``, integers as stored, optional
``white`` / ``dark`` frames of the same dims, and attrs

* ``bayer_pattern`` — ``"RGGB" | "GRBG" | "GBRG" | "BGGR"`` (colours of the 2 × 2 sites from
  pixel (0, 0)) or ``"mono"``;
* ``black``, ``white`` — 2 × 2 per-site levels (lists), ``bit_depth`` — int;
* optionally ``white_balance`` (2 × 2 per-site gains) and ``ccm`` (3 × 3);
* ``camera`` (a small dict), ``camera_metadata`` (the full metadata as a JSON string),
  ``source_file``, ``driver``.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import xarray as xr

from lfgraph.core.objectpath import ObjectPath, as_path
from lfgraph.model import (ATTR_CAMERA, ATTR_RAW_BAYER, ATTR_RAW_BIT_DEPTH, ATTR_RAW_BLACK,
                           ATTR_RAW_CAMERA_METADATA, ATTR_RAW_DRIVER, ATTR_RAW_SOURCE_FILE, ATTR_RAW_WHITE,
                           ATTR_RAW_WHITE_BALANCE, DARK_VAR, RAW_DIMS, RAW_VAR, WHITE_VAR, json_attr)

def read_plain_image(path: str | Path) -> np.ndarray:
    """Read a PNG / TIFF / JPEG as stored (2-D, or 3-D with channels last)."""
    import cv2

    path = as_path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    remote = isinstance(path, ObjectPath)
    if path.suffix.lower() in (".tif", ".tiff"):
        import tifffile

        try:
            image = tifffile.imread(io.BytesIO(path.read_bytes()) if remote else path)
        except Exception as exc:  # noqa: BLE001 - any decoder failure is a bad file
            raise ValueError(f"{path}: cannot decode TIFF ({exc})") from None
    else:
        image = (cv2.imdecode(np.frombuffer(path.read_bytes(), np.uint8), cv2.IMREAD_UNCHANGED) if remote
                 else cv2.imread(str(path), cv2.IMREAD_UNCHANGED))
        if image is None:
            raise ValueError(f"{path}: cannot decode image (truncated or corrupt)")
        if image.ndim == 3 and image.shape[2] in (3, 4):  # OpenCV's BGR(A) → RGB
            image = cv2.cvtColor(image, cv2.COLOR_BGR2RGB if image.shape[2] == 3 else cv2.COLOR_BGRA2RGB)
    return np.ascontiguousarray(image)


PATTERNS = ("RGGB", "GRBG", "GBRG", "BGGR")


def raw_dataset(raw: np.ndarray, attrs: dict, *,
                frames: dict[str, tuple[np.ndarray, dict]] | None = None) -> xr.Dataset:
    """Wrap a ``(row, col)`` mosaic (and optional same-size frames) as a raw dataset."""
    data = {RAW_VAR: (RAW_DIMS, raw)}
    for name, (frame, _) in (frames or {}).items():
        data[name] = (RAW_DIMS, frame)
    ds = xr.Dataset(data, attrs=json_attr(attrs))
    for name, (_, fattrs) in (frames or {}).items():
        ds[name].attrs = json_attr(fattrs)
    return ds


def per_site(value: float | Sequence, *, what: str) -> list[list[float]]:
    """A 2 × 2 per-site list from a number, 4 values (site order) or a 2 × 2 list."""
    arr = np.asarray(value, dtype=float)
    if arr.size == 1:
        arr = np.full((2, 2), float(arr.reshape(-1)[0]))
    elif arr.size == 4:
        arr = arr.reshape(2, 2)
    else:
        raise ValueError(f"{what}: expected one value, 4 values or a 2×2 list, got {value!r}")
    return arr.tolist()


def _mosaic_image(path: Path, *, to_gray: bool, what: str) -> np.ndarray:
    image = read_plain_image(path)
    if image.dtype.kind not in "ui":
        raise ValueError(f"{path}: {what} holds {image.dtype} pixels; the raw reader expects integers "
                         "(8- or 16-bit) as stored by the sensor")
    if image.ndim == 3:
        if image.shape[2] == 1 or (image.shape[2] >= 3 and all(
                np.array_equal(image[..., 0], image[..., c]) for c in (1, 2))):
            image = image[..., 0]
        elif to_gray and image.shape[2] in (3, 4):
            rgb = image[..., :3].astype(np.float64)
            gray = rgb @ np.array([0.299, 0.587, 0.114])
            image = np.clip(np.rint(gray), 0, np.iinfo(image.dtype).max).astype(image.dtype)
        else:
            raise ValueError(f"{path}: {what} has {image.shape[2]} channels; a raw lenslet image is one "
                             "mosaic channel (set to_gray: true to convert an RGB image)")
    if image.ndim != 2:
        raise ValueError(f"{path}: {what} has shape {image.shape}, expected a 2-D image")
    return image


def load_raw_image(path: str | Path, *, white: str | Path | None = None, dark: str | Path | None = None,
                   bayer: str = "mono", black_level: Any = None, white_level: Any = None,
                   bit_depth: int | None = None, to_gray: bool = False) -> xr.Dataset:
    """Read a plain PNG / TIFF / JPEG lenslet image, with optional white and dark frames.

    Parameters
    ----------
    path : str or Path
        The raw lenslet image (one channel; the Bayer mosaic, if any, still in it).
    white, dark : str or Path, keyword-only, optional
        White (flat-field) and dark frames of the same size.
    bayer : str, keyword-only
        ``"mono"`` or the pattern of the 2 × 2 sites from pixel (0, 0), e.g. ``"GRBG"``.
    black_level, white_level : number, 4 values or 2 × 2 list, keyword-only, optional
        Levels; defaults 0 and ``2**bit_depth − 1``.
    bit_depth : int, keyword-only, optional
        Significant bits; default the storage (8 or 16).
    to_gray : bool, keyword-only
        Convert an RGB image to one channel (BT.601 luma) instead of refusing it.

    Returns
    -------
    xarray.Dataset
        ``raw`` (and ``white`` / ``dark``) with dims ``(row, col)``; attrs as in the module docstring.
    """
    path = as_path(path)
    pattern = bayer if bayer == "mono" else bayer.upper()
    if pattern != "mono" and pattern not in PATTERNS:
        raise ValueError(f"bayer pattern {bayer!r} is not one of mono, {', '.join(PATTERNS)}")
    raw = _mosaic_image(path, to_gray=to_gray, what="raw image")
    bits = int(bit_depth) if bit_depth else 8 * raw.dtype.itemsize
    if not 1 <= bits <= 8 * raw.dtype.itemsize:
        raise ValueError(f"{path}: bit_depth {bits} does not fit its {raw.dtype} pixels")
    frames = {}
    for name, frame_path in ((WHITE_VAR, white), (DARK_VAR, dark)):
        if frame_path is None:
            continue
        frame = _mosaic_image(as_path(frame_path), to_gray=to_gray, what=f"{name} frame")
        if frame.shape != raw.shape:
            raise ValueError(f"{name} frame {frame_path} is {frame.shape[0]}×{frame.shape[1]} (rows×cols) but "
                             f"the raw image {path} is {raw.shape[0]}×{raw.shape[1]}")
        frames[name] = (frame, {"file": str(frame_path)})
    args = {"bayer": pattern, "black_level": black_level, "white_level": white_level, "bit_depth": bits}
    attrs = {
        ATTR_RAW_DRIVER: "raw-image", ATTR_RAW_SOURCE_FILE: str(path), ATTR_RAW_BAYER: pattern,
        ATTR_RAW_BLACK: per_site(0 if black_level is None else black_level, what="black_level"),
        ATTR_RAW_WHITE: per_site((1 << bits) - 1 if white_level is None else white_level, what="white_level"),
        ATTR_RAW_BIT_DEPTH: bits, ATTR_CAMERA: {"driver": "raw-image"},
        ATTR_RAW_CAMERA_METADATA: json.dumps(json_attr(args)),
    }
    return raw_dataset(raw, attrs, frames=frames)


def load_rawpy(path: str | Path) -> xr.Dataset:
    """Read a camera raw file LibRaw opens (DNG, CR2, NEF …) as its Bayer mosaic.

    Returns
    -------
    xarray.Dataset
        ``raw`` = LibRaw's ``raw_image_visible`` (uint16, dims ``(row, col)``); attrs
        ``bayer_pattern`` (from the visible area's colour indices and ``color_desc``), per-site
        ``black`` (``black_level_per_channel``), ``white`` (``white_level``), ``bit_depth``,
        ``white_balance`` (``camera_whitebalance``) and LibRaw's colour data in ``camera_metadata``.

    Raises
    ------
    ValueError
        When LibRaw cannot open the file, or it is not a 2 × 2 RGB Bayer mosaic (X-Trans, Foveon,
        linear DNG …).
    """
    import rawpy

    path = as_path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        handle = rawpy.imread(io.BytesIO(path.read_bytes()) if isinstance(path, ObjectPath) else str(path))
    except Exception as exc:  # noqa: BLE001 - LibRaw's errors are many classes
        raise ValueError(f"{path}: LibRaw cannot open it ({type(exc).__name__}: {exc})") from None
    with handle as r:
        if r.raw_pattern is None or r.raw_image_visible.ndim != 2:
            raise ValueError(f"{path}: not a Bayer mosaic (LibRaw gives no CFA pattern)")
        if r.raw_pattern.shape != (2, 2):
            raise ValueError(f"{path}: CFA pattern is {r.raw_pattern.shape[0]}×{r.raw_pattern.shape[1]} "
                             "(X-Trans?); only 2×2 Bayer mosaics are supported")
        desc = r.color_desc.decode("ascii")
        sites = np.asarray(r.raw_colors_visible[:2, :2])
        pattern = "".join(desc[i] for i in sites.reshape(-1))
        if sorted(pattern) != sorted("RGGB"):
            raise ValueError(f"{path}: CFA colours {pattern!r} (from {desc!r}) are not an RGB Bayer pattern")
        raw = np.array(r.raw_image_visible, dtype=np.uint16)
        black = np.asarray(r.black_level_per_channel, dtype=float)[sites]
        wb = np.asarray(r.camera_whitebalance, dtype=float)
        if wb.size == 4 and wb[3] == 0:
            wb[3] = wb[1]
        white = int(r.white_level)
        meta = {"color_desc": desc, "raw_pattern": r.raw_pattern, "black_level_per_channel": r.black_level_per_channel,
                "white_level": white, "camera_whitebalance": r.camera_whitebalance,
                "daylight_whitebalance": r.daylight_whitebalance, "rgb_xyz_matrix": r.rgb_xyz_matrix,
                "num_colors": r.num_colors, "sizes": dict(r.sizes._asdict())}
    attrs = {
        ATTR_RAW_DRIVER: "rawpy", ATTR_RAW_SOURCE_FILE: str(path), ATTR_RAW_BAYER: pattern,
        ATTR_RAW_BLACK: black.tolist(), ATTR_RAW_WHITE: per_site(white, what="white_level"),
        ATTR_RAW_BIT_DEPTH: max(1, white.bit_length()), ATTR_CAMERA: {"driver": "rawpy", "color_desc": desc},
        ATTR_RAW_CAMERA_METADATA: json.dumps(json_attr(meta)),
    }
    if wb.size == 4 and np.all(wb[:3] > 0):
        attrs[ATTR_RAW_WHITE_BALANCE] = wb[sites].tolist()
    return raw_dataset(raw, attrs)
