"""Depth calibration reports only inside the distances it observed (issue 17, item 3): a unit slip, a sweep
outside the asked range, an α that never changes, duplicate distances — each refused with the key and the
cause; a partly covered range is clipped, nothing extrapolated.

The α of each distance is the synthetic camera's closed-form thin-lens α (``optics(...).alpha``), the truth.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from lfgraph.plugins.stage import StageContext
from lfgraph_plugins.calibration.depth import DepthCalibrationError, fit_alpha_distance
from lfgraph_plugins.calibration.depth_stage import DepthCalibration, DepthCalibrationParams, distance_of_alpha
from lfgraph_plugins.synthetic_camera.optics import optics
from lfgraph_plugins.synthetic_camera.params import CameraParams

GRID = np.round(np.arange(-2, 2 + 1e-9, 0.21), 10)
OPT = optics(CameraParams())


def true_alpha(z_mm: float) -> float:
    return float(np.mean(OPT.alpha(z_mm / 1000)))


def _search(alpha):
    return xr.Dataset({"alpha_refined": ("roi", [alpha]), "sharpness": (("roi", "alpha"), np.exp(-(GRID[None] - alpha) ** 2))},
                      coords={"roi": ["board"], "alpha": GRID})


def _run(distances, alphas=None, **params):
    """The depth-calibration stage over a sweep: capture sweep-I at distances[I] (metadata distance_mm)."""
    alphas = [true_alpha(d if d > 50 else 1000 * d) for d in distances] if alphas is None else alphas
    members = {f"sweep-{i}": _search(a) for i, a in enumerate(alphas)}
    ctx = StageContext(capture="_groups/sweep", node="depth-cal", group="sweep", members=tuple(members),
                       member_metadata={n: {"distance_mm": d} for n, d in zip(members, distances)})
    return DepthCalibration().run({"search": members}, DepthCalibrationParams(**params), ctx)


def test_distances_in_metres_are_a_named_unit_slip():
    """0.20…0.40 where millimetres are expected (before: "1 depth image in 200–400 mm")."""
    with pytest.raises(DepthCalibrationError, match=r"metadata 'distance_mm': the distances 0.2–0.4 of sweep-0, .*sweep-4 "
                                                    r"are all below 2 mm while range_mm is 200–400 mm — a unit slip\? "
                                                    r"'distance_mm' is millimetres \(×1000 they would be 200–400 mm\)"):
        _run([0.2, 0.25, 0.3, 0.35, 0.4])


def test_a_sweep_outside_the_range_is_refused_not_extrapolated():
    """A sweep at 1–2 m, range_mm 200–400 (before: 96 depth images in 200–400 mm, all extrapolated)."""
    with pytest.raises(DepthCalibrationError, match=r"range_mm 200–400 mm lies outside the distances the sweep measured "
                                                    r"\(1000–2000 mm over sweep-0, .*\): its depth images would all "
                                                    r"be extrapolated"):
        _run([1000.0, 1250.0, 1500.0, 1750.0, 2000.0])


def test_a_partly_covered_range_is_clipped_and_distances_beyond_it_are_not_reported():
    z = [260.0, 280.0, 300.0, 320.0, 340.0, 360.0, 380.0, 400.0]
    out = _run(z)
    assert out.attrs["range_observed_mm"] == [260.0, 400.0] and out.attrs["range_clipped"] is True
    assert float(out["interval_from_mm"].min()) >= 260.0 and float(out["interval_to_mm"].max()) <= 400.0
    summary = DepthCalibration().summarize(out, None)[0]
    assert "in 260–400 mm (range_mm 200–400 clipped to the measured distances: nothing extrapolated)" in summary
    near, inside = true_alpha(220.0), true_alpha(310.0)  # truth: the camera's α at 22 cm (unmeasured), 31 cm
    d = distance_of_alpha(out, np.array([near, inside]))
    assert np.isnan(d["distance_mm"][0]) and d["distance_extrapolated"][0]
    assert d["distance_mm"][1] == pytest.approx(310.0, abs=0.5) and not d["distance_extrapolated"][1]


def test_an_alpha_that_never_changes_is_named_before_the_fit(monkeypatch):
    """The board was not moved: α the same at every distance — named before scipy's curve_fit runs."""
    import scipy.optimize

    def no_fit(*a, **k):
        raise AssertionError("curve_fit must not be reached")

    monkeypatch.setattr(scipy.optimize, "curve_fit", no_fit)
    with pytest.raises(DepthCalibrationError, match=r"α is \+0\.1234 for every capture \(sweep-0, sweep-1, sweep-2, "
                                                    r"sweep-3\) over distances 200–350 mm: the target's focus never "
                                                    r"changed — the board was not moved"):
        _run([200.0, 250.0, 300.0, 350.0], alphas=[0.1234] * 4)
    with pytest.raises(DepthCalibrationError, match=r"α is -0\.5000 for every capture \(a, b, c\)"):
        fit_alpha_distance(np.array([200.0, 300.0, 400.0]), np.full(3, -0.5), names=["a", "b", "c"])


def test_duplicate_distances_are_named():
    with pytest.raises(DepthCalibrationError, match=r"metadata 'distance_mm': one distance per capture — sweep-1, "
                                                    r"sweep-2 all at 250 mm"):
        _run([200.0, 250.0, 250.0, 300.0])


def test_non_positive_distances_are_named():
    with pytest.raises(DepthCalibrationError, match=r"distances must be positive millimetres from the main lens; got "
                                                    r"sweep-0 \(-200\)"):
        _run([-200.0, 250.0, 300.0], alphas=[true_alpha(200.0), true_alpha(250.0), true_alpha(300.0)])


def test_a_full_sweep_still_maps_alpha_to_the_true_distance():
    """The sweep 200–400 mm the shipped pipeline uses: not clipped, unseen α → the camera's distance within 0.1 mm."""
    out = _run(list(np.arange(200.0, 401.0, 20.0)))
    assert out.attrs["range_clipped"] is False
    d = distance_of_alpha(out, np.array([true_alpha(z) for z in (215.0, 333.0)]))
    np.testing.assert_allclose(d["distance_mm"], [215.0, 333.0], atol=0.1)
    assert not d["distance_extrapolated"].any()
