"""Reading an action of ``Discrete(max_objects)``: what is outside the space is an error.

Two kinds of bad actions, told apart on purpose:

* outside the action space (not an integer, fractional, non-finite, negative, ``>= M``, an
  array of more than one value): always an :class:`InvalidActionError` (a ``ValueError``);
* inside the space but masked now (a padding row, an object already visited): the env's
  ``invalid_action`` option decides (a documented no-op step by default, or the same error).
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np


class InvalidActionError(ValueError):
    """An action the env does not accept; the message says what was wrong and what is allowed."""


def parse_action(action: Any, max_objects: int) -> int:
    """The object index of ``action`` (an element of ``Discrete(max_objects)``).

    Accepted: Python / NumPy integers, integral finite floats (``3.0``), and arrays holding
    exactly one such value (vector envs and SB3 hand those over).

    Raises:
        InvalidActionError: anything else, naming the value.
    """
    value = action
    if isinstance(value, np.ndarray):
        if value.size != 1:
            raise InvalidActionError(
                f"action must be one object index, got an array of shape {value.shape}"
            )
        value = value.reshape(()).item()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidActionError(
            f"action must be an integer object index in [0, {max_objects}), got {action!r}"
        )
    if isinstance(value, numbers.Integral):
        k = int(value)
    else:
        f = float(value)
        if not math.isfinite(f) or f != math.floor(f):
            raise InvalidActionError(
                f"action must be an integer object index in [0, {max_objects}), got {action!r}"
            )
        k = int(f)
    if not 0 <= k < max_objects:
        raise InvalidActionError(
            f"action {k} is outside the action space Discrete({max_objects}): "
            f"use an object index in [0, {max_objects})"
        )
    return k


__all__ = ["InvalidActionError", "parse_action"]
