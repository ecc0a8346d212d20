"""The readers (catalog drivers) of this package: thin :class:`lfgraph.Reader` wrappers.

* ``lytro-lfr`` — :func:`lfgraph_plugins.lytro.capture.load_lfr`
* ``raw-image`` — :func:`lfgraph_plugins.readers.raw_images.load_raw_image`
* ``rawpy`` — :func:`lfgraph_plugins.readers.raw_images.load_rawpy`

Relative paths in ``args`` are taken relative to the catalog's folder.
"""

from __future__ import annotations

from pydantic import Field

from lfgraph import Params, Reader
from lfgraph.model import RAW_DIMS, RAW_VAR, WHITE_VAR
from lfgraph.plugins.stage import read_magic
from lfgraph_plugins.lytro.capture import load_lfr, select_white_for
from lfgraph_plugins.lytro.container import read_container
from lfgraph_plugins.readers.raw_args import RAW_IMAGE_OUTPUTS, RAW_IMAGE_PATTERNS, RawImageArgs, catalog_path
from lfgraph_plugins.readers.raw_images import load_rawpy

#: The first bytes of every Lytro LFP / LFR container.
LFP_MAGIC = b"\x89LFP\r\n\x1a\n"

def __getattr__(name: str):
    if name == "Levels":  # one name for the concept: readers.raw_args.Level
        import warnings

        from lfgraph_plugins.readers.raw_args import Level

        warnings.warn(f"{__name__}.Levels is now lfgraph_plugins.readers.raw_args.Level; the old name goes in the next "
                      "release", DeprecationWarning, stacklevel=2)
        return Level
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class LytroLfrParams(Params):
    path: str = Field(description="Illum .LFR or F01 raw .lfp file")
    white_images: str | None = Field(None, description="folder of white images (*.RAW + *.TXT) or the camera's "
                                                       "calibration archive caldata-<serial>.tar (read in place)")


class LytroLfrReader(Reader):
    id = "lytro-lfr"
    version = "1"
    metadata_keys = ()
    description = "Lytro Illum .LFR / F01 raw .lfp: verified container, unpacked raw mosaic, optional white image."
    Params = LytroLfrParams
    outputs = {RAW_VAR: RAW_DIMS, WHITE_VAR: RAW_DIMS}
    patterns = ("*.lfr", "*.LFR", "*.lfp", "*.LFP")

    def run(self, inputs, params, ctx):
        return load_lfr(catalog_path(ctx, params.path), white_images=catalog_path(ctx, params.white_images))

    @classmethod
    def guess_can_open(cls, path):
        """A file that starts with the LFP container magic (whatever its extension)."""
        return read_magic(path, len(LFP_MAGIC)) == LFP_MAGIC

    @classmethod
    def size_bound(cls, path):
        """A container (by its magic) is read into memory: at most ``MAX_CONTAINER_BYTES``."""
        from lfgraph_plugins.lytro.bounds import MAX_CONTAINER_BYTES

        return MAX_CONTAINER_BYTES if cls.guess_can_open(path) else cls.max_file_bytes

    @classmethod
    def catalog_args(cls, path, *, white=None):
        args = {"path": str(path)}
        if white is not None:
            args["white_images"] = str(white)
        return args

    def source_files(self, params, ctx):
        files = [catalog_path(ctx, params.path)]
        if params.white_images is not None:
            entry = select_white_for(read_container(files[0]), catalog_path(ctx, params.white_images))
            files += entry.files()
        return files


class RawImageParams(RawImageArgs):
    """The ``raw-image`` reader's args: :class:`~lfgraph_plugins.readers.raw_args.RawImageArgs`."""


class RawImageReader(Reader):
    id = "raw-image"
    version = "1"
    metadata_keys = ()
    description = "A plain PNG/TIFF/JPEG lenslet image with optional white and dark frames (generic cameras)."
    Params = RawImageParams
    outputs = RAW_IMAGE_OUTPUTS
    patterns = RAW_IMAGE_PATTERNS

    @classmethod
    def catalog_args(cls, path, *, white=None):
        if white is not None and not white.is_file():
            raise ValueError(f"reader {cls.id!r} takes one white frame of the same size as the raw, not {white}")
        return {"path": str(path), **({"white": str(white)} if white is not None else {})}

    def run(self, inputs, params, ctx):
        return params.load(ctx)

    def source_files(self, params, ctx):
        return params.files(ctx)


class RawpyParams(Params):
    path: str = Field(description="camera raw file LibRaw opens (DNG, CR2, NEF, ARW …)")


class RawpyReader(Reader):
    id = "rawpy"
    version = "1"
    metadata_keys = ()
    description = "Camera raw files through LibRaw (rawpy): the visible Bayer mosaic and its levels."
    Params = RawpyParams
    outputs = {"raw": RAW_DIMS}
    patterns = ("*.dng", "*.DNG", "*.cr2", "*.nef", "*.arw", "*.raf", "*.orf", "*.rw2")

    def run(self, inputs, params, ctx):
        return load_rawpy(catalog_path(ctx, params.path))

    @classmethod
    def guess_can_open(cls, path):
        """A file with a camera-raw extension LibRaw reads."""
        return path.is_file() and path.suffix.lower() in {p[1:].lower() for p in cls.patterns}

    def source_files(self, params, ctx):
        return [catalog_path(ctx, params.path)]
