"""Did-you-mean: the one helper every "unknown name" error of the project uses."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def suggest(name: str, known: Iterable[str], what: str) -> str:
    """An error message for an unknown ``name`` that lists close matches among ``known``."""
    names = list(known)
    close = difflib.get_close_matches(name, names, n=3, cutoff=0.6)
    hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    return f"unknown {what} {name!r}.{hint} ({len(names)} known {what}s)"
