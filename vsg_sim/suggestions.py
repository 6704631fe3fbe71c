"""Did-you-mean messages for unknown names: the one helper behind every registry and config check.

>>> suggest("chiar", ["chair", "table"], "class label")
"unknown class label 'chiar'. Did you mean 'chair'? (2 known class labels)"
>>> suggest("ppp", ["coverage", "ppo"], "planner", cutoff=0.5, list_known=True)
"unknown planner 'ppp'. Did you mean 'ppo'? Known planners: coverage, ppo"

Imports nothing of the project, so any layer (data, learning, planners, the command lines) can
use it.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["suggest"]


def suggest(
    name: str,
    known: Iterable[str],
    what: str,
    *,
    cutoff: float = 0.6,
    list_known: bool = False,
) -> str:
    """An error message for an unknown ``name`` naming up to three close matches among ``known``.

    Args:
        name: the name that was not found.
        known: the valid names, any iterable (a registry dict gives its keys); their order is
            the order ``list_known`` prints.
        what: what a name is, singular ("planner", "class label"); the message adds an "s".
        cutoff: :func:`difflib.get_close_matches` similarity cutoff in [0, 1].
        list_known: end with every known name (``Known planners: a, b``) instead of their count
            (``(2 known planners)``); for short registries.
    """
    names = [str(k) for k in known]
    close = difflib.get_close_matches(name, names, n=3, cutoff=cutoff)
    hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    if list_known:
        return f"unknown {what} {name!r}.{hint} Known {what}s: {', '.join(names)}"
    return f"unknown {what} {name!r}.{hint} ({len(names)} known {what}s)"
