"""A catalog input on object storage (``s3://bucket/captures/a.LFR``) with the pathlib calls readers use.

Readers resolve a catalog ``args`` string with :func:`source_path`: a plain path stays a
:class:`pathlib.Path`, a URL (``s3://``, ``memory://``, ``gs://`` … any protocol fsspec has a
backend for) becomes an :class:`ObjectPath`, and ``file://`` a local path. An
:class:`ObjectPath` answers the subset of :class:`pathlib.Path` the readers call — ``name``,
``suffix``, ``stem``, ``parent``, ``/``, ``with_suffix``, ``relative_to``, ``exists``,
``is_file``, ``is_dir``, ``stat().st_size``, ``read_bytes``, ``read_text``, ``open``,
``glob``, ``rglob``, ``iterdir`` — through fsspec, so a reader reads an object exactly as it
reads a file. Its text (:func:`str`) is the URL; the ``storage_options`` that open it (the
pipeline's ``storage_options:``, else the ``AWS_*`` environment s3fs reads) are never shown.

:meth:`ObjectPath.signature` is what a cache key knows of an object without downloading it:
its size and ETag (or version id / checksum, whatever the backend lists); a folder (prefix)
is the listing of every object below it with theirs. A backend that lists no such tag (the
in-memory filesystem) is hashed by content.
"""

from __future__ import annotations

import fnmatch
import hashlib
import os
import posixpath
import re
from pathlib import Path, PurePosixPath
from typing import Any, Mapping

from lfgraph.errors import InputError

#: ``scheme://`` at the start of a text (RFC 3986 scheme letters).
_SCHEME = re.compile(r"^([A-Za-z][A-Za-z0-9+.\-]*)://")
#: Listing keys that change whenever an object's content does, by backend (first found is used).
TAG_KEYS = ("ETag", "etag", "VersionId", "version_id", "md5Hash", "crc32c", "content_md5")
#: pip package of an object-storage protocol's fsspec backend, named when it is missing.
BACKENDS = {"s3": "s3fs", "s3a": "s3fs", "gs": "gcsfs", "gcs": "gcsfs", "az": "adlfs", "abfs": "adlfs"}


def url_protocol(text: Any) -> str | None:
    """The lower-case scheme of a URL text (``s3`` for ``s3://b/x``), else ``None`` (a ``Path`` never is one)."""
    if not isinstance(text, str):
        return None
    match = _SCHEME.match(text)
    return match.group(1).lower() if match else None


class ObjectStat:
    """The ``stat()`` of an object: its size (``st_size``); no modification time is relied on."""

    def __init__(self, size: int):
        self.st_size = int(size)


class ObjectPath:
    """An object or prefix on object storage, read through fsspec (see the module docstring).

    Parameters
    ----------
    url : str
        ``protocol://bucket/key``.
    storage_options : mapping, optional
        fsspec options (endpoint, region, …); never part of the text or ``repr``.
    """

    def __init__(self, url: str, storage_options: Mapping[str, Any] | None = None, *, _fs=None, _info=None):
        self.protocol = url_protocol(url) or ""
        scheme = f"{self.protocol}://"
        self.url = scheme + url[len(scheme):].rstrip("/")
        self.storage_options = dict(storage_options or {})
        self._fs, self._info = _fs, _info

    # --- text ---------------------------------------------------------------------------
    @property
    def path(self) -> str:
        """fsspec's path of the object (``bucket/key`` for ``s3://bucket/key``)."""
        return filesystem_class(self.url)._strip_protocol(self.url)

    def __str__(self) -> str:
        return self.url

    def __repr__(self) -> str:
        return f"ObjectPath({self.url!r})"

    def __eq__(self, other) -> bool:
        return isinstance(other, ObjectPath) and other.url == self.url

    def __lt__(self, other) -> bool:
        return str(self) < str(other)

    def __hash__(self) -> int:
        return hash(self.url)

    def __getstate__(self):
        return {"url": self.url, "protocol": self.protocol, "storage_options": self.storage_options,
                "_fs": None, "_info": self._info}

    def as_posix(self) -> str:
        return self.url

    @property
    def name(self) -> str:
        return posixpath.basename(self.path)

    @property
    def suffix(self) -> str:
        return PurePosixPath(self.name).suffix

    @property
    def stem(self) -> str:
        return PurePosixPath(self.name).stem

    @property
    def parent(self) -> "ObjectPath":
        head = self.url.rsplit("/", 1)[0]
        return self if head.endswith(":/") else ObjectPath(head, self.storage_options, _fs=self._fs)

    def __truediv__(self, part) -> "ObjectPath":
        return self._child(str(part).strip("/"))

    def with_suffix(self, suffix: str) -> "ObjectPath":
        return self.parent / (self.stem + suffix)

    def relative_to(self, other) -> PurePosixPath:
        """The key below ``other`` (an :class:`ObjectPath` prefix of this one)."""
        base = other.path if isinstance(other, ObjectPath) else str(other)
        if not self.path.startswith(base.rstrip("/") + "/"):
            raise ValueError(f"{self.url} is not below {other}")
        return PurePosixPath(self.path[len(base.rstrip("/")) + 1:])

    def expanduser(self) -> "ObjectPath":
        return self

    def resolve(self) -> "ObjectPath":
        return self

    def is_absolute(self) -> bool:
        return True

    # --- the filesystem -----------------------------------------------------------------
    @property
    def fs(self):
        """The fsspec filesystem (opened once per tree of paths, with the options given)."""
        if self._fs is None:
            self._fs = open_filesystem(self.url, self.storage_options)
        return self._fs

    def _child(self, key: str, info: dict | None = None) -> "ObjectPath":
        """The object ``key`` (relative, ``/``-separated) below this prefix."""
        return ObjectPath(f"{self.url}/{key}", self.storage_options, _fs=self._fs, _info=info)

    def info(self) -> dict:
        """fsspec's listing entry of the object (``size``, ``type``, ``ETag`` …); ``FileNotFoundError``
        naming the URL when there is none."""
        if self._info is None:
            try:
                self._info = self.fs.info(self.path)
            except FileNotFoundError:
                raise FileNotFoundError(f"{self.url}: no such object") from None
        return self._info

    def exists(self) -> bool:
        try:
            self.info()
        except FileNotFoundError:
            return False
        return True

    def is_file(self) -> bool:
        return self.exists() and self.info().get("type") == "file"

    def is_dir(self) -> bool:
        return self.exists() and self.info().get("type") == "directory"

    def stat(self) -> ObjectStat:
        return ObjectStat(self.info().get("size") or 0)

    def open(self, mode: str = "rb"):
        """A file object reading the object (seekable, ranged reads)."""
        if "r" not in mode:
            raise PermissionError(f"{self.url}: catalog inputs are read only")
        if not self.is_file():
            raise FileNotFoundError(f"{self.url}: no such object")
        return self.fs.open(self.path, mode)

    def read_bytes(self) -> bytes:
        with self.open("rb") as f:
            return f.read()

    def read_text(self, encoding: str = "utf-8", errors: str = "strict") -> str:
        return self.read_bytes().decode(encoding, errors)

    def _listing(self) -> list["ObjectPath"]:
        """Every object below this prefix (files only), sorted, each with its listing entry."""
        base = self.path.rstrip("/") + "/"
        found = self.fs.find(self.path, detail=True)
        return sorted(self._child(name[len(base):], info) for name, info in found.items()
                      if info.get("type") == "file" and name.startswith(base))

    def rglob(self, pattern: str = "*") -> list["ObjectPath"]:
        """The objects below this prefix whose name matches ``pattern`` (object storage has no folders:
        only objects are listed)."""
        return [p for p in self._listing() if fnmatch.fnmatchcase(p.name, pattern)]

    def glob(self, pattern: str) -> list["ObjectPath"]:
        """The objects whose key below this prefix matches ``pattern`` (``*`` does not cross ``/``)."""
        regex = glob_regex(pattern)
        return [p for p in self._listing() if regex.fullmatch(p.relative_to(self).as_posix())]

    def iterdir(self) -> list["ObjectPath"]:
        base = self.path.rstrip("/") + "/"
        return [self._child(p.rstrip("/")[len(base):]) for p in sorted(self.fs.ls(self.path, detail=False))
                if p.startswith(base)]

    # --- cache key ----------------------------------------------------------------------
    def signature(self) -> dict:
        """What a cache key knows of the object or prefix: size + ETag / version (no download).

        A file: ``{"path", "size", "etag"}``; a prefix: the digest of every object's relative key,
        size and tag (``{"path", "dir", "files", "sha256"}``); missing: ``{"path", "missing"}``.
        """
        if not self.exists():
            return {"path": self.url, "missing": True}
        if self.is_file():
            return {"path": self.url, "size": self.stat().st_size, "etag": object_tag(self)}
        listing = [[p.relative_to(self).as_posix(), p.stat().st_size, object_tag(p)] for p in self._listing()]
        digest = hashlib.sha256(repr(listing).encode()).hexdigest()
        return {"path": self.url, "dir": True, "files": len(listing), "sha256": digest}


def glob_regex(pattern: str) -> re.Pattern:
    """A glob pattern as a regex over ``/``-separated keys: ``*`` and ``?`` never cross ``/``,
    ``[…]`` is a character class (``glob.escape``'s ``[*]`` a literal)."""
    out, i = [], 0
    while i < len(pattern):
        c = pattern[i]
        end = pattern.find("]", i + 2) if c == "[" else -1
        if c == "*":
            out.append("[^/]*")
        elif c == "?":
            out.append("[^/]")
        elif end > 0:
            body = pattern[i + 1:end]
            out.append("[" + ("^" + re.escape(body[1:]) if body.startswith("!") else re.escape(body)) + "]")
            i = end
        else:
            out.append(re.escape(c))
        i += 1
    return re.compile("".join(out))


def object_tag(path: ObjectPath) -> str:
    """The object's ETag (or version id / checksum the backend lists); the sha-256 of its bytes
    when the backend lists none (the in-memory filesystem)."""
    info = path.info()
    for key in TAG_KEYS:
        if info.get(key):
            return f"{key}:{str(info[key]).strip(chr(34))}"
    return "sha256:" + hashlib.sha256(path.read_bytes()).hexdigest()


def filesystem_class(url: str):
    """The fsspec filesystem class of ``url``'s protocol; an unknown protocol or a missing backend
    is one :class:`lfgraph.errors.InputError` naming the URL (and the package to install)."""
    import fsspec

    protocol = url_protocol(url)
    try:
        return fsspec.get_filesystem_class(protocol)
    except ValueError:
        raise InputError(f"{url}: unknown protocol {protocol}:// (fsspec has no backend of that name)") from None
    except ImportError:
        package = BACKENDS.get(protocol, f"the fsspec backend for {protocol}://")
        raise InputError(f"{url}: the fsspec backend for {protocol}:// is not installed (pip install {package})") from None


def open_filesystem(url: str, storage_options: Mapping[str, Any] | None = None):
    """A fresh fsspec filesystem for ``url`` (the environment is read now)."""
    return filesystem_class(url)(skip_instance_cache=True, **dict(storage_options or {}))


def source_path(value: str | os.PathLike, base: str | os.PathLike | None = None,
                storage_options: Mapping[str, Any] | None = None) -> Path | ObjectPath:
    """The file a catalog ``args`` value names: an :class:`ObjectPath` for a URL, else a local path.

    Parameters
    ----------
    value : str or path-like
        A path (``~`` expanded; relative ones are taken from ``base``), ``file://…`` (a local
        path) or a URL on object storage.
    base : path-like, optional
        The folder a relative path is taken from (the catalog's).
    storage_options : mapping, optional
        fsspec options of a URL (the pipeline's ``storage_options:``).
    """
    if isinstance(value, ObjectPath):
        return value
    protocol = url_protocol(value)
    if protocol == "file":
        value = value[len("file://"):].removeprefix("localhost")
    elif protocol is not None:
        return ObjectPath(value, storage_options)
    path = Path(value).expanduser()
    return path if path.is_absolute() or base is None else Path(base) / path


def as_path(value) -> Path | ObjectPath:
    """``value`` as a :class:`pathlib.Path`, or the :class:`ObjectPath` it is or names (URL text)."""
    return source_path(value) if isinstance(value, (str, ObjectPath)) else Path(value)
