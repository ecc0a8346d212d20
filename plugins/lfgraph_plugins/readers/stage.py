"""Readers ``hci4d`` and ``view-folder``: thin catalog drivers over the reading kernels."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field

from lfgraph import Params, Reader
from lfgraph.model import LF_DIMS, json_attr, make_light_field
from lfgraph_plugins.readers.hci4d import GT_ALPHA_VAR, GT_DISPARITY_VAR, find_hci_files, load_hci4d
from lfgraph_plugins.readers.images import read_views, srgb_to_linear
from lfgraph_plugins.readers.pattern import scan_view_grid


#: How image files encode light (``view-folder``, ``image-file``): :func:`read_linear` undoes ``srgb``.
Transfer = Annotated[Literal["linear", "srgb"], Field(
    description="how the files encode light: 'srgb' undoes the sRGB curve so the light field is linear")]


def read_linear(files: list[Path], transfer: str):
    """The images of ``files`` stacked (:func:`read_views`), linear light: sRGB-encoded ones decoded."""
    views = read_views(files)
    return srgb_to_linear(views) if transfer == "srgb" else views


def resolve_path(path: str, ctx):
    """``path`` with ``~`` expanded; a relative path is taken from the catalog's folder; a URL is an
    object (or prefix) read through fsspec (``StageContext.source``)."""
    return ctx.source(path)


class Hci4dParams(Params):
    path: Annotated[str, Field(description="the scene folder (input_CamNNN.png, gt_disp_lowres.pfm, parameters.cfg)")]
    ground_truth: Annotated[bool, Field(description="read gt_disp_lowres.pfm when present")] = True


class Hci4dReader(Reader):
    id = "hci4d"
    version = "1"
    metadata_keys = ()
    description = (
        "HCI 4D benchmark scene folder: 9×9 input_CamNNN.png (row-major), optional "
        "gt_disp_lowres.pfm → gt_disparity and gt_alpha = −disparity, parameters.cfg → attrs."
    )
    Params = Hci4dParams
    outputs = {"lf": LF_DIMS, GT_DISPARITY_VAR: ("y", "x"), GT_ALPHA_VAR: ("y", "x")}
    patterns = ("input_Cam*.png", "gt_disp_lowres.pfm", "parameters.cfg")

    def run(self, inputs, params, ctx):
        return load_hci4d(resolve_path(params.path, ctx), ground_truth=params.ground_truth)

    @classmethod
    def guess_can_open(cls, path):
        """A folder holding the benchmark's first view ``input_Cam000.png``."""
        return path.is_dir() and (path / "input_Cam000.png").is_file()

    def source_files(self, params, ctx):
        files = find_hci_files(resolve_path(params.path, ctx), ground_truth=params.ground_truth)
        return files.all_files()


class ViewFolderParams(Params):
    path: Annotated[str, Field(description="the folder of the view images")]
    pattern: Annotated[str, Field(description="file-name pattern with {row} and {col}, e.g. 2067_{row:02d}_{col:02d}.png")]
    views: Annotated[tuple[int, int], Field(description="expected [n_rows, n_cols] (u, v) of the light field")] | None = None
    index_base: Annotated[int, Field(ge=0, description="index of the first row / column in the names")] = 1
    transpose: Annotated[bool, Field(description="the names' {row} is the horizontal index and {col} the vertical one")] = False
    transfer: Transfer = "linear"


class ViewFolderReader(Reader):
    id = "view-folder"
    version = "1"
    metadata_keys = ()
    description = (
        "A folder of sub-aperture views named by a pattern giving (row, col), e.g. "
        "2067_{row:02d}_{col:02d}.png; 8/16-bit PNG, TIFF or JPEG."
    )
    Params = ViewFolderParams
    outputs = {"lf": LF_DIMS}
    patterns = ("*.png", "*.tif", "*.tiff", "*.jpg", "*.jpeg")

    def _grid(self, params, ctx):
        return scan_view_grid(
            resolve_path(params.path, ctx),
            params.pattern,
            views=params.views,
            index_base=params.index_base,
            transpose=params.transpose,
        )

    def run(self, inputs, params, ctx):
        grid = self._grid(params, ctx)
        views = read_linear(grid.files(), params.transfer)
        lf = views.reshape(grid.shape + views.shape[1:])
        attrs = {
            "transfer": f"{params.transfer} files" + (", decoded to linear" if params.transfer == "srgb" else ""),
            "view_pattern": params.pattern,
            "view_indices": {"u": list(grid.rows), "v": list(grid.cols)},
            "views_transposed": params.transpose,
        }
        return make_light_field(lf, attrs=json_attr(attrs))

    def source_files(self, params, ctx):
        return self._grid(params, ctx).files()


class ImageFileParams(Params):
    path: Annotated[str, Field(description="one image file (e.g. a decoder's central-view thumbnail)")]
    transfer: Transfer = "linear"


class ImageFileReader(Reader):
    id = "image-file"
    version = "1"
    metadata_keys = ()
    description = "One image file as a light field of a single view (u = v = 0), e.g. a central-view thumbnail."
    Params = ImageFileParams
    outputs = {"lf": LF_DIMS}
    patterns = ("*.png", "*.tif", "*.tiff", "*.jpg", "*.jpeg")

    def run(self, inputs, params, ctx):
        path = resolve_path(params.path, ctx)
        views = read_linear([path], params.transfer)
        return make_light_field(views[None], attrs=json_attr({"transfer": f"{params.transfer} file", "file": str(path)}))

    def source_files(self, params, ctx):
        return [resolve_path(params.path, ctx)]
