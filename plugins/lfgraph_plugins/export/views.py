"""Kernel: every view of a light field as an image file named by its row and column.

``png``: 8-bit sRGB (IEC 61966-2-1 curve, :func:`~.png.write_png`); ``tiff``: 16-bit linear
(``round(clip(x, 0, 1) · 65535)``, RGB or mono, written by tifffile). Names follow
:data:`~lfgraph_plugins.export.names.VIEW_FILE_STEM` (``view_{row:02d}_{col:02d}``, 0-based along ``u`` / ``v``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfgraph_plugins.export.names import view_file_stem
from lfgraph_plugins.export.png import encode, write_png

VIEW_FORMATS = ("png", "tiff")


def write_tiff16(path: Path, image: np.ndarray, *, exposure: float = 1.0) -> Path:
    """Write a linear ``(y, x[, channel])`` image as a 16-bit linear TIFF."""
    import tifffile

    data = encode(image, transfer="linear", exposure=exposure, bit_depth=16)
    if data.ndim == 3 and data.shape[2] == 1:
        data = data[..., 0]
    tifffile.imwrite(path, np.ascontiguousarray(data), photometric="rgb" if data.ndim == 3 else "minisblack")
    return path


def write_views(folder: Path, lf: np.ndarray, *, fmt: str = "png", exposure: float = 1.0) -> list[str]:
    """Write view ``(row, col)`` of ``lf`` ``(u, v, y, x, channel)`` to ``folder/view_RR_CC.EXT``.

    Parameters
    ----------
    folder : Path
        Created if missing.
    lf : numpy.ndarray
        Linear light field.
    fmt : {"png", "tiff"}, keyword-only
        8-bit sRGB PNG or 16-bit linear TIFF.
    exposure : float, keyword-only
        Multiplier before clipping to [0, 1].

    Returns
    -------
    list of str
        The file names, row-major.
    """
    if fmt not in VIEW_FORMATS:
        raise ValueError(f"unknown view format {fmt!r} (choose from {list(VIEW_FORMATS)})")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    names = []
    for row in range(lf.shape[0]):
        for col in range(lf.shape[1]):
            name = f"{view_file_stem(row, col)}.{'png' if fmt == 'png' else 'tif'}"
            if fmt == "png":
                write_png(folder / name, lf[row, col], transfer="srgb", exposure=exposure, bit_depth=8)
            else:
                write_tiff16(folder / name, lf[row, col], exposure=exposure)
            names.append(name)
    return names
