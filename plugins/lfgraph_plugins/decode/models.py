"""What :func:`~lfgraph_plugins.decode.pipeline.decode_lenslet` is told, in three frozen models.

* :class:`LensletGeometry` — the lenslet grid and how views are sampled from it;
* :class:`RawLevels` — how the raw's digital numbers become light in [0, 1];
* :class:`DecodeOptions` — the processing choices (devignetting, gain, interpolation …).

:func:`models_from_keywords` turns the flat keywords ``decode_lenslet`` took before these
models (``grid=, n_views=, bayer=, gain=`` …) into the models, for the deprecated call form.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from lfgraph_plugins.decode.dehex import output_width
from lfgraph_plugins.lenslet.grid_model import GridModel

#: Lenslet rows per band of the resample → slice → de-hex loop.
DECODE_BAND_ROWS = 48


def needs_squaring(grid: GridModel, *, x_scale: float) -> bool:
    """Whether the spatial axes need the de-hex / squaring pass.

    Always for a hexagonal grid; for a square one only when squaring would change the width by
    at least half a pixel (a 0.1 % pitch difference is not worth an interpolation's blur).
    """
    if grid.kind == "hex" and grid.hex_shift != 0:
        return True
    return abs(x_scale - 1.0) * grid.n_cols >= 0.5


@dataclass(frozen=True)
class LensletGeometry:
    """The lenslet grid and how the views are sampled from it.

    Parameters
    ----------
    grid : GridModel
        Lenslet grid in raw pixel coordinates (from the white image).
    n_views : int
        Views per angular axis (15 for the Lytro Illum, 9 for the F01).
    view_step : float, optional
        Raw pixels between adjacent views; default ``pitch_x / (n_views + 1)``.
    aperture_radius : float, optional
        Circular view mask radius in view units (default ``(n_views + 1)/2``; ``inf`` disables).
        Masked views are 0 with weight 0.

    Raises
    ------
    ValueError
        When ``n_views`` < 1.
    """

    grid: GridModel
    n_views: int = 15
    view_step: float | None = None
    aperture_radius: float | None = None

    def __post_init__(self) -> None:
        if self.n_views < 1:
            raise ValueError(f"n_views must be ≥ 1, got {self.n_views}")

    @property
    def x_scale(self) -> float:
        """``pitch_x / pitch_y``: 2/√3 on a regular hexagonal grid."""
        return self.grid.pitch_x / self.grid.pitch_y

    @property
    def squaring(self) -> bool:
        """Whether the spatial axes need the de-hex / squaring pass (:func:`needs_squaring`)."""
        return needs_squaring(self.grid, x_scale=self.x_scale)

    @property
    def n_x(self) -> int:
        """Output columns: the de-hexed, squared width, or the lenslet columns."""
        return output_width(self.grid.n_cols, x_scale=self.x_scale) if self.squaring else self.grid.n_cols

    @property
    def hex_shift(self) -> float:
        """The grid's hexagonal row shift (0 on a square grid)."""
        return self.grid.hex_shift if self.grid.kind == "hex" else 0.0


@dataclass(frozen=True)
class RawLevels:
    """How the raw's digital numbers become light in [0, 1].

    Parameters
    ----------
    bayer : str, optional
        Bayer pattern of the top-left 2×2 (``"GRBG"`` …); ``None`` / ``"mono"`` for a mono sensor.
    black_level, white_level : float or 2×2 per-site list
        Raw levels (``white_level`` defaults to the dtype maximum).
    white_levels : (black, white), optional
        Levels of the white image when they differ from the raw's.
    """

    bayer: str | None = None
    black_level: float | Sequence[float] = 0.0
    white_level: float | Sequence[float] | None = None
    white_levels: tuple[Any, Any] | None = None


@dataclass(frozen=True)
class DecodeOptions:
    """The processing choices of a decode.

    Parameters
    ----------
    white_floor : float
        Divisor floor as a fraction of the white image's robust peak.
    gain : float or ``"auto"``
        Factor after devignetting (before clipping to [0, 1]); ``"auto"`` scales the 99.9th
        percentile of well-lit pixels to 0.9 — for captures much dimmer than their white image
        (fluorescence) or brighter (a sample brighter than the radiometry slide would clip).
    devignetting : bool
        Divide by the white image (when given).
    interpolation : str
        Resampling kernel (``"linear"``, ``"cubic"``).
    edge_aware_demosaic : bool
        OpenCV's edge-aware demosaic instead of bilinear.
    band_rows : int
        Lenslet rows per band.
    """

    white_floor: float = 0.05
    gain: float | str = 1.0
    devignetting: bool = True
    interpolation: str = "linear"
    edge_aware_demosaic: bool = False
    band_rows: int = DECODE_BAND_ROWS


def models_from_keywords(keywords: Mapping[str, Any]) -> tuple[LensletGeometry, RawLevels, DecodeOptions]:
    """The three models from ``decode_lenslet``'s flat keywords of before (deprecated, with a warning).

    Parameters
    ----------
    keywords : mapping
        ``grid=`` (required), and any of :class:`LensletGeometry`'s, :class:`RawLevels`'s and
        :class:`DecodeOptions`'s field names.

    Returns
    -------
    (LensletGeometry, RawLevels, DecodeOptions)

    Raises
    ------
    TypeError
        On a keyword that is none of those fields, or without ``grid``.
    """
    from lfgraph.core.deprecation import models_from_keywords as build

    if "grid" not in keywords:
        raise TypeError("decode_lenslet() needs geometry=LensletGeometry(grid=…) (or the deprecated grid=)")
    return build(dict(keywords), (LensletGeometry, RawLevels, DecodeOptions), what="decode_lenslet", stacklevel=4,
                 instead="geometry=LensletGeometry(…), levels=RawLevels(…) and options=DecodeOptions(…)")
