"""The Lytro readers' error type (an :class:`lfgraph.errors.InputError`)."""

from lfgraph.errors import InputError


class LytroFormatError(InputError):
    """A malformed or unexpected Lytro container or metadata; the message names file, key or offset."""
