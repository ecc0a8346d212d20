"""The lenslet grid model shared by grid estimation, decoding and the synthetic camera.

Lenslet ``(r, c)`` (row ``r`` of ``n_rows``, column ``c`` of ``n_cols``) has its centre, in the
grid's own frame, at ``lx = (c + s_r)·pitch_x``, ``ly = r·pitch_y``, where ``s_r = hex_shift``
for odd ``r`` and 0 for even ``r`` (``hex_shift`` is ±0.5 on a hexagonal grid, 0 on a square
one). The frame is rotated by ``rotation`` (radians, from the image x axis towards the image y
axis, i.e. clockwise on screen) and translated to ``(offset_y, offset_x)``::

    x = offset_x + cos(rotation)·lx − sin(rotation)·ly
    y = offset_y + sin(rotation)·lx + cos(rotation)·ly

Pixel coordinates are those of the raw image: pixel ``(i, j)`` has its centre at ``y = i``,
``x = j``. On a regular hexagonal grid ``pitch_y = pitch_x·√3/2``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class GridModel:
    """A regular lenslet grid (see the module docstring for the geometry)."""

    kind: str  # "hex" or "square"
    pitch_x: float
    pitch_y: float
    rotation: float
    offset_x: float
    offset_y: float
    hex_shift: float
    n_rows: int
    n_cols: int

    def __post_init__(self) -> None:
        if self.kind not in ("hex", "square"):
            raise ValueError(f"grid kind must be 'hex' or 'square', got {self.kind!r}")
        if not (self.pitch_x > 0 and self.pitch_y > 0):
            raise ValueError(f"grid pitches must be positive, got {self.pitch_x}, {self.pitch_y}")
        if self.kind == "square" and self.hex_shift != 0:
            raise ValueError("a square grid has hex_shift 0")

    def centres(self) -> np.ndarray:
        """Return the ``(n_rows, n_cols, 2)`` array of centres as ``(y, x)`` pixel coordinates."""
        r = np.arange(self.n_rows, dtype=np.float64)[:, None]
        c = np.arange(self.n_cols, dtype=np.float64)[None, :]
        shift = np.where(r % 2 == 1, self.hex_shift, 0.0)
        lx = (c + shift) * self.pitch_x
        ly = np.broadcast_to(r * self.pitch_y, lx.shape)
        cos, sin = np.cos(self.rotation), np.sin(self.rotation)
        x = self.offset_x + cos * lx - sin * ly
        y = self.offset_y + sin * lx + cos * ly
        return np.stack([y, x], axis=-1)

    def to_attrs(self) -> dict:
        """Return the model as a JSON-serialisable dict (for dataset attrs)."""
        return {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_attrs(cls, attrs: dict) -> "GridModel":
        """Rebuild a model from :meth:`to_attrs` output."""
        return cls(**{k: attrs[k] for k in cls.__dataclass_fields__})
