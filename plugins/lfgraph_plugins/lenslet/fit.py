"""Kernel: index detected lenslet centres on their lattice and fit a regular :class:`GridModel`.

Indexing grows a region from the centre of the detections, rounding each centre's fractional
lattice coordinates under a position → index map refitted as the region grows (affine, then a
low-degree polynomial, so a smoothly distorted grid is followed). The :class:`GridModel`
(offset, rotation, pitch x / y; the half-pitch row shift of a hex grid is fixed) is then fitted to
the indexed centres by least squares, with outliers beyond a robust threshold removed.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize
from scipy.spatial import cKDTree

from lfgraph_plugins.lenslet.grid_model import GridModel, lftoolbox_block


#: Rotation (rad) up to which grids get LFToolbox's block (beyond it LFToolbox's count along the image axes
#: would leave the turned lattice's corners out).
LFTOOLBOX_MAX_ROTATION = 0.05


def index_points(
    points: np.ndarray, a: np.ndarray, b: np.ndarray, *, tol: float = 0.25, seed: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Assign oblique lattice indices ``(i, j)`` (``point ≈ o + i·a + j·b``) to detected centres.

    Region growing: starting from a centre in a dense patch nearest ``seed`` (default: the
    points' median), a map from positions to fractional indices is fitted to the centres indexed
    so far and used to index, by rounding, every centre within a radius that grows by ×1.5 per
    round (first radius 4 pitches). The map is affine, or a polynomial of degree 2–3 when that
    fits clearly better (a distorted grid); it is not refitted while the indexed centres do not
    span two dimensions (e.g. one bright line of a raw image). Each centre is indexed from its
    own position, so one bad detection cannot shift the indices of others.

    Parameters
    ----------
    points : numpy.ndarray
        ``(n, 2)`` ``(y, x)`` centres.
    a, b : numpy.ndarray
        Approximate basis vectors ``(dy, dx)`` (from :func:`lattice.estimate_basis`).
    tol : float, keyword-only
        Largest accepted rounding residual, in lattice units.
    seed : numpy.ndarray, keyword-only, optional
        ``(y, x)`` where the growth starts.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``(n, 2)`` integer indices and an ``(n,)`` mask of the points that got one.
    """
    n = len(points)
    idx = np.zeros((n, 2), dtype=np.int64)
    if n < 3:
        return idx, np.zeros(n, bool)
    pitch = min(np.hypot(*a), np.hypot(*b))
    centre = np.median(points, axis=0) if seed is None else np.asarray(seed, float)
    # seed: a centre in a dense patch (many detections within 4 pitches), near the centre
    # (densities of a strided sample of ≤ FIT_SAMPLE points plus the 1000 nearest the centre: the
    # threshold needs the typical density, the seed only the centre's neighbourhood)
    near_centre = np.argsort(np.hypot(*(points - centre).T))[:1000]
    probe = np.union1d(_sample(n), near_centre)
    counts = cKDTree(points).query_ball_point(points[probe], 4.0 * pitch, return_length=True)
    dense = counts >= 0.8 * counts.max()
    cand = probe[dense]
    origin = points[cand[np.argmin(np.hypot(*(points[cand] - centre).T))]]
    dist = np.hypot(*(points - origin).T)
    inv = np.linalg.inv(np.array([a, b]))
    mapping = lambda p: (p - origin) @ inv  # noqa: E731  (affine start from the basis)
    radius, far = 4.0 * pitch, float(dist.max())
    good = np.zeros(n, dtype=bool)
    while True:
        sel = dist <= radius
        frac = mapping(points[sel])
        near = np.round(frac)
        ok = np.max(np.abs(frac - near), axis=1) < tol
        good[:] = False
        good[np.flatnonzero(sel)[ok]] = True
        idx[sel] = near.astype(np.int64)
        if radius >= far:
            break
        fit_on = np.flatnonzero(good)
        fit_on = fit_on[_sample(len(fit_on))]
        refit = _fit_inverse(points[fit_on], idx[fit_on], origin=origin, scale=radius, pitch=pitch)
        if refit is not None:
            mapping = refit
        radius = min(1.5 * radius, far)
    return idx, good


#: At most this many centres (an even stride through them) fit the index map and probe the
#: density: a map of ≤ 10 coefficients is fixed long before, and a full Illum frame has 235 000.
FIT_SAMPLE = 20_000


def _sample(n: int) -> np.ndarray:
    """Indices of an even stride of at most :data:`FIT_SAMPLE` of ``n`` items."""
    return np.arange(0, n, max(1, -(-n // FIT_SAMPLE)))


def _poly_terms(yn: np.ndarray, xn: np.ndarray, degree: int) -> np.ndarray:
    """Monomials ``yn**p · xn**q`` (``p + q ≤ degree``) of normalised image coordinates."""
    return np.column_stack([yn**p * xn**q for p in range(degree + 1) for q in range(degree + 1 - p)])


def _fit_inverse(points, ij, *, origin, scale, pitch):
    """Least-squares map ``(y, x) → (i, j)``: affine, or a polynomial when that fits clearly better.

    Returns None when the points do not span two dimensions well (e.g. all on one bright line of
    a raw image), so the caller keeps its previous map.
    """
    if len(points) < 6:
        return None
    spread = np.sqrt(np.linalg.eigvalsh(np.cov(points.T))[0])
    if spread < 1.5 * pitch:
        return None
    yn, xn = ((points - origin) / scale).T
    best = None
    for degree in (1, 2, 3):
        n_terms = (degree + 1) * (degree + 2) // 2
        if degree > 1 and len(points) < 30 * n_terms:
            break
        design = _poly_terms(yn, xn, degree)
        coef, *_ = np.linalg.lstsq(design, ij.astype(float), rcond=None)
        resid = np.max(np.abs(design @ coef - ij), axis=1)
        keep = resid < max(0.15, 3.0 * np.median(resid))
        if keep.sum() >= 3 * n_terms and not keep.all():
            coef, *_ = np.linalg.lstsq(design[keep], ij[keep].astype(float), rcond=None)
            resid = np.max(np.abs(design @ coef - ij), axis=1)
        rms = float(np.sqrt(np.mean(resid[keep] ** 2)))
        if best is None or rms < 0.7 * best[0]:
            best = (rms, degree, coef)
        else:
            break
    _, degree, coef = best

    def mapping(p):
        yn, xn = ((p - origin) / scale).T
        return _poly_terms(yn, xn, degree) @ coef

    return mapping


def _affine(points: np.ndarray, ij: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares ``points = origin + ij @ basis`` (basis rows = a, b)."""
    design = np.column_stack([np.ones(len(ij)), ij])
    coef, *_ = np.linalg.lstsq(design, points, rcond=None)
    return coef[0], coef[1:]


def _model_xy(q: np.ndarray, k: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    oy, ox, theta, px, py = q
    cos, sin = np.cos(theta), np.sin(theta)
    y = oy + sin * px * k + cos * py * j
    x = ox + cos * px * k - sin * py * j
    return y, x


def fit_regular(
    points: np.ndarray, ij: np.ndarray, *, kind: str, n_rounds: int = 4
) -> tuple[np.ndarray, float, np.ndarray]:
    """Fit offset, rotation and pitches of a regular grid to indexed centres (least squares).

    Parameters
    ----------
    points : numpy.ndarray
        ``(n, 2)`` ``(y, x)`` centres.
    ij : numpy.ndarray
        ``(n, 2)`` oblique indices from :func:`index_points` (``b`` = next row, +½ along ``a``
        on a hex grid).
    kind : {"hex", "square"}, keyword-only
        Grid kind.
    n_rounds : int, keyword-only
        Fit / reject rounds; a centre further than ``max(5·1.4826·median, 0.02·pitch, 0.05)``
        pixels from the fit is an outlier.

    Returns
    -------
    (numpy.ndarray, float, numpy.ndarray)
        ``q = (oy, ox, rotation, pitch_x, pitch_y)`` for the lattice point of index ``(0, 0)``,
        ``hex_h`` (0.5 or 0) and the inlier mask of the final round.
    """
    h = 0.5 if kind == "hex" else 0.0
    i, j = ij[:, 0].astype(float), ij[:, 1].astype(float)
    k = i + h * j
    origin, basis = _affine(points, ij)
    va, vb = basis
    theta = np.arctan2(va[0], va[1])
    perp = np.array([np.cos(theta), -np.sin(theta)])
    q = np.array([origin[0], origin[1], theta, np.hypot(*va), (vb - h * va) @ perp])
    inlier = np.ones(len(points), dtype=bool)
    for _ in range(n_rounds):
        kk, jj, pp = k[inlier], j[inlier], points[inlier]

        def resid(qq):
            y, x = _model_xy(qq, kk, jj)
            return np.concatenate([y - pp[:, 0], x - pp[:, 1]])

        def jac(qq):
            _, _, t, px, py = qq
            cos, sin = np.cos(t), np.sin(t)
            one, zero = np.ones_like(kk), np.zeros_like(kk)
            jy = np.column_stack([one, zero, cos * px * kk - sin * py * jj, sin * kk, cos * jj])
            jx = np.column_stack([zero, one, -sin * px * kk - cos * py * jj, cos * kk, -sin * jj])
            return np.vstack([jy, jx])

        q = optimize.least_squares(resid, q, jac=jac, method="lm", x_scale="jac").x
        y, x = _model_xy(q, k, j)
        dist = np.hypot(y - points[:, 0], x - points[:, 1])
        limit = max(5.0 * 1.4826 * np.median(dist[inlier]), 0.02 * q[3], 0.05)
        new = dist <= limit
        if np.array_equal(new, inlier):
            break
        inlier = new
    return q, h, inlier


def build_model(q: np.ndarray, h: float, kind: str, shape: tuple[int, int]) -> tuple[GridModel, tuple[int, int, int]]:
    """Turn a fitted lattice into a :class:`GridModel` of the lenslets on the image.

    The block is LFToolbox's (:func:`~lfgraph_plugins.lenslet.grid_model.lftoolbox_block`: its
    first row / column and its counts — 434 × 541 on the full Illum sensor), not every lattice
    point with a centre on the image; detected lenslets outside it keep indices outside
    ``[0, n_rows) × [0, n_cols)``. LFToolbox counts along the image axes, which is meant for
    grids turned by at most :data:`LFTOOLBOX_MAX_ROTATION` (Lytro MLAs: ~1e-3 rad); a grid turned
    further gets the block of every lattice point with a centre on the image.

    Returns
    -------
    (GridModel, (j_min, k2_ref, parity))
        The model and what :func:`to_model_index` needs to map oblique indices onto it.
    """
    oy, ox, theta, px, py = q
    if abs(theta) > LFTOOLBOX_MAX_ROTATION:
        return _covering_model(q, kind, shape)
    lattice = GridModel(kind=kind, pitch_x=float(px), pitch_y=float(py), rotation=float(theta), offset_x=float(ox),
                        offset_y=float(oy), hex_shift=0.5 if kind == "hex" else 0.0, n_rows=1, n_cols=1)
    try:
        model = lftoolbox_block(lattice, shape)
    except ValueError:
        raise ValueError("no lenslet grid could be found: the fitted grid has no lenslet inside the image") from None
    # the block's lenslet (0, 0) in the oblique indices of q: row j, doubled column k2 (2k ≡ j mod 2 on a hex grid)
    j_min, c = (int(v) for v in lattice.nearest_index(np.array([model.offset_y, model.offset_x])))
    k2_ref = 2 * c + (j_min % 2 if kind == "hex" else 0)
    return model, (j_min, k2_ref, int(round(2 * model.hex_shift)))


def _covering_model(q: np.ndarray, kind: str, shape: tuple[int, int]) -> tuple[GridModel, tuple[int, int, int]]:
    """A strongly rotated lattice's block: every lattice point whose centre lies in the image
    (``-0.5 ≤ y < H - 0.5``, same for x) has ``0 ≤ r < n_rows``, ``0 ≤ c < n_cols`` (some model
    centres near the corners fall outside the image)."""
    hh, ww = shape
    oy, ox, theta, px, py = q
    cos, sin = np.cos(theta), np.sin(theta)
    corners = np.array([[-0.5, -0.5], [-0.5, ww - 0.5], [hh - 0.5, -0.5], [hh - 0.5, ww - 0.5]])
    lx = cos * (corners[:, 1] - ox) + sin * (corners[:, 0] - oy)
    ly = -sin * (corners[:, 1] - ox) + cos * (corners[:, 0] - oy)
    j_rng = np.arange(np.floor(ly.min() / py) - 1, np.ceil(ly.max() / py) + 2)
    k2_rng = np.arange(2 * np.floor(lx.min() / px) - 4, 2 * np.ceil(lx.max() / px) + 5)
    jj, k2 = np.meshgrid(j_rng, k2_rng, indexing="ij")
    # a lattice point has 2k ≡ j (mod 2) on a hex grid, 2k even on a square one
    valid = (k2 - (jj if kind == "hex" else 0)) % 2 == 0
    y, x = _model_xy(q, k2 / 2.0, jj)
    inside = valid & (y >= -0.5) & (y < hh - 0.5) & (x >= -0.5) & (x < ww - 0.5)
    if not inside.any():
        raise ValueError("no lenslet grid could be found: the fitted grid has no lenslet inside the image")
    j_in, k2_in = jj[inside].astype(np.int64), k2[inside].astype(np.int64)
    j_min, j_max = int(j_in.min()), int(j_in.max())
    even = (j_in - j_min) % 2 == 0
    k2_even = int(k2_in[even].min())
    if kind == "hex" and (~even).any():
        k2_odd = int(k2_in[~even].min())
        if k2_odd < k2_even:
            shift, k2_ref = -0.5, k2_odd + 1
        else:
            shift, k2_ref = 0.5, k2_even
    else:
        shift, k2_ref = (0.5 if kind == "hex" else 0.0), k2_even
    r_in = j_in - j_min
    c2 = k2_in - k2_ref - np.where(r_in % 2 == 1, int(round(2 * shift)), 0)
    n_cols = int(c2.max() // 2) + 1
    oy0, ox0 = _model_xy(q, np.array([k2_ref / 2.0]), np.array([float(j_min)]))
    model = GridModel(
        kind=kind,
        pitch_x=float(px),
        pitch_y=float(py),
        rotation=float(theta),
        offset_x=float(ox0[0]),
        offset_y=float(oy0[0]),
        hex_shift=float(shift),
        n_rows=j_max - j_min + 1,
        n_cols=n_cols,
    )
    return model, (j_min, k2_ref, int(round(2 * shift)))


def to_model_index(ij: np.ndarray, h: float, mapping: tuple[int, int, int]) -> np.ndarray:
    """Map oblique indices ``(i, j)`` to the model's ``(row, col)``."""
    j_min, k2_ref, shift2 = mapping
    i, j = ij[:, 0], ij[:, 1]
    k2 = 2 * i + (j if h else 0)
    r = j - j_min
    c2 = k2 - k2_ref - np.where(r % 2 == 1, shift2, 0)
    return np.column_stack([r, c2 // 2]).astype(np.int64)
