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

    # -- helpers added for grid estimation / decoding (same geometry as :meth:`centres`) ------

    def centre_at(self, rows, cols) -> np.ndarray:
        """Return the ``(..., 2)`` ``(y, x)`` centres of lenslets ``(rows, cols)``.

        ``rows`` / ``cols`` are broadcast integer arrays and may lie outside the
        ``n_rows × n_cols`` block (the lattice extends the same way; a negative odd row is odd).
        """
        r = np.asarray(rows, dtype=np.int64)
        c = np.asarray(cols, dtype=np.int64)
        r, c = np.broadcast_arrays(r, c)
        shift = np.where(r % 2 == 1, self.hex_shift, 0.0)
        lx = (c + shift) * self.pitch_x
        ly = r * self.pitch_y
        cos, sin = np.cos(self.rotation), np.sin(self.rotation)
        x = self.offset_x + cos * lx - sin * ly
        y = self.offset_y + sin * lx + cos * ly
        return np.stack([y, x], axis=-1)

    def lattice_coords(self, points) -> np.ndarray:
        """Return fractional ``(row, col)`` of ``(..., 2)`` ``(y, x)`` points.

        The row is continuous; the column removes the half-pitch shift of the nearest row, so
        rounding both gives the lattice point only approximately: use :meth:`nearest_index`.
        """
        p = np.asarray(points, dtype=np.float64)
        dy, dx = p[..., 0] - self.offset_y, p[..., 1] - self.offset_x
        cos, sin = np.cos(self.rotation), np.sin(self.rotation)
        lx = cos * dx + sin * dy
        ly = -sin * dx + cos * dy
        row = ly / self.pitch_y
        shift = np.where(np.round(row) % 2 == 1, self.hex_shift, 0.0)
        return np.stack([row, lx / self.pitch_x - shift], axis=-1)

    def nearest_index(self, points) -> np.ndarray:
        """Return the integer ``(row, col)`` of the lattice point nearest each ``(y, x)`` point.

        The result may lie outside ``[0, n_rows) × [0, n_cols)``; callers test that.
        """
        p = np.asarray(points, dtype=np.float64)
        frac = self.lattice_coords(p)
        base = np.round(frac[..., 0]).astype(np.int64)
        cos, sin = np.cos(self.rotation), np.sin(self.rotation)
        lx = (cos * (p[..., 1] - self.offset_x) + sin * (p[..., 0] - self.offset_y)) / self.pitch_x
        best_d = np.full(base.shape, np.inf)
        best = np.zeros(base.shape + (2,), dtype=np.int64)
        for dr in (-1, 0, 1):
            r = base + dr
            shift = np.where(r % 2 == 1, self.hex_shift, 0.0)
            c = np.round(lx - shift).astype(np.int64)
            d = np.sum((self.centre_at(r, c) - p) ** 2, axis=-1)
            better = d < best_d
            best_d = np.where(better, d, best_d)
            best[better] = np.stack([r, c], axis=-1)[better]
        return best
