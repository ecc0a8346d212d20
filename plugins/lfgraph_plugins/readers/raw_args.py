"""What the raw lenslet-image readers share: their outputs, file patterns and catalog entries.

A path relative to the catalog's folder (:func:`catalog_path`), the sensor level type
(:data:`Level`) and the arguments of a raw image with optional white and dark frames
(:class:`RawImageArgs`, read by :func:`~lfgraph_plugins.readers.raw_images.load_raw_image`):
the ``raw-image`` reader (:mod:`lfgraph_plugins.lytro.readers`) takes exactly these, the
``lenslet-camera`` reader (:mod:`lfgraph_plugins.decode.camera`) these plus the lenslet grid.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import xarray as xr
from pydantic import Field

from lfgraph import Params
from lfgraph.core.objectpath import ObjectPath
from lfgraph.model import DARK_VAR, RAW_DIMS, RAW_VAR, WHITE_VAR

#: What a raw-image reader outputs: the raw mosaic and its white and dark frames.
RAW_IMAGE_OUTPUTS = {RAW_VAR: RAW_DIMS, WHITE_VAR: RAW_DIMS, DARK_VAR: RAW_DIMS}
#: The image files a raw-image reader opens.
RAW_IMAGE_PATTERNS = ("*.png", "*.tif", "*.tiff", "*.jpg", "*.jpeg")
#: A raw level: one number, a 2×2 per-site list flattened to four, or the 2×2 nested list.
Level = float | Annotated[list[float], Field(min_length=4, max_length=4)] | list[list[float]]


def catalog_path(ctx, value: str | None) -> Path | ObjectPath | None:
    """``value`` with ``~`` expanded, a relative path taken from the catalog's folder (``None`` stays);
    a URL (``s3://…``) is an object read through fsspec (:meth:`lfgraph.StageContext.source`)."""
    return ctx.source(value)


class RawImageArgs(Params):
    """A raw lenslet image with optional white and dark frames, and the sensor facts."""

    path: str = Field(description="raw lenslet image (PNG, TIFF, JPEG), one mosaic channel")
    white: str | None = Field(None, description="white (flat-field / radiometry) frame of the same size")
    dark: str | None = Field(None, description="dark frame of the same size")
    bayer: Literal["mono", "RGGB", "GRBG", "GBRG", "BGGR"] = "mono"
    black_level: Level | None = None
    white_level: Level | None = None
    bit_depth: Annotated[int, Field(ge=1, le=16)] | None = None
    to_gray: bool = False

    def load(self, ctx) -> xr.Dataset:
        """The raw dataset (``raw``, ``white``, ``dark``) of :func:`~lfgraph_plugins.readers.raw_images.load_raw_image`."""
        from lfgraph_plugins.readers.raw_images import load_raw_image

        return load_raw_image(catalog_path(ctx, self.path), white=catalog_path(ctx, self.white),
                              dark=catalog_path(ctx, self.dark), bayer=self.bayer, black_level=self.black_level,
                              white_level=self.white_level, bit_depth=self.bit_depth, to_gray=self.to_gray)

    def files(self, ctx) -> list[Path]:
        """The raw, white and dark files given."""
        return [p for p in (catalog_path(ctx, self.path), catalog_path(ctx, self.white), catalog_path(ctx, self.dark))
                if p]
