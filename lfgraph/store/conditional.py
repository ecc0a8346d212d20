"""Conditional object writes: create-if-absent and replace-if-unchanged, through fsspec.

On S3 these are the conditional ``PutObject`` headers, sent by s3fs / botocore themselves
(``If-None-Match: *`` through ``pipe_file(mode="create")``, ``If-Match: <ETag>`` passed on to
``put_object``): the server decides atomically, so of two writers racing for one key exactly one
wins. A version of an object is named by a *token* (its ETag on S3). On fsspec's in-process
``memory://`` filesystem the same two operations are made atomic by one process-wide lock (that
filesystem lives in one process). Other protocols have no conditional write here:
:func:`supports_conditional` is false for them.

A conditional write whose response was lost and that botocore retried can come back as "the
condition failed" although the first attempt was applied: callers write a nonce into the object
and re-read it to tell (see :mod:`lfgraph.store.lease`).
"""

from __future__ import annotations

import hashlib
import threading

_MEMORY_LOCK = threading.Lock()


def supports_conditional(fs) -> bool:
    """True when ``fs`` (an fsspec filesystem) can create-if-absent and replace-if-unchanged."""
    protocol = fs.protocol if isinstance(fs.protocol, str) else fs.protocol[0]
    return protocol in ("s3", "s3a", "memory")


def _is_memory(fs) -> bool:
    protocol = fs.protocol if isinstance(fs.protocol, str) else fs.protocol[0]
    return protocol == "memory"


def _memory_token(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _precondition_failed(exc: BaseException) -> bool:
    """True when ``exc`` (as s3fs raises it) is S3's 412 PreconditionFailed or 409 conflict."""
    if isinstance(exc, FileExistsError):
        return True
    cause = exc.__cause__ or exc.__context__
    response = getattr(cause, "response", None) or getattr(exc, "response", None) or {}
    code = str((response.get("Error") or {}).get("Code", ""))
    return code in ("PreconditionFailed", "ConditionalRequestConflict", "412", "409")


def current_token(fs, key: str) -> str | None:
    """The token (ETag) of the object at ``key`` now, ``None`` when there is none."""
    if _is_memory(fs):
        with _MEMORY_LOCK:
            try:
                return _memory_token(fs.cat_file(key))
            except FileNotFoundError:
                return None
    try:
        return str(fs.info(key, refresh=True)["ETag"])
    except FileNotFoundError:
        return None


def put_if_absent(fs, key: str, data: bytes) -> str | None:
    """Create the object ``key`` holding ``data`` unless one exists; its token, or ``None`` if one existed."""
    if _is_memory(fs):
        with _MEMORY_LOCK:
            if fs.exists(key):
                return None
            fs.pipe_file(key, data)
            return _memory_token(data)
    try:
        out = fs.pipe_file(key, data, mode="create")
    except OSError as exc:
        if _precondition_failed(exc):
            return None
        raise
    return _token_of(fs, key, out)


def put_if_match(fs, key: str, data: bytes, token: str) -> str | None:
    """Replace the object ``key`` by ``data`` if it is still the version ``token``; the new token,
    or ``None`` when the object changed (or vanished) meanwhile."""
    if _is_memory(fs):
        with _MEMORY_LOCK:
            try:
                if _memory_token(fs.cat_file(key)) != token:
                    return None
            except FileNotFoundError:
                return None
            fs.pipe_file(key, data)
            return _memory_token(data)
    try:
        out = fs.pipe_file(key, data, IfMatch=token)
    except FileNotFoundError:
        return None
    except OSError as exc:
        if _precondition_failed(exc):
            return None
        raise
    return _token_of(fs, key, out)


def _token_of(fs, key: str, response) -> str | None:
    """The ETag of a PUT's response (s3fs returns botocore's response of a single PUT)."""
    if isinstance(response, dict) and response.get("ETag"):
        return str(response["ETag"])
    return current_token(fs, key)
