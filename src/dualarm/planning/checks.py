"""Input checks shared by the planners; every error names the argument it is about.

Malformed arguments (not numbers, NaN, shapes that do not broadcast, an unknown mode, a negative
number of seconds) raise :class:`~dualarm.errors.ConfigError`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.errors import ConfigError

__all__ = [
    "MODES",
    "broadcast",
    "check_accel_scale",
    "check_mode",
    "finite_array",
    "first_true",
    "seconds",
]

MODES = ("min_accel", "fixed_accel")
"""Solve modes: least acceleration per joint (default), or acceleration fixed at the bound."""

Array = NDArray[np.float64]


def first_true(mask: ArrayLike) -> int | None:
    """Flat index of the first true entry of ``mask``, or None if there is none."""
    hits = np.flatnonzero(np.ravel(mask))
    return int(hits[0]) if hits.size else None


def finite_array(value: Any, name: str) -> Array:
    """``value`` as a float array of any shape, or ConfigError if not numbers or not finite."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be numbers, got {value!r}") from exc
    i = first_true(~np.isfinite(arr))
    if i is not None:
        raise ConfigError(f"{name} must be finite; entry {i} is {arr.flat[i]}")
    return arr


def broadcast(arrays: dict[str, Array], what: str) -> list[Array]:
    """The named arrays broadcast to one shape (read-only views), or ConfigError naming shapes.

    Args:
        arrays: name -> array, in argument order.
        what: what the error calls the arrays (e.g. ``"arguments"``).
    """
    try:
        return list(np.broadcast_arrays(*arrays.values()))
    except ValueError as exc:
        shapes = ", ".join(f"{k}{a.shape}" for k, a in arrays.items())
        raise ConfigError(f"{what} must broadcast to one shape, got {shapes}") from exc


def check_mode(mode: Any) -> str:
    """Return ``mode`` if it is a known solve mode, else raise ConfigError listing them."""
    if not isinstance(mode, str) or mode not in MODES:
        raise ConfigError(f"mode must be one of {', '.join(map(repr, MODES))}; got {mode!r}")
    return mode


def check_accel_scale(accel_scale: Any) -> float:
    """Return ``accel_scale`` as a float in (0, 1], else raise ConfigError."""
    try:
        value = float(accel_scale)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"accel_scale must be a number in (0, 1], got {accel_scale!r}") from exc
    if not (0.0 < value <= 1.0):
        raise ConfigError(f"accel_scale must be in (0, 1], got {accel_scale!r}")
    return value


def seconds(value: Any, name: str) -> float:
    """Return ``value`` as a finite number of seconds >= 0, else raise ConfigError naming it."""
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be a number of seconds >= 0, got {value!r}") from exc
    if not math.isfinite(out) or out < 0.0:
        raise ConfigError(f"{name} must be a finite number of seconds >= 0, got {value!r}")
    return out
