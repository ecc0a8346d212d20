"""A white-image database of lenslet grids: estimate once per white image, reuse for every capture.

LFToolbox keeps a database of white images and the grids estimated from them
(``LFUtilProcessWhiteImages`` → ``WhiteImageDatabase.mat``), looked up by camera serial, zoom
and focus. lfgraph keys by *content* instead: the sha256 of the image the grid is estimated
from (its dtype, shape and bytes), the estimation parameters (kind, approximate pitch) and a
digest of the estimator's own source files, so a changed estimator never serves an old grid.
Every capture of a batch taken with one camera setting carries the same white image, so the
batch pays the estimation once; a capture with another white image gets its own entry.

Entries live in ``{cache_dir}/lenslet-grids/{key}.npz`` (the :class:`GridEstimate` in full:
model attrs, detected centres, indices, inlier mask, statistics), where ``cache_dir`` is the
engine's per-workdir cache folder (``StageContext.cache_dir``, ``{workdir}/.lfgraph-cache``). An entry
is written to a temporary file and renamed into place, so a reader never sees half an entry;
an exclusive ``fcntl`` lock per key makes concurrent workers (threads or processes) that need
the same grid wait for the first one instead of estimating it again. A damaged entry is
ignored, re-estimated and replaced. Delete the folder to empty the database.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import uuid
from pathlib import Path
from typing import Iterator

import numpy as np

from lfgraph_plugins.lenslet.estimate import GridEstimate, estimate_grid
from lfgraph_plugins.lenslet.grid_model import GridModel

CACHE_FOLDER = "lenslet-grids"
_ESTIMATOR_MODULES = ("estimate", "spots", "fit", "lattice", "filters", "grid_model")


def estimator_digest() -> str:
    """sha256 of the estimator's source files (part of every key)."""
    here = Path(__file__).parent
    h = hashlib.sha256()
    for name in _ESTIMATOR_MODULES:
        h.update((here / f"{name}.py").read_bytes())
    return h.hexdigest()


def grid_key(image: np.ndarray, *, kind: str | None, approx_pitch: float | None) -> str:
    """The database key of estimating a grid on ``image`` with these parameters."""
    a = np.ascontiguousarray(image)
    h = hashlib.sha256()
    h.update(json.dumps({"dtype": a.dtype.str, "shape": list(a.shape), "kind": kind,
                         "approx_pitch": approx_pitch, "estimator": estimator_digest()}).encode())
    h.update(memoryview(a).cast("B"))
    return h.hexdigest()


def cached_estimate(image: np.ndarray, *, cache_dir: Path | None, kind: str | None = None,
                    approx_pitch: float | None = None, what: str = "image") -> tuple[GridEstimate, bool]:
    """:func:`~.estimate.estimate_grid` through the white-image database.

    Parameters
    ----------
    image : numpy.ndarray
        The white (or raw) image, as given to :func:`~.estimate.estimate_grid`.
    cache_dir : Path or None, keyword-only
        The engine's cache folder; ``None`` estimates without caching.
    kind, approx_pitch, what : keyword-only
        As for :func:`~.estimate.estimate_grid`.

    Returns
    -------
    (GridEstimate, bool)
        The estimate and whether it came from the database.

    Raises
    ------
    ValueError
        As :func:`~.estimate.estimate_grid` (a failure is not cached).
    """
    if cache_dir is None:
        return estimate_grid(image, kind=kind, approx_pitch=approx_pitch, what=what), False
    folder = Path(cache_dir) / CACHE_FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    key = grid_key(image, kind=kind, approx_pitch=approx_pitch)
    path = folder / f"{key}.npz"
    with _locked(folder / f"{key}.lock"):
        est = _load(path)
        if est is not None:
            return est, True
        est = estimate_grid(image, kind=kind, approx_pitch=approx_pitch, what=what)
        _save(path, est)
    return est, False


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    with open(path, "a+b") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _save(path: Path, est: GridEstimate) -> None:
    meta = {"model": est.model.to_attrs(), "residual_rms": est.residual_rms, "n_candidates": est.n_candidates,
            "basis_score": est.basis_score, "notes": list(est.notes)}
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, centres=est.centres, index=est.index, inlier=est.inlier,
                     meta=np.frombuffer(json.dumps(meta).encode(), np.uint8))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _load(path: Path) -> GridEstimate | None:
    """The entry at ``path``; ``None`` when absent or unreadable (then it is re-estimated)."""
    if not path.exists():
        return None
    try:
        with np.load(path) as z:
            meta = json.loads(z["meta"].tobytes().decode())
            return GridEstimate(model=GridModel.from_attrs(meta["model"]), centres=z["centres"], index=z["index"],
                                inlier=z["inlier"], residual_rms=float(meta["residual_rms"]),
                                n_candidates=int(meta["n_candidates"]), basis_score=float(meta["basis_score"]),
                                notes=tuple(meta["notes"]))
    except Exception:  # noqa: BLE001 - a damaged entry is re-estimated and replaced
        return None
