"""Kernel: judge a depth sweep's evidence before α(z) is fitted, and keep its answers inside it.

A fit ``α(z) = a − b/(z − z0)`` always returns numbers; these checks make sure they mean something:

* **units** (:func:`check_sweep`): the distances are compared with the range the calibration is asked
  about (``range_mm``, default 200–400 mm). Distances all below a hundredth of its lower bound are a
  unit slip (metres typed where millimetres are expected: 0.2–0.4 for 200–400 mm) and refused naming the
  key; so are distances that are not positive;
* **distinct distances**: two captures at one distance are refused naming both (a typo, or one capture
  listed twice);
* **α that changes**: an α that is the same at every distance (the board was not moved, or the ROI
  misses it) determines no model; refused naming the captures before the fit is attempted;
* **observed range** (:func:`observed_range`): depth images and distances are reported only inside the
  distances the sweep measured — a sweep at 1–2 m says nothing about 200–400 mm.
"""

from __future__ import annotations

import numpy as np


class DepthCalibrationError(ValueError):
    """The sweep cannot determine α(z) (too few distances, NaN or non-monotonic α)."""


#: Distances below ``range_mm[0] / UNIT_FACTOR`` are taken for a unit slip (metres for millimetres).
UNIT_FACTOR = 100.0
#: α spread (max − min) at or below which α "never changes".
MIN_ALPHA_SPREAD = 1e-6


class SweepEvidenceError(DepthCalibrationError):
    """The sweep cannot support a depth calibration (units, duplicates, α constant, range)."""


def _span(z: np.ndarray) -> str:
    return f"{z.min():g}–{z.max():g}" if len(z) > 1 else f"{z.min():g}"


def check_sweep(z_mm: np.ndarray, alpha: np.ndarray, names: list[str], *, key: str,
                range_mm: tuple[float, float]) -> None:
    """Raise :class:`SweepEvidenceError` for a unit slip, a non-positive or duplicate distance, or constant α.

    Parameters
    ----------
    z_mm, alpha : numpy.ndarray
        Each capture's stated distance (mm) and measured α (finite: NaN is refused earlier).
    names : list of str
        The captures, in the order of ``z_mm``.
    key : str, keyword-only
        The metadata key the distances came from (named in messages).
    range_mm : (float, float), keyword-only
        The distance range the calibration is asked about.
    """
    z = np.asarray(z_mm, float)
    al = np.asarray(alpha, float)
    bad = [f"{n} ({v:g})" for n, v in zip(names, z) if not v > 0]
    if bad:
        raise SweepEvidenceError(f"metadata {key!r}: distances must be positive millimetres from the main lens; "
                                 f"got {', '.join(bad)}")
    if z.max() < range_mm[0] / UNIT_FACTOR:
        raise SweepEvidenceError(
            f"metadata {key!r}: the distances {_span(z)} of {', '.join(names)} are all below "
            f"{range_mm[0] / UNIT_FACTOR:g} mm while range_mm is {range_mm[0]:g}–{range_mm[1]:g} mm — a unit slip? "
            f"{key!r} is millimetres (×1000 they would be {_span(z * 1000)} mm)")
    values, counts = np.unique(z, return_counts=True)
    dup = [(v, [n for n, d in zip(names, z) if d == v]) for v, c in zip(values, counts) if c > 1]
    if dup:
        raise SweepEvidenceError("metadata " + repr(key) + ": one distance per capture — "
                                 + "; ".join(f"{', '.join(ns)} all at {v:g} mm" for v, ns in dup)
                                 + " (a typo, or one capture listed twice)")
    check_alpha_changes(z, al, names)


def check_alpha_changes(z_mm: np.ndarray, alpha: np.ndarray, names: list[str]) -> None:
    """Raise :class:`SweepEvidenceError` when α is the same at every distance."""
    z, al = np.asarray(z_mm, float), np.asarray(alpha, float)
    if len(np.unique(z)) >= 2 and float(al.max() - al.min()) <= MIN_ALPHA_SPREAD:  # one distance: the fit says so
        raise SweepEvidenceError(
            f"α is {al[0]:+.4f} for every capture ({', '.join(names)}) over distances {_span(z)} mm: the target's "
            f"focus never changed — the board was not moved between captures, or the ROI does not cover it; "
            f"α(z) cannot be fitted")


def observed_range(z_mm: np.ndarray, range_mm: tuple[float, float], *, names: list[str]) -> tuple[float, float]:
    """``range_mm`` clipped to the distances the sweep observed.

    Raises
    ------
    SweepEvidenceError
        When ``range_mm`` lies wholly outside them (every depth image there would be extrapolated).
    """
    z = np.asarray(z_mm, float)
    lo, hi = max(float(range_mm[0]), float(z.min())), min(float(range_mm[1]), float(z.max()))
    if not lo < hi:
        raise SweepEvidenceError(
            f"range_mm {range_mm[0]:g}–{range_mm[1]:g} mm lies outside the distances the sweep measured "
            f"({_span(z)} mm over {', '.join(names)}): its depth images would all be extrapolated; set range_mm "
            f"inside the sweep, or sweep the target over that range")
    return lo, hi
