"""Helpers for tests of lfgraph and of its plugins: data sets from a shared folder, skipped when absent.

The folder is named by ``LFGRAPH_SHARED_DATA`` (a test suite sets its own default, e.g. in its
``conftest.py``: lfgraph's own tests use ``../shared/data`` beside the repository). When the
variable is unset, or a file or folder is absent, the test that needs it is skipped with a
reason naming what is missing — unless ``LFGRAPH_REQUIRE_SHARED_DATA=1`` (set where the data is
always there, as in lfgraph's CI): then it is a failure naming it, so a renamed file can never
turn real-data tests into silent skips.
"""

from __future__ import annotations

import os
from pathlib import Path

SHARED_DATA_ENV = "LFGRAPH_SHARED_DATA"
REQUIRE_ENV = "LFGRAPH_REQUIRE_SHARED_DATA"


def shared_data_root() -> Path:
    """Return the shared data folder named by ``LFGRAPH_SHARED_DATA`` (it may not exist).

    Raises
    ------
    LookupError
        When ``LFGRAPH_SHARED_DATA`` is not set.
    """
    env = os.environ.get(SHARED_DATA_ENV)
    if not env:
        raise LookupError(f"{SHARED_DATA_ENV} is not set: no shared data folder")
    return Path(env)


def shared_data_required() -> bool:
    """True when ``LFGRAPH_REQUIRE_SHARED_DATA`` is set to a true value (``1``, ``yes``, ``true``)."""
    return os.environ.get(REQUIRE_ENV, "").strip().lower() in ("1", "yes", "true", "on")


def shared_data(*parts: str) -> Path:
    """Return ``$LFGRAPH_SHARED_DATA/<parts>``; when it is absent (or the variable unset), skip the
    calling test (fail it when :func:`shared_data_required`), naming the missing path."""
    try:
        path = shared_data_root().joinpath(*parts)
        missing = "" if path.exists() else f"shared data not found: {path} (set {SHARED_DATA_ENV} to its folder)"
    except LookupError as exc:
        path, missing = None, f"shared data not found: {Path(*parts)} ({exc})"
    if missing:
        import pytest

        if shared_data_required():
            pytest.fail(f"{missing}; {REQUIRE_ENV}=1 makes missing shared data a failure", pytrace=False)
        pytest.skip(missing)
    return path
