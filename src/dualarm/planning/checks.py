"""Input checks shared by the planners; every error names the argument it is about.

Malformed arguments (not numbers, NaN, shapes that do not broadcast, an unknown mode, a negative
number of seconds) raise :class:`~dualarm.errors.ConfigError`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.errors import ConfigError

__all__ = [
    "MODES",
    "broadcast",
    "check_accel_scale",
    "check_mode",
    "dwell_per_waypoint",
    "finite_array",
    "first_true",
    "seconds",
    "segment_durations",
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


def dwell_per_waypoint(dwell: Any, k: int) -> Array:
    """Per-waypoint dwell [s], shape (K,): a scalar applies to intermediate waypoints only."""
    if np.ndim(dwell) == 0:
        out = np.full(k, seconds(dwell, "dwell"))
        out[0] = out[-1] = 0.0
        return out
    try:
        out = np.array(dwell, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"dwell must be numbers of seconds >= 0, got {dwell!r}") from exc
    if out.shape != (k,):
        raise ConfigError(
            f"dwell must be a scalar or have one entry per waypoint, shape ({k},); got shape "
            f"{out.shape}"
        )
    i = first_true(~np.isfinite(out) | (out < 0.0))
    if i is not None:
        raise ConfigError(f"dwell[{i}] must be a finite number of seconds >= 0, got {out[i]}")
    return out


def segment_durations(durations: Any, n_segments: int) -> list[float | None]:
    """One requested duration per segment (None for the least), or ConfigError on the count.

    The entries themselves are checked by the planner that uses them.
    """
    if durations is None:
        return [None] * n_segments
    if isinstance(durations, (str, bytes)) or not isinstance(durations, Sequence | np.ndarray):
        raise ConfigError(
            f"durations must be None or a sequence of {n_segments} segment durations [s] "
            f"(None entries use the minimum), got {durations!r}"
        )
    items = list(durations)
    if len(items) != n_segments:
        raise ConfigError(
            f"durations must have one entry per segment ({n_segments}), got {len(items)}"
        )
    return items
