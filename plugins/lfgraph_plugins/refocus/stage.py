"""Stage ``focal-stack``: refocus a light field at every α of a grid."""

from __future__ import annotations

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import FOCAL_STACK_DIMS, FOCAL_STACK_VAR, json_attr, lf_arrays
from lfgraph.params import AlphaRange, AlphaSpec, alpha_values
from lfgraph_plugins.refocus.grid import PAPER_ALPHA

WEIGHT_SUM_VAR = "weight_sum"


class FocalStackParams(Params):
    alpha: AlphaSpec = Field(
        default=AlphaRange(**PAPER_ALPHA),
        description="α grid {start, stop, step} (MATLAB colon semantics) or an explicit list",
    )


class FocalStack(Stage):
    id = "focal-stack"
    version = "2"  # 2: the variable is ``focal_stack`` (was ``stack``)
    metadata_keys = ()
    description = (
        "Refocus by bilinear shift-and-sum (replicated borders, weight-normalised) at every α "
        "of a grid: the paper's focal stack (default α = −2:0.21:2)."
    )
    Params = FocalStackParams
    inputs = ("lf",)
    outputs = {FOCAL_STACK_VAR: FOCAL_STACK_DIMS, WEIGHT_SUM_VAR: ("alpha", "y", "x")}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.refocus.shift_sum import count_nonfinite, focal_stack  # kernels load when the stage runs

        ds = inputs["lf"]
        lf, weight, u, v = lf_arrays(ds)
        bad = count_nonfinite(lf)
        if bad:
            raise ValueError(f"input 'lf' of capture {ctx.capture!r}: {bad} NaN/inf light-field samples")
        alphas = alpha_values(params.alpha)
        stack, wsum = focal_stack(lf, alphas=alphas, u=u, v=v, weight=weight)
        return stack_dataset(ds, stack, wsum, alphas)


def stack_dataset(ds: xr.Dataset, stack: np.ndarray, wsum: np.ndarray, alphas) -> xr.Dataset:
    """Wrap a focal stack as a dataset with ``focal_stack`` and ``weight_sum``, coordinates from ``ds``.

    Parameters
    ----------
    ds : xarray.Dataset
        The light field the stack was computed from (its ``y``, ``x``, ``channel`` coordinates
        and non-provenance attrs are kept).
    stack : numpy.ndarray
        ``(alpha, y, x, channel)`` float32.
    wsum : numpy.ndarray
        ``(alpha, y, x)`` float32 weight sums.
    alphas : array_like
        The α values.

    Returns
    -------
    xarray.Dataset
    """
    attrs = {k: val for k, val in ds.attrs.items() if not str(k).startswith("lfgraph:")}
    attrs["refocus"] = json_attr(
        {"method": "bilinear shift-and-sum", "border": "replicate", "sample": "(y + alpha*u, x + alpha*v)"}
    )
    return xr.Dataset(
        {
            FOCAL_STACK_VAR: (FOCAL_STACK_DIMS, stack),
            WEIGHT_SUM_VAR: (("alpha", "y", "x"), wsum),
        },
        coords={
            "alpha": np.asarray(alphas, dtype=np.float64),
            "y": ds["y"].values,
            "x": ds["x"].values,
            "channel": ds["channel"].values,
        },
        attrs=json_attr(attrs),
    )
