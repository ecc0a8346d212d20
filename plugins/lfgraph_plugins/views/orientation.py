"""Are a light field's views the right way round? Measured, for any reader.

:mod:`lfgraph.model` says ``u`` is the view row and ``v`` the view column: stepping ``u`` moves
the scene's parallax along the image rows (``y``) and stepping ``v`` along the columns (``x``).
A reader that swaps the two (a file-name pattern read the wrong way round) gives views whose
``u`` steps move the image in ``x``: refocus still "works" but every α is wrong.

The check: luma of a central region of two views along each view axis (the centre row of views
for ``v``, the centre column for ``u``), their sub-pixel shift by phase correlation, and
whether the ``u`` motion is mainly in ``y`` and the ``v`` motion mainly in ``x``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from lfgraph.model import centre_view_index, check_light_field

MIN_MOTION = 0.02  # px per view step below which no parallax is measurable
DOMINANCE = 2.0  # the expected component must exceed the other by this factor


@dataclass(frozen=True)
class Orientation:
    """Measured motion per unit view offset and the verdict.

    ``u_motion`` / ``v_motion`` are ``(dy, dx)`` image pixels per unit of ``u`` / ``v``;
    ``verdict`` is ``"ok"`` (u → y, v → x), ``"swapped"`` (u → x, v → y) or ``"unclear"``.
    """

    u_motion: tuple[float, float]
    v_motion: tuple[float, float]
    verdict: str
    reason: str

    def to_dict(self) -> dict:
        return asdict(self)

    def describe(self) -> str:
        (uy, ux), (vy, vx) = self.u_motion, self.v_motion
        return (f"stepping u moves the image by (y {uy:+.3f}, x {ux:+.3f}) px per view, stepping v by "
                f"(y {vy:+.3f}, x {vx:+.3f}): {self.verdict} ({self.reason})")


def phase_shift(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """``(dy, dx)`` with ``b(p) ≈ a(p − (dy, dx))``, sub-pixel (Hann window, parabolic peak)."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    win = np.outer(np.hanning(a.shape[0]), np.hanning(a.shape[1]))
    cross = np.fft.fft2((b - b.mean()) * win) * np.conj(np.fft.fft2((a - a.mean()) * win))
    corr = np.fft.ifft2(cross / np.maximum(np.abs(cross), 1e-12)).real
    iy, ix = np.unravel_index(int(np.argmax(corr)), corr.shape)
    ny, nx = corr.shape

    def vertex(m, c, p):
        den = m - 2.0 * c + p
        return 0.0 if den >= 0 else 0.5 * (m - p) / den

    dy = iy + vertex(corr[(iy - 1) % ny, ix], corr[iy, ix], corr[(iy + 1) % ny, ix])
    dx = ix + vertex(corr[iy, (ix - 1) % nx], corr[iy, ix], corr[iy, (ix + 1) % nx])
    return float(dy - ny if dy > ny / 2 else dy), float(dx - nx if dx > nx / 2 else dx)


def _luma(view: np.ndarray) -> np.ndarray:
    view = np.asarray(view, np.float64)
    if view.shape[-1] == 3:
        return view @ np.array([0.2126, 0.7152, 0.0722])
    return view.mean(axis=-1)


def view_orientation(lf: np.ndarray, u: np.ndarray, v: np.ndarray, *, region: float = 0.6) -> Orientation:
    """Measure which image axis each view axis moves the image along.

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` light field.
    u, v : numpy.ndarray
        View offsets.
    region : float, keyword-only
        Side of the central region analysed, as a fraction of the view.

    Returns
    -------
    Orientation
    """
    nu, nv, ny, nx = lf.shape[:4]
    if nu < 2 or nv < 2:
        raise ValueError(f"need at least 2×2 views to check the orientation, got {nu}×{nv}")
    hy, hx = max(8, int(ny * region) // 2), max(8, int(nx * region) // 2)
    crop = (slice(max(0, ny // 2 - hy), ny // 2 + hy), slice(max(0, nx // 2 - hx), nx // 2 + hx))
    cu, cv = centre_view_index(nu), centre_view_index(nv)
    # two views a few steps apart, not the (often dark) outermost ones
    iu = (1, nu - 2) if nu >= 5 else (0, nu - 1)
    iv = (1, nv - 2) if nv >= 5 else (0, nv - 1)
    du = phase_shift(_luma(lf[iu[0], cv][crop]), _luma(lf[iu[1], cv][crop]))
    dv = phase_shift(_luma(lf[cu, iv[0]][crop]), _luma(lf[cu, iv[1]][crop]))
    su, sv = float(u[iu[1]] - u[iu[0]]), float(v[iv[1]] - v[iv[0]])
    um = (du[0] / su, du[1] / su)
    vm = (dv[0] / sv, dv[1] / sv)
    (uy, ux), (vy, vx) = np.abs(um), np.abs(vm)
    if max(uy, ux) < MIN_MOTION or max(vy, vx) < MIN_MOTION:
        return Orientation(um, vm, "unclear", f"parallax below {MIN_MOTION} px per view: the region is at focus")
    if uy > DOMINANCE * ux and vx > DOMINANCE * vy:
        return Orientation(um, vm, "ok", "u moves the image in y and v in x, as lfgraph.model defines")
    if ux > DOMINANCE * uy and vy > DOMINANCE * vx:
        return Orientation(um, vm, "swapped", "u moves the image in x and v in y: the view axes are transposed")
    return Orientation(um, vm, "unclear", "the motion along each view axis is not along one image axis")


def check_orientation(ds, *, region: float = 0.6) -> Orientation:
    """:func:`view_orientation` of a light-field dataset (``lf`` with offset coordinates)."""
    check_light_field(ds)
    return view_orientation(np.asarray(ds["lf"].values, np.float32), np.asarray(ds["u"].values, float),
                            np.asarray(ds["v"].values, float), region=region)
