"""Where a workdir lives: a local folder, or a URL (``scheme://…``) that is never taken for one.

A workdir given as text — ``workdir:`` in the pipeline YAML or ``lfgraph run --workdir`` — is a
URL when it starts with ``scheme://`` (RFC 3986 scheme letters). ``file://`` URLs name a local
folder (``file:///data/work`` is ``/data/work``; ``file://localhost/…`` too). Every other scheme
is a location on object storage (:class:`lfgraph.store.objectfs.RemoteLocation`) when fsspec has
a backend for it, else refused by :func:`resolve_workdir` with :class:`UnsupportedWorkdir` naming
the URL and what is missing, before anything is written. It never becomes a local folder named after the scheme
(``./s3:/bucket/…``), which is what ``pathlib.Path("s3://bucket/x")`` would silently make of it.
"""

from __future__ import annotations

from pathlib import Path

from lfgraph.store.objectfs import URL_SCHEME, RemoteLocation, UnsupportedWorkdir, filesystem_class, url_scheme

__all__ = ["URL_SCHEME", "UnsupportedWorkdir", "file_url_path", "resolve_workdir", "url_scheme"]


def file_url_path(url: str) -> str:
    """The local path a ``file://`` URL names (``file:///a/b`` → ``/a/b``, ``file://localhost/a`` →
    ``/a``, ``file://rel/dir`` → ``rel/dir`` as fsspec reads it); another host is refused."""
    rest = url[len(URL_SCHEME.match(url).group(0)):]
    if rest.startswith("localhost/"):
        rest = rest[len("localhost"):]
    if not rest:
        raise UnsupportedWorkdir(url, "a file:// URL naming no folder")
    return rest


def resolve_workdir(text: str | Path, base: Path, storage_options: dict | None = None):
    """The local folder a workdir text names, resolved against ``base`` when relative.

    Parameters
    ----------
    text : str or pathlib.Path
        The workdir as given: a path, or a URL (``scheme://…``).
    base : pathlib.Path
        The folder a relative path is taken from (the pipeline file's, or the current one).

    storage_options : dict, optional
        fsspec options of an object-storage URL (the pipeline's ``storage_options:``).

    Returns
    -------
    pathlib.Path or lfgraph.store.objectfs.RemoteLocation
        The folder, or the location on object storage (any protocol fsspec has a backend for).

    Raises
    ------
    UnsupportedWorkdir
        An unknown protocol or one whose fsspec backend is not installed (naming the package).
    """
    scheme = url_scheme(text)
    if scheme is None:
        return (Path(base) / Path(text)).resolve()
    if scheme == "file":
        return (Path(base) / file_url_path(str(text))).resolve()
    location = RemoteLocation(str(text).rstrip("/"), dict(storage_options or {}))
    filesystem_class(location)
    return location
