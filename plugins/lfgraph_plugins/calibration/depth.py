"""Kernel: depth calibration — α against metric distance (paper §3.3, Figs. 11–14).

Model (thin lens, :mod:`lfgraph_plugins.synthetic_camera.optics`): a plane at distance ``z`` in
front of the main lens is imaged at ``L(z) = f·z/(z − f)``, and the disparity per view step of a
plenoptic 1.0 camera is proportional to ``L_M − L(z)``: ``α(z) = c·(L_M − f − f²/(z − f))``. So

    α(z) = a − b / (z − z₀)

with ``a = c·(L_M − f)``, ``b = c·f²`` and ``z₀ = f`` when ``z`` is measured from the lens; ``z₀``
is fitted too (distances measured from another reference shift it). Inverted,
``z(α) = z₀ + b / (a − α)``. The fit is least squares (``scipy.optimize.curve_fit``); the
distance of an α carries the standard deviation from the fit's parameter covariance and the
scatter of the measured α about the model (``σ_α``), propagated to first order.

Refocusing intervals: on the paper's α grid (``start + k·step``, step 0.21) each grid α refocuses
the distances whose model α rounds to it; the distinct grid α over 20–40 cm are the depth images
the range can hold (the paper finds six).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lfgraph_plugins.calibration.depth_evidence import DepthCalibrationError, check_alpha_changes


@dataclass(frozen=True)
class AlphaDistanceModel:
    """``α(z) = a − b / (z − z0)`` (z in mm) with its covariance and the α scatter."""

    a: float
    b: float
    z0: float
    cov: np.ndarray       # (3, 3) of (a, b, z0)
    sigma_alpha: float    # RMS of the α residuals

    def alpha(self, z_mm) -> np.ndarray:
        return self.a - self.b / (np.asarray(z_mm, float) - self.z0)

    def distance(self, alpha) -> np.ndarray:
        """Distance (mm) of α; NaN where α is at or beyond the asymptote ``a`` (no finite distance)."""
        al = np.asarray(alpha, float)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = self.z0 + self.b / (self.a - al)
        return np.where((self.a - al) * np.sign(self.b) > 0, z, np.nan)

    def distance_std(self, alpha, *, sigma_alpha: float | None = None) -> np.ndarray:
        """First-order standard deviation (mm) of :meth:`distance`: parameters and α scatter."""
        al = np.asarray(alpha, float)
        s = self.sigma_alpha if sigma_alpha is None else sigma_alpha
        d = self.a - al
        with np.errstate(divide="ignore", invalid="ignore"):
            grad = np.stack([-self.b / d ** 2, 1 / d, np.ones_like(d)], axis=-1)  # ∂z/∂(a, b, z0)
            var = np.einsum("...i,ij,...j->...", grad, self.cov, grad) + (self.b / d ** 2) ** 2 * s ** 2
        return np.sqrt(var)


def fit_alpha_distance(z_mm: np.ndarray, alpha: np.ndarray, *, names: list[str] | None = None,
                       z0_mm: float | None = None) -> AlphaDistanceModel:
    """Fit ``α(z) = a − b/(z − z0)`` to a sweep.

    Parameters
    ----------
    z_mm, alpha : numpy.ndarray
        Distances (mm) and their measured α.
    names : list of str, keyword-only, optional
        The captures, for messages.
    z0_mm : float, keyword-only, optional
        Fix ``z0`` (e.g. the focal length, distances from the lens); default fitted.

    Raises
    ------
    DepthCalibrationError
        Fewer than 3 distinct distances (2 with ``z0`` fixed), NaN α, or α not monotonic in z.
    """
    z = np.asarray(z_mm, float)
    al = np.asarray(alpha, float)
    names = list(names) if names is not None else [f"{v:g} mm" for v in z]
    bad = [n for n, a, d in zip(names, al, z) if not (np.isfinite(a) and np.isfinite(d))]
    if bad:
        raise DepthCalibrationError(f"α or distance is NaN for {', '.join(bad)}: no sharpness maximum found "
                                    "(flat or ambiguous focus curve) — the sweep cannot be fitted with them")
    need = 2 if z0_mm is not None else 3
    if len(np.unique(z)) < need:
        raise DepthCalibrationError(f"{len(np.unique(z))} distinct distance(s) ({', '.join(names)}): fitting "
                                    f"α(z) = a − b/(z − z0) needs at least {need}")
    check_alpha_changes(z, al, names)  # before curve_fit, which would fail naming neither
    order = np.argsort(z)
    steps = np.diff(al[order])
    if not (np.all(steps >= -1e-9) or np.all(steps <= 1e-9)):
        k = int(np.argmax(steps < 0) if np.sum(steps > 0) >= np.sum(steps < 0) else np.argmax(steps > 0))
        a0, a1 = names[order[k]], names[order[k + 1]]
        raise DepthCalibrationError(f"α is not monotonic in distance: {a0} (z {z[order[k]]:g} mm, α {al[order[k]]:+.3f})"
                                    f" then {a1} (z {z[order[k + 1]]:g} mm, α {al[order[k + 1]]:+.3f}); a thin lens "
                                    "gives α(z) monotonic — check those captures' focus curves and distances")
    try:
        p, cov = _curve_fit(z, al, z0_mm)
    except (RuntimeError, ValueError, np.linalg.LinAlgError) as exc:
        raise DepthCalibrationError(f"α(z) = a − b/(z − z0) could not be fitted to {', '.join(names)} "
                                    f"(distances {z.min():g}–{z.max():g} mm, α {al.min():+.4f}…{al.max():+.4f}): "
                                    f"{exc}") from None
    if not np.all(np.isfinite(cov)):
        raise DepthCalibrationError(f"α(z) = a − b/(z − z0) is not determined by {', '.join(names)} (distances "
                                    f"{z.min():g}–{z.max():g} mm, α {al.min():+.4f}…{al.max():+.4f}): the fit's "
                                    f"covariance is infinite — α barely changes over the sweep")
    res = al - (p[0] - p[1] / (z - p[2]))
    dof = max(1, len(z) - (2 if z0_mm is not None else 3))
    sigma = float(math.sqrt(np.sum(res ** 2) / dof))
    return AlphaDistanceModel(float(p[0]), float(p[1]), float(p[2]), np.asarray(cov, float), sigma)


def _curve_fit(z: np.ndarray, al: np.ndarray, z0_mm: float | None):
    """``((a, b, z0), cov (3, 3))`` by ``scipy.optimize.curve_fit`` from the linear start ``a − b/z``."""
    import warnings

    from scipy.optimize import OptimizeWarning, curve_fit

    x = 1 / (z - (z0_mm if z0_mm is not None else 0.0))
    slope, icpt = np.polyfit(x, al, 1)  # the linear start: a − b·x
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OptimizeWarning)  # an infinite covariance is refused by the caller
        if z0_mm is not None:
            def model(zz, a, b):
                return a - b / (zz - z0_mm)
            p, cov = curve_fit(model, z, al, p0=(icpt, -slope))
            p, full = (p[0], p[1], z0_mm), np.zeros((3, 3))
            full[:2, :2] = cov
            cov = full
        else:
            def model(zz, a, b, z0):
                return a - b / (zz - z0)
            p, cov = curve_fit(model, z, al, p0=(icpt, -slope, 0.0), maxfev=20000)
    return p, cov


def refocus_intervals(model: AlphaDistanceModel, *, z_range_mm: tuple[float, float] = (200.0, 400.0),
                      start: float = -2.0, step: float = 0.21, sample_mm: float = 0.1) -> list[dict]:
    """The distance ranges that share one α of the grid ``start + k·step`` (nearest grid α of the model's α).

    Returns one ``{alpha, z_from_mm, z_to_mm}`` per grid α met in ``z_range_mm``, nearest first.
    """
    lo, hi = (float(v) for v in z_range_mm)
    z = np.linspace(lo, hi, max(2, int(round((hi - lo) / sample_mm)) + 1))  # both ends exact: nothing beyond
    k = np.rint((model.alpha(z) - start) / step).astype(int)
    out = []
    for idx in dict.fromkeys(k.tolist()):
        sel = z[k == idx]
        out.append({"alpha": round(start + idx * step, 10), "z_from_mm": float(sel.min()), "z_to_mm": float(sel.max())})
    return out


def edge_slope(profile: np.ndarray) -> float:
    """Width (px) of a dark-to-bright step from 10 % to 90 % of its range (the paper's "slope"; larger is blurrier)."""
    p = np.asarray(profile, float)
    lo, hi = np.percentile(p, 2), np.percentile(p, 98)
    if hi - lo <= 0:
        return float("nan")
    q = (p - lo) / (hi - lo)
    if q[0] > q[-1]:
        q = q[::-1]
    x = np.arange(len(q))
    mono = np.maximum.accumulate(q)
    return float(np.interp(0.9, mono, x) - np.interp(0.1, mono, x))
