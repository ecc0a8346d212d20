"""The stage contract: id, version, a parameter model, declared inputs/outputs, a pure run.

A stage never opens a zarr store or a Dask client: the engine hands it in-memory
``xarray.Dataset`` inputs and validated parameters, and stores what it returns. Its numerical
work lives in a pure numpy kernel that tests call directly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Mapping

import numpy as np
import xarray as xr
from pydantic import BaseModel, ConfigDict

from lfgraph.core.objectpath import ObjectPath, source_path


class Params(BaseModel):
    """Base class of every stage's parameter model: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class NoParams(Params):
    """Parameter model of a stage that takes none."""


@dataclass(frozen=True)
class StageContext:
    """What the engine tells a stage about the node it runs.

    Attributes
    ----------
    capture : str
        The capture's name: its key in the catalog's ``captures:``.
    node : str
        The pipeline's name for this stage.
    metadata : dict
        The catalog entry's ``metadata`` (ROIs, ground truth, camera facts …): in a run, only
        the keys the stage declares in :attr:`Stage.metadata_keys`, and looking up another
        key is an error that fails the node (:mod:`lfgraph.plugins.metadata`).
    artifact_dir : pathlib.Path
        A folder the stage may write side files into (PNG, HTML); created on demand.
    catalog_dir : pathlib.Path
        The folder of the data catalog, for resolving relative paths.
    group : str
        For a group stage: the group's name (``capture`` is then ``_groups/{group}``).
    members : tuple of str
        For a group stage: the member captures, in the group's order.
    member_metadata : dict
        For a group stage: member → its catalog ``metadata`` (narrowed and checked as ``metadata``).
    cache_dir : pathlib.Path or None
        A folder shared by every node of the workdir (``{workdir}/.lfgraph-cache``) for content-addressed
        caches that outlive one capture (e.g. the lenslet grid of a white image); ``None``
        outside the engine. A stage that uses it keys entries by content, so reuse never
        changes a result.
    storage_options : dict
        fsspec options of URL inputs (the pipeline's ``storage_options:``; empty: the ``AWS_*``
        environment); a reader opens its catalog paths with :meth:`source`. Never shown.
    """

    capture: str
    node: str
    metadata: Mapping[str, Any] = field(default_factory=dict)
    artifact_dir: Path = Path(".")
    catalog_dir: Path = Path(".")
    group: str = ""
    members: tuple[str, ...] = ()
    member_metadata: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    cache_dir: Path | None = None
    storage_options: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def source(self, value: str | None) -> "Path | ObjectPath | None":
        """The input a catalog ``args`` path names: a local path (relative ones from
        :attr:`catalog_dir`, ``~`` expanded) or, for a URL (``s3://…``, ``memory://…``), an
        :class:`lfgraph.core.objectpath.ObjectPath` read through fsspec with
        :attr:`storage_options`; ``None`` stays ``None``."""
        return None if value is None else source_path(value, self.catalog_dir, self.storage_options)

    def artifact(self, name: str) -> Path:
        """Return ``artifact_dir / name``, creating the folder."""
        self.artifact_dir.mkdir(parents=True, exist_ok=True)
        return self.artifact_dir / name


class Stage:
    """Base class of a processing stage.

    Subclasses set the class attributes and implement :meth:`run`.

    Attributes
    ----------
    id : str
        Plugin id the pipeline names (``plugin: focal-stack``).
    version : str
        Bumped when results change; part of the cache fingerprint.
    Params : type[Params]
        The validated parameter model.
    inputs : tuple of str
        Required input names (keys of the pipeline's ``inputs:`` mapping).
    optional_inputs : tuple of str
        Inputs that may be omitted.
    metadata_keys : tuple of str or None
        The capture ``metadata`` keys :meth:`run` reads (e.g. ``("rois",)``): the engine hands
        the stage only these and only these join its cache key, so editing another key never
        recomputes it; looking up any other key raises
        :class:`~lfgraph.plugins.metadata.UndeclaredMetadataError` naming the stage and the key
        (the node fails). ``None`` (the default) means all of the metadata.
    variadic_inputs : bool
        Accept any input names besides the declared ones (a report gathering many nodes).
    outputs : dict
        Output variable → dims, for documentation and ``lfgraph plugins``.
    group_stage : bool
        Runs once over a group of captures (``group:`` in the pipeline). Each input fed by a
        per-capture node arrives as a ``{member: Dataset}`` mapping in member order; an input
        fed by a group node (or any input of a per-capture stage) arrives as one Dataset.
    group_form : bool
        A per-capture stage that can also run once over a group (``group:`` in the pipeline):
        its inputs then arrive as a group stage's do, and ``ctx.group`` is set.
    group_kinds : tuple of str
        The group ``kind`` values a group stage accepts (empty: any group).
    min_members : int
        Fewest members a group stage's group may have (checked when the pipeline compiles).
    """

    id: ClassVar[str] = ""
    version: ClassVar[str] = "1"
    description: ClassVar[str] = ""
    Params: ClassVar[type[Params]] = NoParams
    inputs: ClassVar[tuple[str, ...]] = ()
    optional_inputs: ClassVar[tuple[str, ...]] = ()
    variadic_inputs: ClassVar[bool] = False  # any input names accepted (e.g. a report)
    #: capture metadata keys the stage reads (``ctx.metadata`` holds only these, and only these
    #: join its cache key); ``None``: all of it (the safe default for a stage that does not say)
    metadata_keys: ClassVar[tuple[str, ...] | None] = None
    outputs: ClassVar[dict[str, tuple[str, ...]]] = {}
    group_stage: ClassVar[bool] = False
    group_form: ClassVar[bool] = False  # per capture, or once over a group when the pipeline says `group:`
    group_kinds: ClassVar[tuple[str, ...]] = ()
    min_members: ClassVar[int] = 1

    def run(self, inputs: Mapping[str, xr.Dataset], params: Params, ctx: StageContext) -> xr.Dataset:
        """Compute this stage's output dataset from in-memory inputs."""
        raise NotImplementedError

    def source_files(self, params: Params, ctx: StageContext) -> list[Path]:
        """Files read from outside the workdir; they join the cache fingerprint."""
        return []

    def summarize(self, ds: xr.Dataset, ctx: StageContext) -> list[str]:
        """Lines for the end-of-run report (e.g. the α found per object); default none."""
        return []

    def table(self, ds: xr.Dataset, ctx: StageContext) -> dict[str, dict[str, float]]:
        """Per-ROI figures for ``results.csv``: ``{roi: {column: value}}``.

        The default follows the convention of :func:`roi_table`: every numeric ``(roi,)``
        variable is a column, every numeric ``(roi, D)`` variable with string labels on ``D``
        one column per label. The engine prefixes the node name.
        """
        return roi_table(ds)


class Reader(Stage):
    """A stage with no inputs that a data-catalog ``driver`` names.

    ``args`` of the catalog entry are validated by :attr:`Params`; ``patterns`` lists the file
    patterns a camera opens (shown by ``lfgraph plugins``).
    """

    patterns: ClassVar[tuple[str, ...]] = ()
    #: Largest input file accepted (each file the reader names, also inside a folder): checked by
    #: size before any content is read or hashed for the cache key.
    max_file_bytes: ClassVar[int] = 16 * 1024**3

    @classmethod
    def size_bound(cls, path: Path) -> int:
        """The largest size in bytes accepted for the input file ``path`` (default :attr:`max_file_bytes`)."""
        return cls.max_file_bytes

    @classmethod
    def guess_can_open(cls, path: Path) -> bool:
        """Whether this reader can probably open ``path`` (a file or a folder), cheaply.

        Like xarray's ``BackendEntrypoint.guess_can_open``: decided by the name and at most a
        few leading bytes, never by reading the capture. ``lfgraph decode`` asks every installed
        reader in turn. The default is ``False`` (the reader is chosen only by ``--reader``).
        """
        return False

    @classmethod
    def catalog_args(cls, path: Path, *, white: Path | None = None) -> dict[str, Any]:
        """The catalog ``args`` that open the capture ``path`` (with white images ``white``).

        ``lfgraph decode`` writes them into the catalog it generates. The default is
        ``{"path": path}`` and refuses a white image; readers that take one override this.

        Raises
        ------
        ValueError
            When ``white`` is given to a reader that takes no white images.
        """
        if white is not None:
            raise ValueError(f"reader {cls.id!r} takes no white images (--white {white})")
        return {"path": str(path)}


def read_magic(path: Path, n: int = 16) -> bytes:
    """The first ``n`` bytes of a file or object (``b""`` for a folder or an unreadable file)."""
    try:
        with (path.open("rb") if isinstance(path, ObjectPath) else open(path, "rb")) as f:
            return f.read(n)
    except OSError:
        return b""


#: The dimension of per-ROI figures (see :func:`roi_table`).
ROI_DIM = "roi"


def roi_table(ds, *, prefix: str = "") -> dict[str, dict[str, float]]:
    """The per-ROI figures of a dataset by the default table convention of a stage.

    * a numeric data variable with dims ``("roi",)`` is one column, named ``NODE.VAR``
      (e.g. ``search.alpha_refined``);
    * a numeric data variable with dims ``("roi", D)`` where ``D`` has string labels (e.g. a
      ``metric`` axis) gives one column per label, ``NODE.VAR.LABEL`` (``biqa.metrics.tenengrad``);
    * anything else (images, curves over α) is not tabular and stays in the store.

    A stage overrides :meth:`Stage.table` to say more (or less).

    Parameters
    ----------
    ds : xarray.Dataset
        A node's output.
    prefix : str, keyword-only
        Put before every column name (the engine passes ``"NODE."``).

    Returns
    -------
    dict
        ``{roi_name: {column: value}}`` with float values (NaN where undefined; int for integer
        variables); empty when the dataset has no ``roi`` dimension.
    """
    if ROI_DIM not in ds.dims:
        return {}
    names = [str(r) for r in (ds[ROI_DIM].values if ROI_DIM in ds.coords else range(ds.sizes[ROI_DIM]))]
    table: dict[str, dict[str, float]] = {n: {} for n in names}
    for var, da in ds.data_vars.items():
        if da.dtype.kind not in "fiub" or ROI_DIM not in da.dims or da.ndim > 2:
            continue
        kind = int if da.dtype.kind in "iub" else float
        if da.ndim == 1:
            values = np.asarray(da.values, dtype=float)
            for name, value in zip(names, values):
                table[name][f"{prefix}{var}"] = kind(value)
            continue
        other = next(d for d in da.dims if d != ROI_DIM)
        if other not in da.coords or da[other].dtype.kind not in "OUST":
            continue  # a curve over a numeric axis (sharpness vs α): not a table
        labels = [str(x) for x in da[other].values]
        values = np.asarray(da.transpose(ROI_DIM, other).values, dtype=float)
        for name, row in zip(names, values):
            for label, value in zip(labels, row):
                table[name][f"{prefix}{var}.{label}"] = kind(value)
    return {n: cols for n, cols in table.items()}
