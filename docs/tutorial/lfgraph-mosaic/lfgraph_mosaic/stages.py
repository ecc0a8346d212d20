"""The thin lfgraph classes: a reader (catalog ``driver: mosaic``) and a stage (``plugin: epi``)."""

from pathlib import Path
from typing import Annotated

import xarray as xr
from pydantic import Field

from lfgraph import Params, Reader, Stage
from lfgraph.errors import InputError
from lfgraph.model import LF_DIMS, LF_VAR, centre_view, make_light_field


Count = Annotated[int, Field(ge=1)]


class MosaicParams(Params):
    """The catalog entry's ``args`` of a mosaic capture (unknown keys are errors)."""

    path: Annotated[str, Field(description="the mosaic image (8- or 16-bit PNG or TIFF)")]
    views: Annotated[tuple[Count, Count], Field(description="views along u (tile rows) and v (tile columns)")]


class MosaicReader(Reader):
    """Catalog ``driver: mosaic``: one image file → the light field ``lf(u, v, y, x, channel)``."""

    id = "mosaic"
    version = "1"
    description = "A camera that writes all its views tiled row by row in one image (view (0, 0) top left)."
    Params = MosaicParams
    outputs = {LF_VAR: LF_DIMS}
    patterns = ("*.png", "*.tif")
    metadata_keys = ()

    def run(self, inputs, params, ctx):
        import cv2

        from lfgraph_mosaic.mosaic import split_mosaic, to_unit_range

        path = self._path(params, ctx)
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise InputError(f"{path}: not an image OpenCV can read (missing, truncated or another format)")
        if image.ndim == 2:
            image = image[:, :, None]
        else:
            image = image[:, :, ::-1]  # OpenCV's BGR → RGB
        try:
            lf = split_mosaic(to_unit_range(image), views=params.views)
        except ValueError as exc:
            raise InputError(f"{path}: {exc}") from None
        return make_light_field(lf, attrs={"source_file": str(path)})

    def source_files(self, params, ctx):
        return [self._path(params, ctx)]

    @staticmethod
    def _path(params, ctx) -> Path:
        path = Path(params.path)
        return path if path.is_absolute() else ctx.catalog_dir / path


class EpiParams(Params):
    """The pipeline's ``params`` of an ``epi`` stage."""

    row: Annotated[int | None, Field(ge=0, description="pixel row of the EPI; null: the middle row")] = None


class EpiStage(Stage):
    """Pipeline ``plugin: epi``: a light field in, its horizontal EPI out."""

    id = "epi"
    version = "1"
    description = "The horizontal epipolar-plane image epi(v, x, channel) of the centre view row."
    Params = EpiParams
    inputs = ("lf",)
    outputs = {"epi": ("v", "x", "channel")}
    metadata_keys = ()

    def run(self, inputs, params, ctx):
        from lfgraph_mosaic.epi import horizontal_epi

        ds = inputs["lf"]
        iu, _ = centre_view(ds)
        row = ds.sizes["y"] // 2 if params.row is None else params.row
        epi = horizontal_epi(ds[LF_VAR].values, u_index=iu, row=row)
        coords = {name: ds[name].values for name in ("v", "x", "channel")}
        return xr.Dataset({"epi": (("v", "x", "channel"), epi)}, coords=coords,
                          attrs={"u": float(ds["u"].values[iu]), "y": row})
