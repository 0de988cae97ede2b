"""Shared checks of user-given numbers (pure standard library: no numpy, no numba).

One rule and one message everywhere a positive (or non-negative) number is required::

    >>> from usvswarm.errors import MapError
    >>> positive("resolution_m", "2.5", unit="metres", error=MapError)
    2.5
    >>> positive("resolution_m", -1, where="map.png", unit="metres", error=MapError)
    Traceback (most recent call last):
    ...
    usvswarm.errors.MapError: map.png: resolution_m must be a positive number of metres, got -1

Booleans are not numbers here (``True`` as a resolution is a mistake, not 1 m).
"""

from __future__ import annotations

import math

from usvswarm.errors import UsvSwarmError

__all__ = ["non_negative", "positive"]


def _number(name: str, value, where, unit, error) -> float:
    what = f" of {unit}" if unit else ""
    prefix = f"{where}: " if where else ""
    if isinstance(value, bool):
        raise error(f"{prefix}{name} must be a number{what}, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise error(f"{prefix}{name} must be a number{what}, got {value!r}") from None


def positive(name: str, value, *, where=None, unit: str | None = None,
             error: type[Exception] = UsvSwarmError) -> float:
    """``float(value)`` if it is a finite number > 0, else ``error`` naming where, name and value.

    ``where``: the file (or key path) the value came from, put first in the message;
    ``unit``: e.g. ``"metres"`` (the message says "a positive number of metres");
    ``error``: the typed error of the caller's layer (MapError, PlanningError, ...).
    """
    v = _number(name, value, where, unit, error)
    if not (math.isfinite(v) and v > 0):
        what = f" of {unit}" if unit else ""
        prefix = f"{where}: " if where else ""
        raise error(f"{prefix}{name} must be a positive number{what}, got {value!r}")
    return v


def non_negative(name: str, value, *, where=None, unit: str | None = None,
                 error: type[Exception] = UsvSwarmError) -> float:
    """``float(value)`` if it is a finite number >= 0, else ``error`` (as :func:`positive`)."""
    v = _number(name, value, where, unit, error)
    if not (math.isfinite(v) and v >= 0):
        what = f" of {unit}" if unit else ""
        prefix = f"{where}: " if where else ""
        raise error(f"{prefix}{name} must be a non-negative number{what}, got {value!r}")
    return v
