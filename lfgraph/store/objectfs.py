"""A location on object storage (``s3://bucket/prefix``, ``memory://…``) opened through fsspec.

:class:`RemoteLocation` is a URL plus the fsspec ``storage_options`` that open it. The options
(endpoint, keys, region) come from the ``AWS_*`` environment that s3fs / botocore read
themselves (``AWS_ENDPOINT_URL``, ``AWS_ACCESS_KEY_ID``, ``AWS_SECRET_ACCESS_KEY``,
``AWS_DEFAULT_REGION``, a profile) or from a ``storage_options:`` mapping the caller passes; they
are never part of the location's text (:func:`str`, ``repr``), so they never reach a store's
attrs, a marker, a log line or ``results.csv``.

:func:`connect` opens the filesystem and checks, before any work starts, that the location can
be used; each problem is one :class:`UnsupportedWorkdir` naming the URL:
an unknown protocol, a protocol whose fsspec backend is not installed (naming the package), a
bucket that does not exist, credentials that are refused.
"""

from __future__ import annotations

import posixpath
import re
from dataclasses import dataclass, field
from typing import Any, Mapping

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

#: The pip package of each object-storage protocol's fsspec backend (named when it is missing).
BACKEND_PACKAGES = {"s3": "s3fs", "s3a": "s3fs", "gs": "gcsfs", "gcs": "gcsfs", "az": "adlfs", "abfs": "adlfs",
                    "abfss": "adlfs"}


@dataclass(frozen=True)
class RemoteLocation:
    """A URL on object storage and the options that open it (never shown)."""

    url: str
    storage_options: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def protocol(self) -> str:
        return url_scheme(self.url) or ""

    @property
    def path(self) -> str:
        """The URL without its ``scheme://`` (fsspec's path: ``bucket/prefix``)."""
        return self.url.split("://", 1)[1].rstrip("/")

    @property
    def name(self) -> str:
        return posixpath.basename(self.path)

    def __truediv__(self, part: str) -> "RemoteLocation":
        return RemoteLocation(f"{self.url.rstrip('/')}/{part}", self.storage_options)

    def __str__(self) -> str:
        return self.url


def filesystem_class(location: RemoteLocation):
    """The fsspec filesystem class of the location's protocol; a clear error if unknown or missing."""
    import fsspec

    protocol = location.protocol
    try:
        return fsspec.get_filesystem_class(protocol)
    except ValueError:
        known = ", ".join(sorted(p + "://" for p in ("s3", "gs", "az", "memory", "file")))
        raise UnsupportedWorkdir(location.url, f"unknown protocol {protocol}:// (fsspec has no backend of that "
                                               f"name; object storage is e.g. {known})") from None
    except ImportError as exc:
        package = BACKEND_PACKAGES.get(protocol)
        hint = f"pip install {package}" if package else str(exc)
        raise UnsupportedWorkdir(location.url, f"the fsspec backend for {protocol}:// is not installed "
                                               f"({hint}; for s3:// also: pip install 'lfgraph[s3]')") from None


def connect(location: RemoteLocation, *, check: bool = True):
    """The fsspec filesystem of ``location`` (a fresh instance: the environment is read now).

    With ``check`` the bucket (the first part of the path) must exist and be readable with the
    credentials given: a listing is asked for. Raises :class:`UnsupportedWorkdir` naming the URL.
    """
    cls = filesystem_class(location)
    try:
        fs = cls(skip_instance_cache=True, **dict(location.storage_options))
    except Exception as exc:  # noqa: BLE001 - bad storage options: name the URL, never the values
        raise UnsupportedWorkdir(location.url, f"cannot open {location.protocol}:// with the storage options "
                                               f"given: {type(exc).__name__}") from None
    if check:
        check_reachable(fs, location)
    return fs


def check_reachable(fs, location: RemoteLocation) -> None:
    """Raise :class:`UnsupportedWorkdir` unless the location's bucket can be listed."""
    bucket = location.path.split("/", 1)[0]
    if location.protocol == "memory" or not bucket:
        return
    try:
        fs.ls(bucket, detail=False)
    except FileNotFoundError:
        raise UnsupportedWorkdir(location.url, f"no such bucket {bucket!r} at this endpoint "
                                               "(create it first; lfgraph never creates buckets)") from None
    except PermissionError as exc:
        raise UnsupportedWorkdir(location.url, f"access to bucket {bucket!r} refused (check the credentials "
                                               f"and permissions: {_reason(exc)})") from None
    except OSError as exc:
        raise UnsupportedWorkdir(location.url, f"cannot reach bucket {bucket!r}: {_reason(exc)}") from None


def _reason(exc: BaseException) -> str:
    """A short reason without any secret: the exception's type and its first line."""
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"{type(exc).__name__}: {text}"[:200]
