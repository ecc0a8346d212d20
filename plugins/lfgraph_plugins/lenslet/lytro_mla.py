"""Kernel: a :class:`GridModel` from a Lytro metadata ``mla`` block (nominal geometry).

Lytro metadata (``devices.mla`` with ``devices.sensor.pixelPitch``, see
``shared/design/lytro-format.md``) gives the lens pitch and pixel pitch in metres, the MLA
rotation in radians, a per-axis ``scaleFactor`` and a ``sensorOffset`` in metres. This module
reads them as:

* ``pitch_x = lensPitch / pixelPitch · scaleFactor.x`` and, for ``hexUniformRowMajor`` tiling,
  ``pitch_y = pitch_x / scaleFactor.x · √3/2 · scaleFactor.y``;
* ``rotation`` as lfgraph's rotation (from +x towards +y);
* a lenslet centre at the sensor centre ``((H - 1)/2, (W - 1)/2)`` plus
  ``sensorOffset / pixelPitch`` (``y`` from ``sensorOffset.y``, ``x`` from ``sensorOffset.x``).

The sign of the rotation and of the offset and the lenslet the offset refers to are **not
verified** against a real white image (none is available in the shared data): use the result as
nominal geometry (e.g. to render a synthetic capture, or as ``approx_pitch``), and estimate the
grid from a white image for decoding.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from lfgraph_plugins.lenslet.fit import build_model
from lfgraph_plugins.lenslet.grid_model import GridModel

_TILINGS = {"hexUniformRowMajor": "hex", "squareUniform": "square"}


def _find_mla(meta: Mapping[str, Any]) -> tuple[Mapping[str, Any], float, tuple[int, int] | None]:
    """Locate ``devices.mla``, the pixel pitch and the image size in a metadata tree."""
    stack = [meta]
    while stack:
        node = stack.pop()
        if isinstance(node, Mapping):
            devices = node.get("devices")
            if isinstance(devices, Mapping) and "mla" in devices and "sensor" in devices:
                image = node.get("image", {})
                shape = (int(image["height"]), int(image["width"])) if "height" in image else None
                return devices["mla"], float(devices["sensor"]["pixelPitch"]), shape
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
    raise ValueError("Lytro metadata: no devices.mla / devices.sensor block found")


def grid_from_lytro_metadata(meta: Mapping[str, Any], *, shape: tuple[int, int] | None = None) -> GridModel:
    """Build the nominal lenslet grid of a Lytro capture from its metadata JSON.

    Parameters
    ----------
    meta : mapping
        The parsed metadata JSON (any level containing ``devices.mla`` and
        ``devices.sensor.pixelPitch``, e.g. a white image's ``.TXT``).
    shape : (int, int), keyword-only, optional
        Sensor ``(rows, cols)``; default from ``image.height`` / ``image.width``.

    Returns
    -------
    GridModel
        Covering the whole sensor.

    Raises
    ------
    ValueError
        When the block is missing or the tiling is unknown.
    """
    mla, pixel_pitch, meta_shape = _find_mla(meta)
    shape = shape or meta_shape
    if shape is None:
        raise ValueError("Lytro metadata: image size unknown (no image.height/width); pass shape=")
    tiling = str(mla.get("tiling", ""))
    if tiling not in _TILINGS:
        raise ValueError(f"Lytro metadata: unknown MLA tiling {tiling!r} (know {sorted(_TILINGS)})")
    kind = _TILINGS[tiling]
    scale = mla.get("scaleFactor", {"x": 1.0, "y": 1.0})
    offset = mla.get("sensorOffset", {"x": 0.0, "y": 0.0})
    base = float(mla["lensPitch"]) / pixel_pitch
    pitch_x = base * float(scale["x"])
    pitch_y = base * (np.sqrt(3.0) / 2.0 if kind == "hex" else 1.0) * float(scale["y"])
    h, w = shape
    oy = (h - 1) / 2.0 + float(offset["y"]) / pixel_pitch
    ox = (w - 1) / 2.0 + float(offset["x"]) / pixel_pitch
    q = np.array([oy, ox, float(mla.get("rotation", 0.0)), pitch_x, pitch_y])
    model, _ = build_model(q, 0.5 if kind == "hex" else 0.0, kind, (h, w))
    return model


def crop_model(model: GridModel, *, y0: int, x0: int, shape: tuple[int, int]) -> GridModel:
    """The same lattice seen in the image window ``[y0 : y0 + rows, x0 : x0 + cols]``.

    Rows / columns are renumbered so the window's first lenslets are row / column 0 (as
    :func:`estimate_grid` would number them).
    """
    # a hex lattice is the same point set whether odd rows shift by +½ or −½, so row 0 of the
    # model anchors it
    q = np.array([model.offset_y - y0, model.offset_x - x0, model.rotation, model.pitch_x, model.pitch_y])
    out, _ = build_model(q, 0.5 if model.kind == "hex" else 0.0, model.kind, shape)
    return out
