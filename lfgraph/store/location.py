"""Where a workdir lives: a local folder, or a URL (``scheme://…``) that is never taken for one.

A workdir given as text — ``workdir:`` in the pipeline YAML or ``lfgraph run --workdir`` — is a
URL when it starts with ``scheme://`` (RFC 3986 scheme letters). ``file://`` URLs name a local
folder (``file:///data/work`` is ``/data/work``; ``file://localhost/…`` too). Every other scheme
is refused by :func:`resolve_workdir` with :class:`UnsupportedWorkdir` naming the URL and what
is not supported, before anything is written: ``lfgraph run`` cannot yet keep its stores, locks,
side files and ``results.csv`` on object storage (issue 19; the store layer's object-storage
writer is :mod:`lfgraph.store.remote`). It never becomes a local folder named after the scheme
(``./s3:/bucket/…``), which is what ``pathlib.Path("s3://bucket/x")`` would silently make of it.
"""

from __future__ import annotations

import re
from pathlib import Path

from lfgraph.store.integrity import StoreError

#: ``scheme://`` at the start of a text (RFC 3986: a letter, then letters, digits, ``+ - .``).
URL_SCHEME = re.compile(r"^([A-Za-z][A-Za-z0-9+.\-]*)://")


class UnsupportedWorkdir(StoreError):
    """A workdir URL lfgraph cannot run in (an unknown or not yet supported scheme)."""


def url_scheme(text: str | Path) -> str | None:
    """The lower-case scheme of ``text`` when it is a URL (``s3`` for ``s3://b/x``), else ``None``.

    A :class:`pathlib.Path` is never a URL (``Path`` folds ``//``, so a URL must arrive as text).
    """
    if not isinstance(text, str):
        return None
    match = URL_SCHEME.match(text)
    return match.group(1).lower() if match else None


def file_url_path(url: str) -> str:
    """The local path a ``file://`` URL names (``file:///a/b`` → ``/a/b``, ``file://localhost/a`` →
    ``/a``, ``file://rel/dir`` → ``rel/dir`` as fsspec reads it); another host is refused."""
    rest = url[len(URL_SCHEME.match(url).group(0)):]
    if rest.startswith("localhost/"):
        rest = rest[len("localhost"):]
    if not rest:
        raise UnsupportedWorkdir(url, "a file:// URL naming no folder")
    return rest


def resolve_workdir(text: str | Path, base: Path) -> Path:
    """The local folder a workdir text names, resolved against ``base`` when relative.

    Parameters
    ----------
    text : str or pathlib.Path
        The workdir as given: a path, or a URL (``scheme://…``).
    base : pathlib.Path
        The folder a relative path is taken from (the pipeline file's, or the current one).

    Raises
    ------
    UnsupportedWorkdir
        ``text`` is a URL of another scheme than ``file``: named, with why it is refused.
    """
    scheme = url_scheme(text)
    if scheme is None:
        return (Path(base) / Path(text)).resolve()
    if scheme == "file":
        return (Path(base) / file_url_path(str(text))).resolve()
    raise UnsupportedWorkdir(text, unsupported_reason(scheme))


def unsupported_reason(scheme: str) -> str:
    """Why ``lfgraph run`` refuses a workdir URL of ``scheme`` (the error's text after the URL)."""
    return (f"a workdir on {scheme}:// is not supported by lfgraph run yet: its stores, locks, side "
            "files and results.csv are written only to a local or shared folder (a path or file:// "
            "URL); nothing was written, and no local folder named after the URL was made")
