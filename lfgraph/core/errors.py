"""Error vocabulary shared by every layer: the suggestion appended to an unknown name."""

from __future__ import annotations

import difflib


def did_you_mean(name: str, choices) -> str:
    """Return ``"; did you mean 'x'?"`` for the closest choice, or ``""``.

    A choice with the same letters (a transposition such as ``stpe`` → ``step``) or differing
    only in case wins; otherwise difflib's closest match above a 0.5 ratio.
    """
    name, choices = str(name), [str(c) for c in choices]
    for same in (lambda c: c.lower() == name.lower(), lambda c: sorted(c) == sorted(name)):
        hits = [c for c in choices if c != name and same(c)]
        if hits:
            return f"; did you mean {hits[0]!r}?"
    close = difflib.get_close_matches(name, choices, n=1, cutoff=0.5)
    return f"; did you mean {close[0]!r}?" if close else ""
