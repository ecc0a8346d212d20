"""Kernel: estimate the lenslet grid of a white image (or of a raw lenslet image).

Pipeline (pure numpy / scipy / OpenCV):

1. de-Bayer by a separable ``[1, 2, 1]`` filter (no demosaicing): it removes any 2×2 mosaic
   modulation and, being symmetric, leaves spot centroids where they are;
2. lattice basis, pitch and kind: autocorrelation for the topology, spectral peaks for the
   precise vectors (:mod:`.lattice`);
3. flatten vignetting by dividing by the illumination envelope (Gaussian of 1.5 pitches); the
   centroids use the de-Bayered image only when the image has a mosaic (:func:`has_mosaic`);
4. spot candidates = local maxima of the image smoothed by σ = pitch / 4, refined to sub-pixel
   centres by an iterated windowed centroid (disc of radius pitch / 2, :mod:`.spots`); spots
   closer than half a pitch to the border are dropped;
5. lattice indices by region growing, then a least-squares regular :class:`GridModel` with
   robust outlier rejection (:mod:`.fit`).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numba
import numpy as np
from scipy.spatial import cKDTree

from lfgraph_plugins.lenslet import fit, lattice, spots
from lfgraph_plugins.lenslet.filters import as_grey, debayer_smooth, has_mosaic, smooth_large
from lfgraph_plugins.lenslet.grid_model import GridModel

MIN_LENSLETS = 9


def _of_model(name: str) -> property:
    """A read-only property giving the estimate's ``model.<name>``."""
    return property(lambda self: getattr(self.model, name), doc=f"``model.{name}``")


@dataclass(frozen=True)
class GridEstimate:
    """Result of :func:`estimate_grid`.

    Attributes
    ----------
    model : GridModel
        The fitted regular grid (centres ``model.centres()``, ``(n_rows, n_cols, 2)`` y/x).
    centres : numpy.ndarray
        ``(n, 2)`` detected sub-pixel lenslet centres ``(y, x)``, float64.
    index : numpy.ndarray
        ``(n, 2)`` integer ``(row, col)`` of each detected centre in ``model`` (always inside
        ``[0, n_rows) × [0, n_cols)``), rows sorted by ``(row, col)``.
    inlier : numpy.ndarray
        ``(n,)`` bool: the centre was used in the final fit.
    residual_rms : float
        RMS distance (pixels) between the inlier centres and their model centres.
    n_candidates : int
        Spots found before refinement, indexing and outlier rejection.
    basis_score : float
        Strength of the lattice in the autocorrelation (1 = perfectly periodic).
    notes : tuple of str
        Warnings, e.g. that the regular model fits a distorted grid poorly (residual RMS above
        a tenth of the pitch): then prefer the detected centres.

    Notes
    -----
    Conventions are :class:`GridModel`'s: ``(y, x)`` pixel coordinates with pixel ``(i, j)``
    centred at ``(i, j)``; ``rotation`` in ``(−30°, 30°]`` on a hex grid and ``(−45°, 45°]`` on a
    square one (the lenslet row is the neighbour direction closest to +x; a column-major hex
    grid therefore comes out at ±30°); row 0 is the first lattice row with a centre in the image
    and ``hex_shift`` (±½) follows from it, so its sign depends on that row's parity.
    """

    model: GridModel
    centres: np.ndarray
    index: np.ndarray
    inlier: np.ndarray
    residual_rms: float
    n_candidates: int
    basis_score: float
    notes: tuple[str, ...] = field(default_factory=tuple)

    kind = _of_model("kind")
    pitch_x = _of_model("pitch_x")
    pitch_y = _of_model("pitch_y")
    rotation = _of_model("rotation")
    hex_shift = _of_model("hex_shift")

    def residuals(self) -> np.ndarray:
        """``(n,)`` distance of each detected centre from its model centre (pixels)."""
        pred = self.model.centre_at(self.index[:, 0], self.index[:, 1])
        return np.hypot(*(self.centres - pred).T)

    def attrs(self) -> dict:
        """The model's attrs plus fit statistics (JSON-serialisable)."""
        out = self.model.to_attrs()
        out.update(
            residual_rms=float(self.residual_rms),
            n_detected=int(len(self.centres)),
            n_inliers=int(self.inlier.sum()),
            n_candidates=int(self.n_candidates),
            basis_score=float(self.basis_score),
        )
        return out


def estimate_grid(
    image: np.ndarray,
    *,
    kind: str | None = None,
    approx_pitch: float | None = None,
    what: str = "image",
) -> GridEstimate:
    """Estimate the lenslet grid of a white image or raw lenslet image.

    Parameters
    ----------
    image : numpy.ndarray
        ``(row, col)`` image (any numeric dtype; a Bayer mosaic is fine, no demosaicing is
        needed), or ``(row, col, channel)`` which is averaged over channels.
    kind : {"hex", "square"}, keyword-only, optional
        The grid kind; auto-detected from the neighbour geometry when ``None``.
    approx_pitch : float, keyword-only, optional
        Expected lenslet pitch in pixels (nearest-neighbour distance); estimated from the
        autocorrelation and power spectrum when ``None``.
    what : str, keyword-only
        Name of the image in error messages.

    Returns
    -------
    GridEstimate

    Raises
    ------
    ValueError
        ``"<what>: no lenslet grid could be found: <reason>"`` for a constant image, noise,
        or a pattern that is not a regular lattice.
    """
    if kind not in (None, "hex", "square"):
        raise ValueError(f"grid kind must be 'hex', 'square' or None, got {kind!r}")
    if approx_pitch is not None and not approx_pitch >= lattice.MIN_PITCH:
        raise ValueError(f"approx_pitch must be ≥ {lattice.MIN_PITCH} px, got {approx_pitch}")
    grey = as_grey(image, what=what)
    lo, hi = float(grey.min()), float(grey.max())
    if hi - lo <= 1e-9 * max(1.0, abs(hi)):
        raise ValueError(f"{what}: no lenslet grid could be found: the image is constant (value {hi:g})")
    try:
        return _estimate(grey, kind=kind, approx_pitch=approx_pitch)
    except ValueError as err:
        raise ValueError(f"{what}: {err}") from None


def _estimate(grey: np.ndarray, *, kind: str | None, approx_pitch: float | None) -> GridEstimate:
    smooth = debayer_smooth(grey)
    with ThreadPoolExecutor(max_workers=1) as pool:  # the mosaic test (numpy, GIL released) beside the FFTs
        mosaic = pool.submit(has_mosaic, grey)
        basis = lattice.estimate_basis(smooth, kind=kind, approx_pitch=approx_pitch)
        mosaic = mosaic.result()
    pitch = basis.pitch
    sigma = pitch / 4.0
    # centroids on the de-Bayered image only when there is a mosaic: smoothing a grey image
    # spreads the spots into the gaps and costs precision
    work = smooth if mosaic else grey
    envelope = smooth_large(smooth, 1.5 * pitch)
    # the envelope varies over 1.5 pitches: every 4th row and column give its percentile (a
    # full-frame percentile sorts 41 M values for a floor that only clamps the dark corners)
    floor = float(0.02 * np.percentile(np.abs(envelope[::4, ::4]), 99)) + 1e-12
    flat = np.maximum(envelope, np.float32(floor), out=envelope)  # in place: no more full-size temporaries
    flat = np.divide(work, flat, out=flat)
    cand, _ = spots.find_candidates(flat, smooth, pitch=pitch, sigma=sigma)
    if len(cand) < MIN_LENSLETS:
        raise ValueError(f"no lenslet grid could be found: only {len(cand)} lenslet spots detected")
    centres, ok = spots.refine_centres(
        flat, cand, radius=0.5 * pitch, min_radius=0.5 * pitch, max_shift=0.4 * pitch
    )
    centres = centres[ok]
    centres = _dedupe(centres, 0.4 * pitch)
    ij, assigned = fit.index_points(centres, basis.a, basis.b)
    centres, ij = centres[assigned], ij[assigned]
    if len(centres) < MIN_LENSLETS:
        raise ValueError(
            f"no lenslet grid could be found: only {len(centres)} spots lie on a common "
            f"{basis.kind} lattice of pitch {pitch:.2f} px"
        )
    q, h, inlier = fit.fit_regular(centres, ij, kind=basis.kind)
    centres, ij, inlier = _unique(centres, ij, q, h, inlier)
    model, mapping = fit.build_model(q, h, basis.kind, grey.shape)
    index = fit.to_model_index(ij, h, mapping)
    pred = model.centre_at(index[:, 0], index[:, 1])
    dist = np.hypot(*(centres - pred).T)
    rms = float(np.sqrt(np.mean(dist[inlier] ** 2))) if inlier.any() else float("inf")
    if inlier.sum() < MIN_LENSLETS:
        raise ValueError(
            f"no lenslet grid could be found: a regular {basis.kind} grid fits only "
            f"{int(inlier.sum())} of the {len(centres)} detected spots"
        )
    notes = []
    if rms > 0.1 * pitch:
        notes.append(
            f"the regular grid fits poorly (RMS residual {rms:.2f} px at pitch {pitch:.2f} px): "
            "the lenslet grid is distorted; use the detected centres"
        )
    order = np.lexsort((index[:, 1], index[:, 0]))
    return GridEstimate(
        model=model,
        centres=centres[order],
        index=index[order],
        inlier=inlier[order],
        residual_rms=rms,
        n_candidates=int(len(cand)),
        basis_score=basis.score,
        notes=tuple(notes),
    )


def _dedupe(centres: np.ndarray, radius: float) -> np.ndarray:
    """Merge refined centres that converged onto the same spot (keep the first)."""
    if len(centres) < 2 or not _any_close(centres, radius):  # the usual case, without a k-d tree
        return centres
    pairs = cKDTree(centres).query_pairs(radius, output_type="ndarray")
    drop = np.zeros(len(centres), dtype=bool)
    for i, j in pairs:
        if not drop[i]:
            drop[j] = True
    return centres[~drop]


def _any_close(points: np.ndarray, radius: float) -> bool:
    """Whether any two of ``points`` lie within ``radius`` (≤, as ``query_pairs``) of each other.

    Points are binned into square cells of side ``radius``; a close pair lies in the same or in
    neighbouring cells, so it is enough to compare, in cell order, each point with the points of
    its own and the next cells of its cell row and of the cell row below.
    """
    cell = np.floor(points / radius).astype(np.int64)
    cell -= cell.min(axis=0)
    n_x = int(cell[:, 1].max()) + 3
    key = cell[:, 0] * n_x + cell[:, 1]
    order = np.argsort(key, kind="stable")
    return bool(_close_in_cells(points[order], key[order], n_x, float(radius) ** 2))


@numba.njit(cache=True, nogil=True)
def _close_in_cells(p, key, n_x, r2):
    n = key.shape[0]
    for i in range(n):
        # same cell row: keys key[i] … key[i] + 1 follow i; the row below: key[i] + n_x − 1 … + 1
        for lo_key, hi_key in ((key[i], key[i] + 1), (key[i] + n_x - 1, key[i] + n_x + 1)):
            j = np.searchsorted(key, lo_key) if lo_key != key[i] else i + 1
            while j < n and key[j] <= hi_key:
                if j != i:
                    dy, dx = p[j, 0] - p[i, 0], p[j, 1] - p[i, 1]
                    if dy * dy + dx * dx <= r2:
                        return True
                j += 1
    return False


def _unique(centres, ij, q, h, inlier):
    """Keep one centre per lattice index: the one closest to the fitted lattice."""
    k = ij[:, 0] + h * ij[:, 1]
    y, x = fit._model_xy(q, k, ij[:, 1].astype(float))
    dist = np.hypot(y - centres[:, 0], x - centres[:, 1])
    order = np.lexsort((dist, ij[:, 1], ij[:, 0]))
    sij = ij[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = np.any(sij[1:] != sij[:-1], axis=1)
    keep = np.sort(order[first])
    return centres[keep], ij[keep], inlier[keep]
