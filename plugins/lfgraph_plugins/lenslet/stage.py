"""Stage ``lenslet-grid``: estimate the lenslet grid of a raw capture (white image if present)."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import (ATTR_GRID, ATTR_RAW_LENSLET_HINT, ATTR_RAW_SOURCE_FILE, DARK_VAR, RAW_DIMS, RAW_VAR,
                           WHITE_VAR, json_attr)

CENTRES_DIMS = ("lens_row", "lens_col", "yx")
DETECTED_DIMS = ("n", "yx")
INDEX_DIMS = ("n", "rc")


class LensletGridParams(Params):
    kind: Literal["hex", "square"] | None = Field(None, description="grid kind; auto-detected when null")
    approx_pitch: Annotated[float, Field(ge=3.0)] | None = Field(
        None, description="expected lenslet pitch in pixels; default the capture's metadata (lenslet_hint), "
                          "else estimated from the spectrum"
    )
    overlay_crop: Annotated[tuple[int, int, int, int], Field(description="[y0, y1, x0, x1]")] | None = Field(
        None, description="window of grid_overlay.png; default 16 lenslets at the image centre"
    )


def _image(ds: xr.Dataset) -> tuple[np.ndarray, str]:
    """The image to estimate on: ``white`` (dark-subtracted) if present, else ``raw``."""
    name = WHITE_VAR if WHITE_VAR in ds else RAW_VAR
    if name not in ds:
        raise ValueError(f"input 'raw': no variable 'white' or {RAW_VAR!r} (has {sorted(ds.data_vars)})")
    var = ds[name]
    if tuple(var.dims) != RAW_DIMS:
        raise ValueError(f"input 'raw': {name!r} has dims {var.dims}, expected {RAW_DIMS}")
    image = np.asarray(var.values, dtype=np.float32)
    if DARK_VAR in ds:
        dark = ds[DARK_VAR]
        if tuple(dark.dims) != RAW_DIMS or dark.shape != var.shape:
            raise ValueError(f"input 'raw': 'dark' {dark.dims} {dark.shape} does not match {name!r} {var.shape}")
        image = image - np.asarray(dark.values, dtype=np.float32)
    return image, name


def lenslet_hint(ds: xr.Dataset) -> dict:
    """The capture's metadata grid (``{kind, pitch px, rotation rad}``, any of them), or ``{}``."""
    hint = ds.attrs.get(ATTR_RAW_LENSLET_HINT)
    if isinstance(hint, str):
        import json

        hint = json.loads(hint)
    return {k: hint[k] for k in ("kind", "pitch", "rotation") if hint.get(k) is not None} \
        if isinstance(hint, dict) else {}


def capture_name(ds: xr.Dataset, ctx) -> str:
    """The capture in messages: its file when the reader recorded one, else the catalog name."""
    source = ds.attrs.get(ATTR_RAW_SOURCE_FILE)
    capture = getattr(ctx, "capture", None)
    return f"{source} (capture {capture!r})" if source and capture else str(source or f"capture {capture!r}")


class LensletGrid(Stage):
    id = "lenslet-grid"
    version = "1"
    metadata_keys = ()
    description = (
        "Estimate the lenslet grid (sub-pixel centres, pitch, rotation, hex/square) from the white "
        "image, or the raw image when there is none; fit a regular GridModel; write an overlay PNG. "
        "Estimated once per white image: reused from the workdir's grid database by content."
    )
    Params = LensletGridParams
    inputs = ("raw",)
    outputs = {"centres": CENTRES_DIMS, "detected": DETECTED_DIMS, "detected_index": INDEX_DIMS}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.lenslet.grid_cache import cached_estimate  # kernels load when the stage runs
        from lfgraph_plugins.lenslet.overlay import write_overlay

        from lfgraph_plugins.lenslet.judge import judge_grid

        image, source = _image(inputs["raw"])
        hint = lenslet_hint(inputs["raw"])
        kind = params.kind or hint.get("kind")
        approx_pitch = params.approx_pitch or hint.get("pitch")
        est, reused = cached_estimate(image, cache_dir=ctx.cache_dir, kind=kind,
                                      approx_pitch=approx_pitch, what=f"input 'raw'.{source}")
        # refused before anything is written: a grid locked onto the scene's texture decodes garbage
        judge_grid(est, hint, what=capture_name(inputs["raw"], ctx), source=source)
        model = est.model
        write_overlay(ctx.artifact("grid_overlay.png"), image, est, crop=params.overlay_crop)
        attrs = est.attrs()
        attrs.update(source=source, dark_subtracted=DARK_VAR in inputs[RAW_VAR], notes=list(est.notes),
                     from_grid_cache=reused)
        return xr.Dataset(
            {
                "centres": (CENTRES_DIMS, model.centres()),
                "detected": (DETECTED_DIMS, est.centres),
                "detected_index": (INDEX_DIMS, est.index.astype(np.int32)),
                "detected_inlier": (("n",), est.inlier),
            },
            coords={
                "lens_row": np.arange(model.n_rows),
                "lens_col": np.arange(model.n_cols),
                "yx": ["y", "x"],
                "rc": ["row", "col"],
            },
            attrs={ATTR_GRID: json_attr(attrs)},
        )
