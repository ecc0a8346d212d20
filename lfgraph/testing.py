"""Helpers for tests: the one place that finds the shared real data sets.

The data live in ``../shared/data`` beside the repository (CI always has them). Set
``LFGRAPH_SHARED_DATA`` to point elsewhere. When a file or folder is absent, the test that
needs it is skipped with a reason naming the missing path, so the README's commands still pass
on a fresh machine — unless ``LFGRAPH_REQUIRE_SHARED_DATA=1`` (set by ``.ci/run``, where the
data is always there): then a missing path is a failure naming it, so a renamed file can never
turn real-data tests into silent skips.
"""

from __future__ import annotations

import os
from pathlib import Path

SHARED_DATA_ENV = "LFGRAPH_SHARED_DATA"
REQUIRE_ENV = "LFGRAPH_REQUIRE_SHARED_DATA"


def shared_data_root() -> Path:
    """Return the shared data folder (it may not exist)."""
    env = os.environ.get(SHARED_DATA_ENV)
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[1].parent / "shared" / "data"


def shared_data_required() -> bool:
    """True when ``LFGRAPH_REQUIRE_SHARED_DATA`` is set to a true value (``1``, ``yes``, ``true``)."""
    return os.environ.get(REQUIRE_ENV, "").strip().lower() in ("1", "yes", "true", "on")


def shared_data(*parts: str) -> Path:
    """Return ``shared/data/<parts>``; when it is absent, skip the calling test (fail it when
    :func:`shared_data_required`), naming the missing path."""
    path = shared_data_root().joinpath(*parts)
    if not path.exists():
        import pytest

        message = f"shared data not found: {path} (set {SHARED_DATA_ENV} to its folder)"
        if shared_data_required():
            pytest.fail(f"{message}; {REQUIRE_ENV}=1 makes missing shared data a failure", pytrace=False)
        pytest.skip(message)
    return path
