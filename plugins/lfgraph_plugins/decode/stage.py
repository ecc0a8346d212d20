"""Stage ``lenslet-decode``: a raw lenslet capture + its lenslet grid → a light field."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal, Mapping

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import (ATTR_CAMERA, ATTR_GRID, ATTR_GROUND_TRUTH, ATTR_RAW_BAYER, ATTR_RAW_BLACK,
                           ATTR_RAW_CCM, ATTR_RAW_LENSLET_HINT, ATTR_RAW_SOURCE_FILE, ATTR_RAW_WHITE,
                           ATTR_RAW_WHITE_BALANCE, ATTR_ROIS, DARK_VAR, LF_DIMS, LF_VAR, RAW_VAR,
                           WEIGHT_DIMS, WHITE_VAR, check_light_field, json_attr, make_light_field)
from lfgraph_plugins.lenslet.grid_model import GridModel
from lfgraph_plugins.readers.raw_args import Level

#: Attr of a raw dataset giving grid hints for estimation: ``{"kind": "hex"|"square", "pitch": px}``,
#: and optionally the camera's decode default ``"n_views"`` (used when the stage's own is unset).
ATTR_LENSLET_HINT = ATTR_RAW_LENSLET_HINT
#: Views per angular axis when neither the stage params nor the raw's lenslet hint give them.
DEFAULT_N_VIEWS = 15


class LensletDecodeParams(Params):
    n_views: Annotated[int, Field(ge=1, le=99)] | None = Field(
        None, description="views per angular axis (15 Illum, 9 F01); default the raw's lenslet_hint 'n_views' "
                          "(a per-camera catalog arg), else 15")
    view_step: Annotated[float, Field(gt=0, description="raw px between views; default pitch_x/(n_views+1)")] | None = None
    aperture_radius: Annotated[float, Field(gt=0, description="view mask radius in view units; default (n_views+1)/2")] | None = None
    mask_views: bool = Field(True, description="zero the views outside the circular aperture (LFToolbox)")
    white_floor: Annotated[float, Field(gt=0, lt=1)] = 0.05
    gain: Annotated[float, Field(gt=0)] | Literal["auto"] = 1.0
    devignette: bool = True
    interpolation: Literal["linear", "cubic"] = "linear"
    edge_aware_demosaic: bool = False
    bayer: str | None = Field(None, description="override the raw's bayer_pattern (e.g. 'BGGR', 'mono')")
    black_level: Level | None = Field(None, description="override the raw's black level")
    white_level: Level | None = Field(None, description="override the raw's white level")
    contact_sheet: bool = Field(True, description="write views.png into the node's artifacts")


class LensletDecode(Stage):
    id = "lenslet-decode"
    version = "1"
    metadata_keys = ()
    description = (
        "Decode a raw lenslet image (Dansereau simple decode): dark/black removal, ÷ white image, demosaic, "
        "rotate+scale so lenslet centres lie on an integer grid, slice views, de-hex and square the pixels."
    )
    Params = LensletDecodeParams
    inputs = ("raw",)
    optional_inputs = ("grid",)
    outputs = {"lf": LF_DIMS, "weight": WEIGHT_DIMS}

    def run(self, inputs: Mapping[str, xr.Dataset], params: LensletDecodeParams, ctx) -> xr.Dataset:
        from lfgraph_plugins.decode.contact import contact_sheet  # kernels load when the stage runs
        from lfgraph_plugins.decode.demosaic import normalise_pattern
        from lfgraph_plugins.decode.models import DecodeOptions, LensletGeometry, RawLevels
        from lfgraph_plugins.decode.pipeline import decode_lenslet

        raw_ds = inputs["raw"]
        if LF_VAR in raw_ds and RAW_VAR not in raw_ds:
            # an already decoded capture passes through, so one pipeline can mix raw and decoded sources
            check_light_field(raw_ds, what="input 'raw' (already a light field)")
            return raw_ds.assign_attrs({"decode": {"passed_through": "input was already a light field"}})
        if RAW_VAR not in raw_ds:
            raise ValueError(f"input 'raw': no variable {RAW_VAR!r} (has {sorted(raw_ds.data_vars)})")
        # each array is read (and its chunks verified) once: a lazily opened store re-reads on every access
        raw = np.asarray(raw_ds[RAW_VAR].values)
        white = np.asarray(raw_ds[WHITE_VAR].values) if WHITE_VAR in raw_ds else None
        grid, grid_source = resolve_grid(raw_ds, inputs.get("grid"), cache_dir=ctx.cache_dir,
                                         loaded={RAW_VAR: raw, WHITE_VAR: white})
        dark = np.asarray(raw_ds[DARK_VAR].values) if DARK_VAR in raw_ds else None
        bayer = params.bayer if params.bayer is not None else raw_ds.attrs.get(ATTR_RAW_BAYER, "mono")
        black = params.black_level if params.black_level is not None else raw_ds.attrs.get(ATTR_RAW_BLACK, 0.0)
        wlevel = params.white_level if params.white_level is not None else raw_ds.attrs.get(ATTR_RAW_WHITE)
        radius = params.aperture_radius if params.mask_views else np.inf
        n_views, n_views_source = resolve_n_views(params.n_views, raw_ds.attrs.get(ATTR_LENSLET_HINT))
        wattrs = raw_ds[WHITE_VAR].attrs if white is not None else {}
        white_levels = ((wattrs[ATTR_RAW_BLACK], wattrs[ATTR_RAW_WHITE])
                        if ATTR_RAW_BLACK in wattrs and ATTR_RAW_WHITE in wattrs else None)
        lf, weight, info = decode_lenslet(
            raw, white=white, dark=dark,
            geometry=LensletGeometry(grid=grid, n_views=n_views, view_step=params.view_step, aperture_radius=radius),
            levels=RawLevels(bayer=bayer, black_level=black, white_level=wlevel, white_levels=white_levels),
            options=DecodeOptions(white_floor=params.white_floor, gain=params.gain, devignetting=params.devignette,
                                  interpolation=params.interpolation, edge_aware_demosaic=params.edge_aware_demosaic),
        )
        info["grid_source"] = grid_source
        info["n_views_source"] = n_views_source
        if not params.mask_views:
            info["aperture_radius"] = None
        colour = "mono" if not normalise_pattern(bayer) else "camera RGB" + (
            ", normalised by the white image" if info["devignetted"] else "") + " (no white balance / colour matrix applied)"
        attrs: dict[str, Any] = {ATTR_GRID: grid.to_attrs(), "decode": info, "colour": colour}
        for key in (ATTR_CAMERA, "lens", ATTR_RAW_WHITE_BALANCE, ATTR_RAW_CCM, ATTR_RAW_BAYER, ATTR_RAW_SOURCE_FILE,
                    "capture", ATTR_GROUND_TRUTH, ATTR_ROIS):
            if key in raw_ds.attrs:
                attrs[key] = raw_ds.attrs[key]
        ds = make_light_field(lf, weight=weight, attrs=json_attr(attrs))
        if params.contact_sheet:
            contact_sheet(lf, ctx.artifact("views.png"))
        return ds

    def summarize(self, ds: xr.Dataset, ctx) -> list[str]:
        info = ds.attrs.get("decode", {})
        n = ds.sizes
        if "passed_through" in info:
            return [f"{n['u']}×{n['v']} views of {n['y']}×{n['x']} px: already decoded, passed through"]
        secs = info.get("seconds", {})
        return [f"decoded {n['u']}×{n['v']} views of {n['y']}×{n['x']} px in {secs.get('total', float('nan')):.2f} s "
                f"(grid: {info.get('grid_source', '?')})"]


def resolve_n_views(n_views: int | None, hint: Any) -> tuple[int, str]:
    """Views per angular axis: the stage's ``n_views`` if set, else the raw's lenslet hint
    ``n_views`` (a per-camera default from the catalog), else :data:`DEFAULT_N_VIEWS`.

    Returns
    -------
    (int, str)
        The count and where it came from (``"params"``, ``"lenslet_hint"`` or ``"default"``).

    Raises
    ------
    ValueError
        When the hint's ``n_views`` is not an integer in 1 … 99.
    """
    if n_views is not None:
        return int(n_views), "params"
    value = hint.get("n_views") if isinstance(hint, Mapping) else None
    if value is None:
        return DEFAULT_N_VIEWS, "default"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or int(value) != value or not 1 <= value <= 99:
        raise ValueError(f"input 'raw': attr {ATTR_LENSLET_HINT!r} has n_views {value!r}; expected an integer 1 … 99")
    return int(value), "lenslet_hint"


def resolve_grid(raw_ds: xr.Dataset, grid_ds: xr.Dataset | None, *,
                 cache_dir: Path | None = None, loaded: Mapping[str, Any] | None = None) -> tuple[GridModel, str]:
    """The lenslet grid: the ``grid`` input's ``lenslet_grid`` attrs, else the raw's, else an
    estimate from the white (or raw) image using the raw's ``lenslet_hint`` — through the
    white-image grid database in ``cache_dir`` (:mod:`lfgraph_plugins.lenslet.grid_cache`):
    estimated once per white image. ``loaded`` maps variable names to arrays the caller has
    already read from ``raw_ds`` (so a lazily opened store is not read a second time).

    Returns
    -------
    (GridModel, str)
        The grid and where it came from (recorded in the output attrs).

    Raises
    ------
    ValueError
        When the grid attrs are missing or malformed, or no grid is given and it cannot be
        estimated.
    """
    if grid_ds is not None:
        if ATTR_GRID not in grid_ds.attrs:
            raise ValueError(f"input 'grid': no {ATTR_GRID!r} attr (expected the output of stage lenslet-grid)")
        return parse_grid(grid_ds.attrs[ATTR_GRID], what="input 'grid'"), "input 'grid'"
    if ATTR_GRID in raw_ds.attrs:
        return parse_grid(raw_ds.attrs[ATTR_GRID], what="input 'raw'"), "input 'raw' attrs"
    from lfgraph_plugins.lenslet.grid_cache import cached_estimate

    hint = dict(raw_ds.attrs.get(ATTR_LENSLET_HINT) or {})
    name = WHITE_VAR if WHITE_VAR in raw_ds else RAW_VAR
    image = (loaded or {}).get(name)
    image = np.asarray(raw_ds[name].values) if image is None else image
    est, reused = cached_estimate(image, cache_dir=cache_dir, kind=hint.get("kind"),
                                  approx_pitch=hint.get("pitch"), what=f"input 'raw' variable {name!r}")
    from lfgraph_plugins.lenslet.judge import judge_grid

    judge_grid(est, hint, what=str(raw_ds.attrs.get(ATTR_RAW_SOURCE_FILE, "input 'raw'")), source=name)
    return est.model, f"{'grid cache' if reused else 'estimated'} from {name!r}"


def parse_grid(attrs: Any, *, what: str) -> GridModel:
    try:
        return GridModel.from_attrs(dict(attrs))
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{what}: malformed {ATTR_GRID!r} attr ({type(exc).__name__}: {exc})") from None
