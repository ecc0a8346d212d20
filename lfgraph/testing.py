"""Helpers for tests: the one place that finds the shared real data sets.

The data live in ``../shared/data`` beside the repository (CI always has them). Set
``LFGRAPH_SHARED_DATA`` to point elsewhere. When the folder is absent, tests that need it are
skipped with a reason that names the missing path, so the README's commands still pass on a
fresh machine.
"""

from __future__ import annotations

import os
from pathlib import Path

SHARED_DATA_ENV = "LFGRAPH_SHARED_DATA"


def shared_data_root() -> Path:
    """Return the shared data folder (it may not exist)."""
    env = os.environ.get(SHARED_DATA_ENV)
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[1].parent / "shared" / "data"


def shared_data(*parts: str) -> Path:
    """Return ``shared/data/<parts>``; skip the calling test when it is absent."""
    path = shared_data_root().joinpath(*parts)
    if not path.exists():
        import pytest

        pytest.skip(f"shared data not found: {path} (set {SHARED_DATA_ENV} to its folder)")
    return path
