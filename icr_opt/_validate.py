"""Argument checks shared by the library entry points: one clear :class:`InputError` each."""

from __future__ import annotations

import math
import numbers
from typing import Any

from .exceptions import InputError

__all__ = ["real", "integer"]


def real(
    name: str,
    value: Any,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    open_minimum: bool = False,
) -> float:
    """``value`` as a finite float within the bounds, or an :class:`InputError` naming it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name} must be a number, not {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite, not {x}")
    if minimum is not None and (x < minimum or (open_minimum and x == minimum)):
        bound = f"> {minimum:g}" if open_minimum else f">= {minimum:g}"
        raise InputError(f"{name} must be {bound}, not {x:g}")
    if maximum is not None and x > maximum:
        raise InputError(f"{name} must be <= {maximum:g}, not {x:g}")
    return x


def integer(
    name: str, value: Any, *, minimum: int | None = None, maximum: int | None = None
) -> int:
    """``value`` as an int (integral floats allowed) within ``minimum .. maximum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name} must be an integer, not {value!r}")
    x = float(value)
    if not math.isfinite(x) or x != round(x):
        raise InputError(f"{name} must be an integer, not {value!r}")
    n = round(x)
    if minimum is not None and n < minimum:
        raise InputError(f"{name} must be >= {minimum}, not {n}")
    if maximum is not None and n > maximum:
        raise InputError(f"{name} must be <= {maximum}, not {n}")
    return n
