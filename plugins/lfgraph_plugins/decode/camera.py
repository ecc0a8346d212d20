"""Reader ``lenslet-camera``: a generic lenslet camera described entirely by its catalog entry.

For lab plenoptic cameras, light-field microscopes and raw lenslet images saved as PNG / TIFF /
JPEG (the plenoptomos letters, the napari-LF sets, the Lytro F01 JPEGs): the raw image, its
optional white and dark frames and the sensor facts (Bayer pattern or mono, levels), plus what
is known of the lenslet grid — its kind and approximate pitch (hints for ``lenslet-grid``, or
for ``lenslet-decode`` when it estimates the grid itself) or a full calibrated grid.

Catalog example::

    letters:
      driver: lenslet-camera
      args:
        path: "{{ CATALOG_DIR }}/../shared/data/raw_plenoptomos_letters_ULF_M1/letters_ULF_M1.png"
        white: ".../letters_ULF_M1_white.png"
        dark: ".../letters_ULF_M1_dark.png"
        grid_kind: square
        pitch: 48.2
        n_views: 15

The output is the raw dataset of :func:`lfgraph_plugins.readers.raw_images.load_raw_image` (``raw``,
``white``, ``dark`` with dims ``(row, col)``; attrs ``bayer_pattern``, ``black``, ``white``,
``bit_depth``) plus attrs ``lenslet_hint = {"kind", "pitch"[, "n_views"]}`` and, when ``grid`` is
given, ``lenslet_grid`` (a :class:`~lfgraph_plugins.lenslet.grid_model.GridModel` dict).

Per-camera decode settings: one pipeline decodes captures of different cameras with one
``lenslet-decode`` node, so what differs per camera lives in the catalog entry — the Bayer
pattern and levels (``bayer``, ``black_level`` …, read into the raw's attrs) and the number of
views per axis (``n_views``, put into the hint; ``lenslet-decode`` uses it when its own
``n_views`` is unset, e.g. 15 for the lab cameras and microscopes, 9 for the Lytro F01).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from lfgraph import Reader
from lfgraph.model import ATTR_CAMERA, ATTR_GRID, ATTR_RAW_DRIVER, json_attr
from lfgraph_plugins.decode.stage import ATTR_LENSLET_HINT, parse_grid
from lfgraph_plugins.readers.raw_args import RAW_IMAGE_OUTPUTS, RAW_IMAGE_PATTERNS, RawImageArgs


class LensletCameraParams(RawImageArgs):
    grid_kind: Literal["hex", "square"] | None = Field(None, description="lenslet grid kind (hint)")
    pitch: Annotated[float, Field(gt=2)] | None = Field(None, description="approximate lenslet pitch in px (hint)")
    grid: dict[str, Any] | None = Field(None, description="a calibrated GridModel (kind, pitch_x, …, n_cols)")
    n_views: Annotated[int, Field(ge=1, le=99)] | None = Field(
        None, description="views per angular axis this camera decodes to (hint: lenslet-decode's default when its own is unset)")


class LensletCamera(Reader):
    id = "lenslet-camera"
    version = "1"
    metadata_keys = ()
    description = "Generic lenslet camera: raw + white + dark images, sensor levels and lenslet-grid hints from the catalog."
    Params = LensletCameraParams
    outputs = RAW_IMAGE_OUTPUTS
    patterns = RAW_IMAGE_PATTERNS

    def run(self, inputs, params: LensletCameraParams, ctx):
        ds = params.load(ctx)
        hint = {k: v for k, v in (("kind", params.grid_kind), ("pitch", params.pitch), ("n_views", params.n_views))
                if v is not None}
        ds.attrs[ATTR_LENSLET_HINT] = json_attr(hint)
        ds.attrs[ATTR_RAW_DRIVER] = self.id
        ds.attrs[ATTR_CAMERA] = {"driver": self.id}
        if params.grid is not None:
            ds.attrs[ATTR_GRID] = parse_grid(params.grid, what=f"{ctx.capture}: args.grid").to_attrs()
        return ds

    def source_files(self, params, ctx):
        return params.files(ctx)
