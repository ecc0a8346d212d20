"""Cache keys: canonical JSON → sha256 of (stage id, version, params, inputs, files, metadata)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any


def canonical_json(value: Any) -> str:
    """JSON with sorted keys and no whitespace: the same value always gives the same text."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


def file_signature(path: Path) -> dict:
    """Path, size and modification time of a source file (or ``missing``).

    A folder is signed by the relative path, size and mtime of every file below it: editing a
    file in place does not change the folder's own mtime.
    """
    try:
        st = path.stat()
    except OSError:
        return {"path": str(path), "missing": True}
    if path.is_dir():
        listing = []
        for f in sorted(path.rglob("*")):
            try:
                fs = f.stat()
            except OSError:
                continue
            if not f.is_dir():
                listing.append([f.relative_to(path).as_posix(), fs.st_size, fs.st_mtime_ns])
        digest = hashlib.sha256(canonical_json(listing).encode()).hexdigest()
        return {"path": str(path), "dir": True, "files": len(listing), "listing": digest}
    return {"path": str(path), "size": st.st_size, "mtime_ns": st.st_mtime_ns}


def node_fingerprint(*, stage_id: str, version: str, params: dict, inputs: dict[str, str],
                     files: list[Path] = (), metadata: dict | None = None) -> str:
    """Return the sha256 hex digest identifying one node's output.

    Parameters
    ----------
    stage_id, version : str
        The stage's identity.
    params : dict
        The validated parameters in JSON mode.
    inputs : dict
        Input name → the upstream node's fingerprint.
    files : list of pathlib.Path
        External files read (size + mtime join the key).
    metadata : dict, optional
        The capture's catalog metadata (ROIs and ground truth steer some stages).
    """
    payload = {
        "stage": stage_id,
        "version": version,
        "params": params,
        "inputs": inputs,
        "files": [file_signature(Path(f)) for f in files],
        "metadata": metadata or {},
    }
    return hashlib.sha256(canonical_json(payload).encode()).hexdigest()
