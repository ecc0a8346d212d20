"""A stage's view of capture metadata: only the keys it declares, and an error for any other.

A stage's ``metadata_keys`` (:class:`lfgraph.plugins.stage.Stage`) are the catalog metadata keys
it reads; only they join its cache key. The engine hands the stage a :class:`DeclaredMetadata`
holding those keys (as ``ctx.metadata``, and per member as ``ctx.member_metadata``): looking up
any other key — ``[]``, ``get``, ``in``, ``setdefault``, ``pop`` — raises
:class:`UndeclaredMetadataError` naming the stage and the key, instead of quietly giving the
default a stage would take for a key the catalog does not set (its cache key would then miss a
value its result depends on). A declared key the catalog does not set reads as absent, as from
a dict. Every such lookup is also recorded, so a stage that catches the error still fails
(:func:`check_declared_reads`, called by the engine after the stage ran).

A stage whose ``metadata_keys`` is ``None`` reads all of the metadata: it gets a plain dict.
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping

_MISSING = object()


class UndeclaredMetadataError(LookupError):
    """A stage looked up a capture metadata key it does not declare in ``metadata_keys``."""


class DeclaredMetadata(dict):
    """The capture metadata of one stage: a dict of its declared keys that refuses the others.

    Parameters
    ----------
    data : mapping
        The metadata, already narrowed to ``declared``
        (:func:`lfgraph.core.fingerprint.select_metadata`).
    stage : str
        The stage's id, for the error.
    declared : iterable of str
        The stage's ``metadata_keys``.
    member : str, optional
        For a group stage's ``ctx.member_metadata``: whose metadata this is.

    Notes
    -----
    Always true (``ctx.metadata or {}`` keeps the check even when no declared key is set). A
    copy (``.copy()``) checks too; ``dict(ctx.metadata)`` is a plain dict of the declared keys.
    """

    def __init__(self, data: Mapping[str, Any], *, stage: str, declared: Iterable[str], member: str = ""):
        super().__init__(data)
        self.stage, self.declared, self.member = stage, tuple(declared), member
        #: every refused lookup, in order (the engine fails the node even if the stage caught it)
        self.refused: list[str] = []

    def _check(self, key) -> None:
        if key in self.declared:
            return
        error = undeclared_message(self.stage, key, self.declared, self.member)
        self.refused.append(error)
        raise UndeclaredMetadataError(error)

    def __getitem__(self, key):
        self._check(key)
        return super().__getitem__(key)

    def __contains__(self, key) -> bool:
        self._check(key)
        return super().__contains__(key)

    def get(self, key, default=None):
        self._check(key)
        return super().get(key, default)

    def setdefault(self, key, default=None):
        self._check(key)
        return super().setdefault(key, default)

    def pop(self, key, default=_MISSING):
        self._check(key)
        return super().pop(key) if default is _MISSING else super().pop(key, default)

    def copy(self) -> DeclaredMetadata:
        return DeclaredMetadata(self, stage=self.stage, declared=self.declared, member=self.member)

    def __bool__(self) -> bool:
        return True

    def __reduce__(self):  # pickled to dask workers with its declaration (and without the refusals)
        return (_rebuild, (dict(self), self.stage, self.declared, self.member))


def _rebuild(data, stage, declared, member) -> DeclaredMetadata:
    return DeclaredMetadata(data, stage=stage, declared=declared, member=member)


def undeclared_message(stage: str, key, declared: Iterable[str], member: str = "") -> str:
    """``stage 'X' read metadata key 'K' that it does not declare in metadata_keys (declared: …)``."""
    names = ", ".join(map(repr, declared)) or "none"
    whose = f"; metadata of member {member!r}" if member else ""
    return f"stage {stage!r} read metadata key {key!r} that it does not declare in metadata_keys (declared: {names}{whose})"


def declared_view(metadata: Mapping[str, Any], stage, *, member: str = "") -> dict:
    """What a stage gets as its metadata: a :class:`DeclaredMetadata` when it declares its
    ``metadata_keys``, else (``None``: it reads all) a plain dict."""
    if stage.metadata_keys is None:
        return dict(metadata)
    return DeclaredMetadata(metadata, stage=stage.id, declared=stage.metadata_keys, member=member)


def refused_reads(ctx) -> list[str]:
    """Every refused lookup recorded so far in a stage context's metadata (its own and its members')."""
    views = [ctx.metadata, *ctx.member_metadata.values()]
    return [error for view in views if isinstance(view, DeclaredMetadata) for error in view.refused]


def check_declared_reads(ctx, before: int = 0) -> None:
    """Raise :class:`UndeclaredMetadataError` if the stage looked up an undeclared key (since
    ``before`` refusals were recorded), even when it caught the error it was given."""
    refused = refused_reads(ctx)[before:]
    if refused:
        raise UndeclaredMetadataError(refused[0])
