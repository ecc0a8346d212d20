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

import contextlib
import json
import os
import posixpath
import re
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping

from lfgraph.store.integrity import StoreError

#: ``scheme://`` at the start of a text (RFC 3986: a letter, then letters, digits, ``+ - .``).
URL_SCHEME = re.compile(r"^([A-Za-z][A-Za-z0-9+.\-]*)://")


class UnsupportedWorkdir(StoreError):
    """A workdir URL lfgraph cannot run in (an unknown or not yet supported scheme)."""


class RemoteUnavailable(StoreError):
    """Object storage failed a request after the retries (unreachable, throttling, 5xx)."""


#: Attempts per request on S3 (botocore's ``standard`` retry mode: exponential backoff with
#: jitter on throttling — SlowDown, 503 — 5xx and connection errors); ``LFGRAPH_S3_MAX_ATTEMPTS``
#: overrides, and ``AWS_MAX_ATTEMPTS`` / ``AWS_RETRY_MODE`` (botocore's own) or a ``config_kwargs``
#: in the storage options replace lfgraph's setting altogether.
S3_MAX_ATTEMPTS = 6


def s3_retries() -> dict[str, Any]:
    """botocore's retry configuration lfgraph asks for (``{"max_attempts": n, "mode": "standard"}``)."""
    try:
        attempts = max(int(os.environ.get("LFGRAPH_S3_MAX_ATTEMPTS", S3_MAX_ATTEMPTS)), 1)
    except ValueError:
        attempts = S3_MAX_ATTEMPTS
    return {"max_attempts": attempts, "mode": "standard"}


def fs_options(location: "RemoteLocation") -> dict[str, Any]:
    """The fsspec options that open ``location``: the caller's, plus lfgraph's retry configuration
    on S3 unless the caller or botocore's environment configures retries."""
    options = dict(location.storage_options)
    if location.protocol in ("s3", "s3a") and "config_kwargs" not in options \
            and not ({"AWS_MAX_ATTEMPTS", "AWS_RETRY_MODE"} & set(os.environ)):
        options["config_kwargs"] = {"retries": s3_retries()}
    return options


#: S3 error codes of throttling and of a busy or failing server (retried by botocore, then reported).
THROTTLING = frozenset({"SlowDown", "Throttling", "ThrottlingException", "RequestLimitExceeded", "ServiceUnavailable",
                        "InternalError", "RequestTimeout"})


def _network_error(exc: BaseException) -> bool:
    """True for an error of the connection or the server (not of the data or the caller)."""
    try:
        from botocore.exceptions import BotoCoreError
    except ImportError:  # pragma: no cover - no s3fs installed
        BotoCoreError = ()  # noqa: N806
    try:
        from aiohttp import ClientError
    except ImportError:  # pragma: no cover
        ClientError = ()  # noqa: N806
    kinds = tuple(k for k in (BotoCoreError, ClientError, TimeoutError, ConnectionError) if k)
    if isinstance(exc, kinds):
        return True
    cause = exc.__cause__ or exc.__context__
    if isinstance(exc, OSError) and not isinstance(exc, (FileNotFoundError, PermissionError, FileExistsError)):
        response = getattr(cause, "response", None) or {}
        status = int((response.get("ResponseMetadata") or {}).get("HTTPStatusCode") or 0)
        code = str((response.get("Error") or {}).get("Code", ""))
        return status >= 500 or code in THROTTLING or isinstance(cause, kinds)
    return False


@contextlib.contextmanager
def remote_errors(url: str) -> Iterator[None]:
    """Turn a network or server failure that outlived the retries into one
    :class:`RemoteUnavailable` naming ``url`` (never an endpoint's keys)."""
    try:
        yield
    except StoreError:
        raise
    except Exception as exc:  # noqa: BLE001 - only network / server errors are translated
        if not _network_error(exc):
            raise
        raise RemoteUnavailable(url, f"object storage failed after retries (botocore standard mode, up to "
                                     f"{s3_retries()['max_attempts']} attempts per request with backoff): "
                                     f"{_reason(exc)}") from exc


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


_FILESYSTEMS: dict[tuple, Any] = {}
_FILESYSTEMS_LOCK = threading.Lock()


def _cache_key(location: RemoteLocation, kind: str) -> tuple:
    """What a filesystem instance depends on: protocol, options, the ``AWS_*`` environment, process."""
    env = tuple(sorted((k, v) for k, v in os.environ.items() if k.startswith("AWS_")))
    options = json.dumps(fs_options(location), sort_keys=True, default=repr)
    return kind, location.protocol, options, env, os.getpid()


def connect(location: RemoteLocation, *, check: bool = True):
    """The fsspec filesystem of ``location``: one instance per protocol, options and ``AWS_*``
    environment in this process (a changed environment gets a fresh one, read now).

    With ``check`` the bucket (the first part of the path) must exist and be readable with the
    credentials given: a listing is asked for. Raises :class:`UnsupportedWorkdir` naming the URL.
    """
    cls = filesystem_class(location)
    key = _cache_key(location, "sync")
    with _FILESYSTEMS_LOCK:
        fs = _FILESYSTEMS.get(key)
        if fs is None:
            try:
                fs = cls(skip_instance_cache=True, **fs_options(location))
            except Exception as exc:  # noqa: BLE001 - bad storage options: name the URL, never the values
                raise UnsupportedWorkdir(location.url, f"cannot open {location.protocol}:// with the storage "
                                                       f"options given: {type(exc).__name__}") from None
            _FILESYSTEMS[key] = fs
    if check:
        check_reachable(fs, location)
    return fs


def zarr_store(location: RemoteLocation, *, read_only: bool):
    """zarr's own :class:`zarr.storage.FsspecStore` on the location (no hand-written client), on
    one asynchronous filesystem per protocol, options and environment (see :func:`connect`)."""
    from zarr.storage import FsspecStore

    key = _cache_key(location, "zarr")
    with _FILESYSTEMS_LOCK:
        fs = _FILESYSTEMS.get(key)
        if fs is None:
            options = {**fs_options(location), "skip_instance_cache": True}
            fs = _FILESYSTEMS[key] = FsspecStore.from_url(location.url, storage_options=options).fs
    return FsspecStore(fs=fs, path=fs._strip_protocol(location.url), read_only=read_only)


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
