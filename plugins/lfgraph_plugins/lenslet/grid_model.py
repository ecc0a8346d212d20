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


def lftoolbox_block(lattice: GridModel, shape: tuple[int, int]) -> GridModel:
    """The lenslets of ``lattice`` on a ``shape = (H, W)`` sensor, counted as LFToolbox counts them.

    LFToolbox's ``LFBuildLensletGridModel`` projects the lattice onto its own (rotated) axes from
    MATLAB's pixel origin — 1-based, so the 0-based pixel ``(−1, −1)`` — giving each row one
    coordinate ``v`` and each lenslet ``u``; its first row is the one with the smallest ``v ≥ 0``,
    its first column the lenslet (of either row parity) with the smallest ``u ≥ 0``, and it keeps
    ``floor((H − v₀)/pitch_y) + 1`` rows and ``floor((W − u₀)/pitch_x) + 1`` columns. Rows or
    columns whose micro-images the sensor edge cuts are kept on one side and not on the other:
    on the full Illum sensor that is 434 × 541 lenslets, decoded to 434 × 625 views.

    Parameters
    ----------
    lattice : GridModel
        Any model of the lattice (its ``n_rows`` / ``n_cols`` are ignored; rows beyond them
        extend it as :meth:`GridModel.centre_at` does).
    shape : (int, int)
        Sensor ``(H, W)`` in pixels.

    Returns
    -------
    GridModel
        The same lattice, its row 0 / column 0 LFToolbox's first lenslet, ``hex_shift`` ±0.5 so
        that the other row parity's first lenslet lies half a pitch to the right.
    """
    h, w = shape
    g = lattice
    cos, sin = np.cos(g.rotation), np.sin(g.rotation)
    u0 = cos * (g.offset_x + 1) + sin * (g.offset_y + 1)  # lattice (0, 0) on LFToolbox's axes
    v0 = -sin * (g.offset_x + 1) + cos * (g.offset_y + 1)
    r_first, r_last = int(np.ceil(-v0 / g.pitch_y - 1e-9)), int(np.floor((h - v0) / g.pitch_y + 1e-9))
    if r_last < r_first:
        raise ValueError(f"the lenslet lattice has no row on the {w}×{h} sensor")
    firsts = {}  # row parity → (u of its first lenslet with u ≥ 0, its column)
    for r in range(r_first, min(r_first + 2, r_last + 1)):
        s = g.hex_shift if r % 2 else 0.0
        c = int(np.ceil(-u0 / g.pitch_x - s - 1e-9))
        firsts[r % 2] = (u0 + (c + s) * g.pitch_x, c)
    parity = min(firsts, key=lambda p: firsts[p][0])
    u_first, c_first = firsts[parity]
    n_cols = int(np.floor((w - u_first) / g.pitch_x + 1e-9)) + 1
    if g.kind == "square":
        shift, col = 0.0, c_first
    elif r_first % 2 == parity:  # row 0 holds the first lenslet; the other rows start half a pitch right
        shift, col = 0.5, c_first
    else:  # the odd rows hold it; row 0 starts half a pitch to its right
        s0 = g.hex_shift if r_first % 2 else 0.0
        shift, col = -0.5, int(round((u_first + 0.5 * g.pitch_x - u0) / g.pitch_x - s0))
    oy, ox = g.centre_at(r_first, col)
    return GridModel(kind=g.kind, pitch_x=g.pitch_x, pitch_y=g.pitch_y, rotation=g.rotation, offset_x=float(ox),
                     offset_y=float(oy), hex_shift=shift, n_rows=r_last - r_first + 1, n_cols=n_cols)
