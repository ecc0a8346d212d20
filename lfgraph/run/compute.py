"""Computing one node's output: its inputs opened from their stores (under read locks, every
chunk verified) or handed on in memory, the stage run on them, and the provenance attrs its
store gets."""

from __future__ import annotations

import contextlib
from typing import Iterator

import numpy as np
import xarray as xr

from lfgraph.core import progress
from lfgraph.core.fingerprint import canonical_json
from lfgraph.core.profiling import timed
from lfgraph.core.locks import reading
from lfgraph.model import (ATTR_CAPTURE, ATTR_CODE, ATTR_FINGERPRINT, ATTR_GROUP, ATTR_INPUTS, ATTR_MEMBERS,
                           ATTR_PARAMS, ATTR_SECONDS, ATTR_SIDE_FILES, ATTR_STAGE, ATTR_STAGE_VERSION)
from lfgraph.plan.compile import NodeTask
from lfgraph.plugins.metadata import check_declared_reads, refused_reads
from lfgraph.run.outcomes import Attempt
from lfgraph.store.integrity import list_files
from lfgraph.store.replace import replacing_folder
from lfgraph.store.stores import locate_corruption, open_input


@contextlib.contextmanager
def computing(task: NodeTask, memory: dict, force) -> Iterator[xr.Dataset]:
    """Run the node's stage on its inputs and yield its output, under read locks on the stored
    inputs and with its side-file folder under :func:`lfgraph.store.replace.replacing_folder`.

    An input of a node that is not persisted comes from ``memory`` (store path → dataset), or
    — when that node ran but was not needed then (its readers were up to date; a concurrent
    run changed one since) — is computed here.
    """
    stored = stored_inputs(task)
    with reading(stored), replacing_folder(task.context.artifact_dir):
        def get(path):
            key = str(path)
            if key in task.transient:
                data = memory.get(key)
                if data is None:  # not computed upstream: do it now
                    data = in_memory_output(task.transient[key], {}, force)
                return handed_on(data)
            with timed("read"):
                return open_input(path)

        inputs = {name: ({m: get(p) for m, p in path.items()} if isinstance(path, dict) else get(path))
                  for name, path in task.input_stores.items()}
        try:  # every chunk read is checksummed by its codec; a mismatch is named
            with progress.task(task.capture, task.node):  # the stage may progress.report() its steps
                out = run_stage(task, inputs, task.context)
            if not isinstance(out, xr.Dataset):
                raise TypeError(f"stage {task.stage.id!r} returned {type(out).__name__}, not an xarray.Dataset")
            yield out
        except ValueError as exc:
            corrupt = locate_corruption(exc, stored)
            if corrupt is None:
                raise
            raise corrupt from exc


def run_stage(task: NodeTask, inputs: dict, ctx) -> xr.Dataset:
    """The stage's ``run`` on its inputs; a lookup of a metadata key it does not declare fails it
    (:mod:`lfgraph.plugins.metadata`), even one the stage caught."""
    before = len(refused_reads(ctx))
    with timed("kernel"):
        out = task.stage.run(inputs, task.params, ctx)
    check_declared_reads(ctx, before)
    return out


def in_memory_output(task: NodeTask, memory: dict, force, attempt: Attempt | None = None) -> xr.Dataset:
    """Compute a not-persisted node's output, loaded (nothing left to read from its inputs'
    stores once their read locks are released), with the provenance attrs a store would give
    (its seconds those of ``attempt``, else of this call)."""
    attempt = attempt or Attempt(task)
    with computing(task, memory, force) as out, timed("kernel"):
        out = out.load()  # what the stage left lazy is computed (its reads timed as read)
    attrs = {k: v for k, v in out.attrs.items() if not k.startswith("lfgraph:")}
    out.attrs = {**attrs, **provenance(task, attempt.seconds())}
    return out


def handed_on(ds: xr.Dataset) -> xr.Dataset:
    """A view of an in-memory output for one reader: its arrays are read-only, so a stage that
    would modify its input in place (and so another reader's) fails instead."""
    ds = ds.copy(deep=False)
    for name, var in ds.variables.items():
        if name in ds.indexes or not isinstance(var.data, np.ndarray):
            continue
        view = var.data.view()
        view.flags.writeable = False
        var.data = view
    return ds


def stored_inputs(task: NodeTask) -> list:
    """The input stores a node reads from disk (not those of nodes that are not persisted)."""
    return [p for p in input_paths(task) if str(p) not in task.transient]


def input_paths(task: NodeTask) -> list:
    """Every input store of a node (a group input's member stores included)."""
    paths = []
    for path in task.input_stores.values():
        paths += list(path.values()) if isinstance(path, dict) else [path]
    return paths


def provenance(task: NodeTask, seconds: float) -> dict:
    """The engine's attrs of a node's output: stage, version, code, params, fingerprint, inputs,
    capture (and group), seconds, and how many side files the stage wrote (so a reuse notices
    their folder removed whole)."""
    extra = {ATTR_GROUP: task.context.group, ATTR_MEMBERS: list(task.context.members)} if task.context.group else {}
    return {
        **extra,
        ATTR_STAGE: task.stage.id,
        ATTR_STAGE_VERSION: task.stage.version,
        ATTR_CODE: dict(task.code),
        ATTR_PARAMS: canonical_json(task.params.model_dump(mode="json")),
        ATTR_FINGERPRINT: task.fingerprint,
        ATTR_INPUTS: {name: {"node": node, "store": _store_text(task.input_stores[name], task.transient)}
                      for name, node in task.inputs.items()},
        ATTR_CAPTURE: task.capture,
        ATTR_SECONDS: round(seconds, 4),
        ATTR_SIDE_FILES: len(list_files(task.context.artifact_dir)),
    }


def _store_text(store, transient=()) -> str | dict[str, str] | None:
    """An input's store path for the provenance; ``None`` for a node that is not persisted."""
    if isinstance(store, dict):
        return {m: _store_text(p, transient) for m, p in store.items()}
    return None if str(store) in transient else str(store)
