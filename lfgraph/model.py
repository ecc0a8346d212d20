"""The shared data model, and only that: dims, coordinates, variable and attr names, α.

This module is the single authoritative definition of what every stage and reader exchanges.
Stages import from here rather than spelling dimension names or attribute keys themselves.
Conventions of one plugin live in that plugin: LFToolbox's ``(t, s, v, u)`` wording and slopes in
the baselines (:mod:`lfgraph_plugins.baselines.alpha`), the view file names in export
(:mod:`lfgraph_plugins.export.names`), the paper's α grid in refocus.

Light field
-----------
An :class:`xarray.Dataset` with data variable ``lf`` of dims ``("u", "v", "y", "x", "channel")``,
float32, radiometrically linear, nominally in [0, 1]:

* ``u`` is the view row (top → bottom) and ``v`` the view column (left → right). Their
  coordinates are view offsets from the optical centre: ``-7 … 7`` for 15 views, ``-6 … 6`` for
  13 and half-integers for even counts (``-4.5 … 4.5`` for 10). Dropping border views is a
  coordinate selection.
* ``y`` / ``x`` are the pixel row / column of each sub-aperture image.
* ``channel`` is labelled ``"R", "G", "B"`` (or ``"L"`` for mono).

These four names mean only that, everywhere in the code: other axes get other names (a lenslet
is ``(r, c)`` of the grid, the lattice basis vectors are ``a``, ``b``, raw sensor pixels are
``(row, col)``).

The centre view
---------------
The optical centre is view offset ``(0, 0)``. Stages that need one actual view (a brightness
reference, the displayed view of a filtered light field, a comparison) take index
:func:`centre_view_index` along each view axis: ``(n − 1) // 2``, the view at offset 0 for an odd
count and the one at offset −½ for an even count (LFToolbox ``LFDisp``'s ``round(N/2)``, 1-based).
Refocused images (α) are always in the frame of offset 0, which for an even count lies between
views; :func:`centre_view` applies the same rule to a dataset's offset coordinates.

Focal stack
-----------
Variable ``focal_stack`` (:data:`FOCAL_STACK_VAR`), dims ``("alpha", "y", "x", "channel")``.
Stores written before the rename call it ``stack`` (it shadowed ``Dataset.stack``);
:func:`focal_stack_of` reads both.

Captures
--------
A **capture** is one entry of a data catalog: what a reader turns into a dataset (a light field,
a raw frame …). The word means that everywhere: the catalog's and a pipeline's ``captures:``, a
group's ``captures:`` list, a stage's ``per_capture:``, ``lfgraph run --captures``, the
``capture`` column of ``results.csv``, ``StageContext.capture`` and the store folder
``{workdir}/{capture}/{node}.zarr`` (attr :data:`ATTR_CAPTURE`). The stage input ``source`` is the
node that reads the capture. Config that still says *source* (``sources:``, ``per_source:``,
``--sources``) is read until the next release, with a warning.

Raw captures
------------
Variable ``raw`` (dims ``("row", "col")``, integers as stored), optional ``white`` and ``dark``
frames of the same shape; their attrs use the ``ATTR_RAW_*`` names below (Bayer pattern,
per-site black / white levels, bit depth …). Readers write and decoders read only these names.

An optional ``weight`` variable (dims ``u, v, y, x``, float32 in [0, 1]) gives each sample's
confidence; refocus and filters normalise by it.

α, the refocus parameter
------------------------
α is a shift in pixels per unit view offset (a disparity). The refocused image is the weighted
mean over views of view ``(u, v)`` sampled at ``(y + α·u, x + α·v)``. A scene point at ``p`` in
the centre view and at ``p + d·(u, v)`` in view ``(u, v)`` is sharp at ``α = d``; α = 0 keeps the
captured focal plane. For the HCI 4D benchmark (u = view row, v = view column) the sharp α is
**minus** the HCI disparity.
"""

from __future__ import annotations

import json
from typing import Any, Iterable

import numpy as np
import xarray as xr

LF_VAR = "lf"
WEIGHT_VAR = "weight"
FOCAL_STACK_VAR = "focal_stack"
LEGACY_FOCAL_STACK_VAR = "stack"  # stores written before the rename; read, never written
RAW_VAR = "raw"
WHITE_VAR = "white"  # white image (same sensor, diffuser) beside ``raw``
DARK_VAR = "dark"  # dark frame beside ``raw``

LF_DIMS = ("u", "v", "y", "x", "channel")
WEIGHT_DIMS = ("u", "v", "y", "x")
FOCAL_STACK_DIMS = ("alpha", "y", "x", "channel")
IMAGE_DIMS = ("y", "x", "channel")
RAW_DIMS = ("row", "col")

RGB = ("R", "G", "B")
MONO = ("L",)

# Provenance attrs written by the engine on every store.
ATTR_STAGE = "lfgraph:stage"
ATTR_STAGE_VERSION = "lfgraph:stage_version"
ATTR_PARAMS = "lfgraph:params"
ATTR_FINGERPRINT = "lfgraph:fingerprint"
ATTR_INPUTS = "lfgraph:inputs"
ATTR_COMPLETE = "lfgraph:complete"
ATTR_CAPTURE = "lfgraph:capture"
ATTR_SECONDS = "lfgraph:seconds"
ATTR_SIDE_FILES = "lfgraph:side_files"  # how many files the stage wrote in {node}.files (checked on reuse)
ATTR_STORE_BYTES = "lfgraph:store_bytes"  # set on inputs handed to a stage
ATTR_CODE = "lfgraph:code"  # {"distribution", "version", "digest", "files"} of the stage's code
ATTR_GROUP = "lfgraph:group"  # a group node's group (its capture is "_groups/{group}")
ATTR_MEMBERS = "lfgraph:members"  # a group node's member captures, in order
# Domain attrs shared by stages.
ATTR_CAMERA = "camera"
ATTR_GRID = "lenslet_grid"
ATTR_GROUND_TRUTH = "ground_truth"
ATTR_ROIS = "rois"
# Raw-capture attrs (on the dataset and, for its own levels, on the ``white`` frame).
ATTR_RAW_BAYER = "bayer_pattern"  # "GRBG", "RGGB", … or "mono"
ATTR_RAW_BLACK = "black"  # black level per CFA site (list of 4) or one number
ATTR_RAW_WHITE = "white"  # white (saturation) level per CFA site or one number
ATTR_RAW_BIT_DEPTH = "bit_depth"
ATTR_RAW_WHITE_BALANCE = "white_balance"  # per-site gains
ATTR_RAW_CCM = "ccm"  # 3×3 colour-correction matrix, row-major
ATTR_RAW_EXPOSURE_BIAS = "exposure_bias"
ATTR_RAW_DRIVER = "driver"  # the reader id that produced the capture
ATTR_RAW_SOURCE_FILE = "source_file"
ATTR_RAW_CAMERA_METADATA = "camera_metadata"  # the camera's own metadata, JSON text
ATTR_RAW_LENSLET_HINT = "lenslet_hint"  # grid kind / pitch / n_views known from the camera
ATTR_RAW_WHITE_IMAGE = "white_image"  # which white image the reader picked
ATTR_RAW_WHITE_METADATA = "white_metadata"  # that white image's metadata, JSON text


def view_offsets(n: int) -> np.ndarray:
    """Return the view-offset coordinates for ``n`` views along one angular axis.

    Parameters
    ----------
    n : int
        Number of views (≥ 1).

    Returns
    -------
    numpy.ndarray
        ``n`` float64 offsets centred on 0 with unit spacing: ``-7 … 7`` for 15 and
        ``-4.5 … 4.5`` for 10.
    """
    if n < 1:
        raise ValueError(f"need at least one view, got {n}")
    return np.arange(n, dtype=np.float64) - (n - 1) / 2.0


def centre_view_index(n: int) -> int:
    """Index of the centre view among ``n`` views along one view axis: ``(n − 1) // 2``.

    Parameters
    ----------
    n : int
        The axis' number of views, as for :func:`view_offsets`.

    Returns
    -------
    int
        The view at offset 0 for odd ``n``, the one at offset −½ for even ``n`` (the rule of
        the module docstring, used by every stage).
    """
    if n < 1:
        raise ValueError(f"need at least one view, got {n}")
    return (n - 1) // 2


def centre_view(ds: xr.Dataset) -> tuple[int, int]:
    """``(iu, iv)`` index of a light field's centre view, from its offset coordinates.

    The view nearest offset 0 along each axis; of two equally near (an even count), the one
    at the lower offset, so standard coordinates give :func:`centre_view_index` of each size.
    """
    return centre_index_of_offsets(ds["u"].values), centre_index_of_offsets(ds["v"].values)


def centre_index_of_offsets(offsets) -> int:
    """Index of the centre view given one axis's view-offset coordinates (see :func:`centre_view`)."""
    coords = np.asarray(offsets, dtype=float).ravel()
    if coords.size == 0:
        raise ValueError("no views: cannot pick a centre view")
    dist = np.round(np.abs(coords), 9)
    nearest = np.flatnonzero(dist == dist.min())
    return int(nearest[np.argmin(coords[nearest])])


def focal_stack_of(ds: xr.Dataset) -> xr.DataArray:
    """The focal-stack variable of a store: ``focal_stack``, or ``stack`` in older stores."""
    for name in (FOCAL_STACK_VAR, LEGACY_FOCAL_STACK_VAR):
        if name in ds.data_vars and tuple(ds[name].dims) == FOCAL_STACK_DIMS:
            return ds[name]
    raise ValueError(f"no {FOCAL_STACK_VAR!r} variable with dims {FOCAL_STACK_DIMS} (has {sorted(ds.data_vars)})")


def make_light_field(
    lf: np.ndarray,
    *,
    weight: np.ndarray | None = None,
    channels: Iterable[str] | None = None,
    attrs: dict[str, Any] | None = None,
) -> xr.Dataset:
    """Wrap a ``(u, v, y, x, channel)`` array as a light-field dataset.

    Parameters
    ----------
    lf : numpy.ndarray
        5-D array ``(u, v, y, x, channel)``; converted to float32.
    weight : numpy.ndarray, optional
        ``(u, v, y, x)`` confidence in [0, 1].
    channels : iterable of str, optional
        Channel labels; default ``RGB`` for 3 channels, ``MONO`` for 1.
    attrs : dict, optional
        JSON-serialisable dataset attributes.

    Returns
    -------
    xarray.Dataset
    """
    lf = np.asarray(lf)
    if lf.ndim != 5:
        raise ValueError(f"light field must be 5-D (u, v, y, x, channel), got shape {lf.shape}")
    nu, nv, ny, nx, nc = lf.shape
    if channels is None:
        channels = RGB if nc == 3 else MONO if nc == 1 else tuple(f"C{i}" for i in range(nc))
    channels = tuple(channels)
    if len(channels) != nc:
        raise ValueError(f"{len(channels)} channel labels for {nc} channels")
    coords = {
        "u": view_offsets(nu),
        "v": view_offsets(nv),
        "y": np.arange(ny),
        "x": np.arange(nx),
        "channel": list(channels),
    }
    data = {LF_VAR: (LF_DIMS, lf.astype(np.float32, copy=False))}
    if weight is not None:
        weight = np.asarray(weight, dtype=np.float32)
        if weight.shape != lf.shape[:4]:
            raise ValueError(f"weight shape {weight.shape} does not match views {lf.shape[:4]}")
        data[WEIGHT_VAR] = (WEIGHT_DIMS, weight)
    return xr.Dataset(data, coords=coords, attrs=dict(attrs or {}))


def check_light_field(ds: xr.Dataset, *, what: str = "light field") -> None:
    """Raise ``ValueError`` naming the problem if ``ds`` breaks the light-field convention.

    Parameters
    ----------
    ds : xarray.Dataset
        Candidate light field.
    what : str, keyword-only
        Name used in the message (e.g. the input's name).
    """
    if LF_VAR not in ds:
        raise ValueError(f"{what}: no variable {LF_VAR!r} (has {sorted(ds.data_vars)})")
    dims = ds[LF_VAR].dims
    if tuple(dims) != LF_DIMS:
        raise ValueError(f"{what}: {LF_VAR!r} has dims {dims}, expected {LF_DIMS}")
    if WEIGHT_VAR in ds and tuple(ds[WEIGHT_VAR].dims) != WEIGHT_DIMS:
        raise ValueError(f"{what}: {WEIGHT_VAR!r} has dims {ds[WEIGHT_VAR].dims}, expected {WEIGHT_DIMS}")


def lf_arrays(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]:
    """Return ``(lf, weight, u, v)`` numpy arrays of a light-field dataset.

    ``weight`` is ``None`` when the dataset has none; ``u`` / ``v`` are the view offsets.
    """
    check_light_field(ds)
    lf = np.asarray(ds[LF_VAR].values, dtype=np.float32)
    weight = np.asarray(ds[WEIGHT_VAR].values, dtype=np.float32) if WEIGHT_VAR in ds else None
    return lf, weight, np.asarray(ds["u"].values, float), np.asarray(ds["v"].values, float)


def json_attr(value: Any) -> Any:
    """Return ``value`` made JSON-serialisable (numpy scalars and arrays become lists)."""
    return json.loads(json.dumps(value, default=_json_default))


#: Names that moved to the plugin whose convention they are (deprecated aliases, one release).
_MOVED = {"alpha_from_lftoolbox_shiftsum_slope": "lfgraph_plugins.baselines.alpha",
          "lftoolbox_shiftsum_slope_from_alpha": "lfgraph_plugins.baselines.alpha",
          "VIEW_FILE_STEM": "lfgraph_plugins.export.names", "view_file_stem": "lfgraph_plugins.export.names"}


#: Old names of constants of this module (deprecated aliases, one release).
_RENAMED = {"STACK_VAR": "FOCAL_STACK_VAR", "STACK_DIMS": "FOCAL_STACK_DIMS"}


def __getattr__(name: str):
    import warnings

    from lfgraph.core.deprecation import moved

    if name in _RENAMED:
        warnings.warn(f"{__name__}.{name} is now {__name__}.{_RENAMED[name]}; the old name goes in the next release",
                      DeprecationWarning, stacklevel=2)
        return globals()[_RENAMED[name]]
    return moved(__name__, name, _MOVED)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (set, tuple)):
        return list(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON-serialisable")
