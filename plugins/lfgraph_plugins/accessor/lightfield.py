"""The ``ds.lf`` xarray accessor: light fields and focal stacks in a notebook.

Any :class:`xarray.Dataset` that follows :mod:`lfgraph.model` (a light field ``lf`` with dims
``(u, v, y, x, channel)``, or a focal stack ``focal_stack`` with dims ``(alpha, y, x, channel)``)
gets ``ds.lf`` once :mod:`lfgraph_plugins` is imported (``lfgraph.open`` imports it):

* :meth:`LightFieldAccessor.central_view`, :meth:`~LightFieldAccessor.view` — one view;
* :meth:`~LightFieldAccessor.refocus`, :meth:`~LightFieldAccessor.focal_stack` — shift-and-sum
  with the focal-stack stage's own kernel (:mod:`lfgraph_plugins.refocus.shift_sum`), so the
  results are identical to the stage's; lazy when the light field is a dask array;
* :meth:`~LightFieldAccessor.at`, :meth:`~LightFieldAccessor.sharpness`,
  :meth:`~LightFieldAccessor.best_alpha` — on a focal stack: one slice, the Tenengrad curve of a
  ROI (paper eq. 12) and its peak;
* :meth:`~LightFieldAccessor.plot` — a contact sheet of the views, or a ROI's sharpness curve.

A ROI is ``[y0, y1, x0, x1]`` (half-open pixel ranges) or the name of one of the dataset's
``rois`` attr.

Examples
--------
>>> import numpy as np
>>> from lfgraph.model import make_light_field
>>> import lfgraph_plugins.accessor
>>> ds = make_light_field(np.ones((3, 3, 4, 5, 1), np.float32))
>>> ds.lf.central_view().dims
('y', 'x', 'channel')
>>> float(ds.lf.refocus(0.5).mean())
1.0
>>> stack = ds.lf.focal_stack([-1.0, 0.0, 1.0])
>>> stack.lf.at(0.0).shape
(4, 5, 1)
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import xarray as xr

from lfgraph.model import ATTR_ROIS, FOCAL_STACK_VAR, LF_DIMS, LF_VAR, FOCAL_STACK_DIMS, WEIGHT_VAR, centre_view

#: Tolerance when matching an α to a focal stack's ``alpha`` coordinate.
ALPHA_MATCH_TOL = 1e-6


def _require(ds: xr.Dataset, var: str, dims: tuple[str, ...], what: str) -> xr.DataArray:
    """Return ``ds[var]`` after checking it has exactly ``dims``; a ValueError names what is missing."""
    if var not in ds.data_vars:
        raise ValueError(f"ds.lf.{what} needs a {var!r} variable with dims {dims} (lfgraph.model); "
                         f"the dataset has {sorted(map(str, ds.data_vars))}")
    got = tuple(ds[var].dims)
    missing = [d for d in dims if d not in got]
    if missing or got != dims:
        raise ValueError(f"ds.lf.{what}: {var!r} has dims {got}, need {dims}"
                         + (f" (missing {', '.join(map(repr, missing))})" if missing else ""))
    for dim in dims:
        if dim in ("u", "v", "alpha") and dim not in ds.coords:
            raise ValueError(f"ds.lf.{what}: dim {dim!r} has no coordinate (view offsets / α values)")
    return ds[var]


def _stack_var(ds: xr.Dataset, what: str) -> xr.DataArray:
    """The focal-stack variable (``focal_stack``, or ``stack`` of older stores)."""
    if FOCAL_STACK_VAR not in ds.data_vars and "stack" in ds.data_vars:
        return _require(ds, "stack", FOCAL_STACK_DIMS, what)
    return _require(ds, FOCAL_STACK_VAR, FOCAL_STACK_DIMS, what)


def _roi_box(ds: xr.Dataset, roi, shape: tuple[int, int]) -> tuple[slice, slice]:
    """Validate ``roi`` (a box or a name of ``ds.attrs['rois']``) against ``shape``; return its slices."""
    from lfgraph.params import check_roi
    from lfgraph_plugins.quality.images import parse_rois

    name = "roi"
    if isinstance(roi, str):
        rois = parse_rois(ds.attrs.get(ATTR_ROIS), what="ds.lf")
        if roi not in rois:
            raise ValueError(f"ds.lf: no ROI named {roi!r} (the dataset's rois: {sorted(rois) or 'none'})")
        name, roi = roi, rois[roi]
    box = [int(c) for c in roi]
    if len(box) != 4:
        raise ValueError(f"ds.lf: a ROI is [y0, y1, x0, x1], got {list(roi)!r}")
    return check_roi(name, box, shape)


def _lazy(func, shapes_dtypes, *args, **kwargs):
    """Run ``func`` (returning a tuple of arrays) as one dask task; dask arrays of the given shapes."""
    import dask
    import dask.array as da

    task = dask.delayed(func, nout=len(shapes_dtypes))(*args, **kwargs)
    return tuple(da.from_delayed(part, shape=shape, dtype=dtype)
                 for part, (shape, dtype) in zip(task, shapes_dtypes))


def _check_peak(roi, grid: np.ndarray, values: np.ndarray) -> None:
    """Refuse a flat curve or one sharpest at either end of its α grid (``grid`` ascending)."""
    if not np.isfinite(values).all() or np.ptp(values) <= 0:
        raise ValueError(f"ds.lf.best_alpha(): the sharpness curve of ROI {roi!r} is flat or not finite")
    k = int(np.argmax(values))
    if grid.size < 3 or k in (0, grid.size - 1):
        raise ValueError(f"ds.lf.best_alpha(): ROI {roi!r} is sharpest at the grid's end (α = {grid[k]:g} "
                         f"of {grid.min():g} … {grid.max():g}); its best α may lie outside it")


@xr.register_dataset_accessor("lf")
class LightFieldAccessor:
    """``ds.lf``: light-field and focal-stack operations on a dataset following :mod:`lfgraph.model`.

    Parameters
    ----------
    ds : xarray.Dataset
        A light field (``lf``, optional ``weight``) or a focal stack (``focal_stack``).
    """

    def __init__(self, ds: xr.Dataset):
        self._ds = ds

    # -- light fields -------------------------------------------------------------------------
    def central_view(self) -> xr.DataArray:
        """The centre view ``(y, x, channel)``: offset 0, or −½ for an even count (:func:`lfgraph.model.centre_view`).

        Returns
        -------
        xarray.DataArray
        """
        lf = _require(self._ds, LF_VAR, LF_DIMS, "central_view()")
        iu, iv = centre_view(self._ds)
        return lf.isel(u=iu, v=iv)

    def view(self, u: float, v: float) -> xr.DataArray:
        """The view at offsets ``(u, v)`` (coordinate values, not indices).

        Parameters
        ----------
        u, v : float
            View-row and view-column offsets from the optical centre.

        Returns
        -------
        xarray.DataArray
            ``(y, x, channel)``.
        """
        lf = _require(self._ds, LF_VAR, LF_DIMS, "view()")
        for dim, value in (("u", u), ("v", v)):
            offsets = np.asarray(self._ds[dim].values, dtype=float)
            if not np.any(np.abs(offsets - float(value)) < ALPHA_MATCH_TOL):
                raise ValueError(f"ds.lf.view(): no view at {dim} = {value} (offsets {offsets.min():g} … "
                                 f"{offsets.max():g} in {offsets.size} views)")
        return lf.sel(u=float(u), v=float(v), method="nearest")

    def focal_stack(self, alphas: Sequence[float]) -> xr.Dataset:
        """Refocus at every α with the focal-stack stage's kernel and wrap it as that stage does.

        Parameters
        ----------
        alphas : sequence of float
            Refocus parameters (pixels per unit view offset, :mod:`lfgraph.model`).

        Returns
        -------
        xarray.Dataset
            ``focal_stack (alpha, y, x, channel)`` and ``weight_sum (alpha, y, x)``; dask-backed
            (nothing computed yet) when the light field is.
        """
        from lfgraph_plugins.refocus.shift_sum import focal_stack
        from lfgraph_plugins.refocus.stage import stack_dataset

        ds = self._ds
        lf = _require(ds, LF_VAR, LF_DIMS, "focal_stack()")
        alphas = np.atleast_1d(np.asarray(alphas, dtype=np.float64))
        if alphas.ndim != 1 or alphas.size == 0 or not np.all(np.isfinite(alphas)):
            raise ValueError(f"ds.lf.focal_stack(): alphas must be a non-empty list of finite numbers, got {alphas!r}")
        weight = ds[WEIGHT_VAR].data if WEIGHT_VAR in ds.data_vars else None
        kwargs = dict(alphas=alphas, u=ds["u"].values, v=ds["v"].values, weight=weight)
        if lf.chunks is None and (weight is None or isinstance(weight, np.ndarray)):
            stack, wsum = focal_stack(lf.values, **kwargs)
        else:
            nu, nv, ny, nx, nc = lf.shape
            shapes = (((alphas.size, ny, nx, nc), np.float32), ((alphas.size, ny, nx), np.float32))
            stack, wsum = _lazy(focal_stack, shapes, lf.data, **kwargs)
        return stack_dataset(ds, stack, wsum, alphas)

    def refocus(self, alpha: float) -> xr.DataArray:
        """The image refocused at one α (``(y, x, channel)``, coordinate ``alpha``).

        Parameters
        ----------
        alpha : float
            Refocus parameter; 0 keeps the captured focal plane.

        Returns
        -------
        xarray.DataArray
        """
        return self.focal_stack([float(alpha)])[FOCAL_STACK_VAR].isel(alpha=0)

    # -- focal stacks -------------------------------------------------------------------------
    def at(self, alpha: float) -> xr.DataArray:
        """The focal-stack slice at ``alpha`` (one of the stack's α values).

        Raises
        ------
        ValueError
            When ``alpha`` is not one of the stack's α values, naming their range.
        """
        stack = _stack_var(self._ds, "at()")
        alphas = np.asarray(self._ds["alpha"].values, dtype=float)
        hit = np.flatnonzero(np.abs(alphas - float(alpha)) <= ALPHA_MATCH_TOL)
        if hit.size == 0:
            raise ValueError(f"ds.lf.at(): α = {alpha} is not in the stack ({alphas.size} α from "
                             f"{alphas.min():g} to {alphas.max():g}); refocus the light field with ds.lf.refocus()")
        return stack.isel(alpha=int(hit[0]))

    def sharpness(self, roi) -> xr.DataArray:
        """Tenengrad (paper eq. 12) of a ROI in every slice of the focal stack.

        Parameters
        ----------
        roi : [y0, y1, x0, x1] or str
            Half-open pixel box, or the name of one of the dataset's ``rois``.

        Returns
        -------
        xarray.DataArray
            ``(alpha,)`` float64, named ``tenengrad``.
        """
        from lfgraph_plugins.quality.metrics import tenengrad

        stack = _stack_var(self._ds, "sharpness()")
        ry, rx = _roi_box(self._ds, roi, stack.shape[1:3])
        crop = np.asarray(stack.isel(y=ry, x=rx).values)
        values = np.array([tenengrad(img) for img in crop], dtype=np.float64)
        return xr.DataArray(values, dims=("alpha",), coords={"alpha": self._ds["alpha"].values}, name="tenengrad")

    def best_alpha(self, roi, alphas: Sequence[float] | None = None) -> float:
        """The sharpest α of a ROI.

        On a **light field**, the alpha-search stage's own search (:func:`search_alpha`: the
        Tenengrad argmax over ``alphas``, then a cubic-spline refinement free of pixel locking);
        ``alphas`` defaults to that stage's grid. On a **focal stack**, the parabola vertex
        through the sharpest slice and its neighbours. A bilinear focal stack pixel-locks: views
        shifted by whole pixels stay sharp, so its curve leans towards α where every ``α·u`` is an
        integer (α = 0, ±1 …) by up to about a grid step; search the light field for the
        accurate α.

        Parameters
        ----------
        roi : [y0, y1, x0, x1] or str
            Half-open pixel box, or the name of one of the dataset's ``rois``.
        alphas : sequence of float, optional
            Light fields only: the search grid.

        Returns
        -------
        float

        Raises
        ------
        ValueError
            When the sharpest sample is the first or last of the grid (the peak may lie
            outside it), or the curve is flat.
        """
        if LF_VAR in self._ds.data_vars:
            return self._search_light_field(roi, alphas)
        if alphas is not None:
            raise ValueError("ds.lf.best_alpha(): a focal stack has its own α; alphas= is for light fields")
        from lfgraph_plugins.alpha_search.search import grid_step, parabola_peak

        curve = self.sharpness(roi)
        order = np.argsort(curve["alpha"].values)
        grid, values = curve["alpha"].values.astype(float)[order], curve.values[order]
        _check_peak(roi, grid, values)
        step = grid_step(grid) or float(np.min(np.diff(grid)))
        return parabola_peak(grid, values, halfwidth=step)

    def _search_light_field(self, roi, alphas) -> float:
        """:meth:`best_alpha` of a light field through the alpha-search kernel."""
        from lfgraph.params import AlphaRange
        from lfgraph_plugins.refocus.grid import PAPER_ALPHA
        from lfgraph_plugins.alpha_search.search import search_alpha

        ds = self._ds
        lf = _require(ds, LF_VAR, LF_DIMS, "best_alpha()")
        ry, rx = _roi_box(ds, roi, lf.shape[2:4])
        grid = AlphaRange(**PAPER_ALPHA).values() if alphas is None else np.asarray(alphas, dtype=np.float64)
        weight = ds[WEIGHT_VAR].values if WEIGHT_VAR in ds.data_vars else None
        box = [ry.start, ry.stop, rx.start, rx.stop]
        result = search_alpha(np.asarray(lf.values), u=ds["u"].values, v=ds["v"].values, rois={"roi": box},
                              alphas=grid, weight=weight)
        _check_peak(roi, result.alphas, result.sharpness[0])
        if not np.isfinite(result.alpha_refined[0]):
            raise ValueError(f"ds.lf.best_alpha(): ROI {roi!r}: {result.reason[0]}")
        return float(result.alpha_refined[0])

    # -- plots --------------------------------------------------------------------------------
    def plot(self, roi=None, *, max_views: int = 5):
        """A contact sheet of a light field's views, or a focal stack ROI's sharpness curve.

        Parameters
        ----------
        roi : [y0, y1, x0, x1] or str, optional
            For a focal stack: the ROI whose Tenengrad curve is drawn (with its best α).
        max_views : int, keyword-only
            Views per side of the contact sheet (evenly spaced, ends included).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from lfgraph_plugins.accessor.plots import contact_sheet, sharpness_plot

        if LF_VAR in self._ds.data_vars:
            return contact_sheet(_require(self._ds, LF_VAR, LF_DIMS, "plot()"), max_views=max_views)
        if roi is None:
            raise ValueError("ds.lf.plot(): a focal stack is plotted as a ROI's sharpness curve: pass roi=")
        curve = self.sharpness(roi)
        try:
            best = self.best_alpha(roi)
        except ValueError:
            best = None
        return sharpness_plot(curve, best=best, title=f"ROI {roi}")
