"""Numbers as text, to 3 significant digits: the one formatter of the terminal and the report.

The rule (:func:`num`):

- magnitudes in [1e-4, 1e3): plain decimals with 3 significant digits, trailing zeros kept
  (0.000123456 -> "0.000123", 0.5 -> "0.500", 96.44 -> "96.4", 100.0 -> "100");
- magnitudes in [1e3, 1e5): rounded to 3 significant digits, written as an integer
  (12345.6 -> "12300");
- smaller or larger magnitudes: scientific notation with 3 significant digits
  (9.2e-05 -> "9.20e-05", 123456.0 -> "1.23e+05");
- 0.0 is "0", infinities "inf" / "-inf", NaN and pandas' NA "-", None "";
- ints, bools and text as they are (a count stays a count).

So a non-zero value never shows as a row of zeros ("0.00").

A count is written as an integer even when it is held as a float (a metrics dict holds floats):
``num(8.0, "accel_limit_violations")`` is "8", where ``num(8.0)`` is "8.00". What is a count is
decided by the metric's or the column's name (:func:`is_count`, docs/metrics.md), never by
whether a float happens to be whole: a whole number of radians stays "8.00". A count that is not
whole (it cannot be, unless the name lies) keeps the rule above, so no digit is lost.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["COUNTS", "SMALL", "is_count", "num"]

SMALL = 1e-4
"""Below this magnitude :func:`num` writes scientific notation."""

_LARGE_INT = 1e3
_LARGE = 1e5

COUNTS = frozenset(
    "n violations samples trials steps drops cells studies failed feasible ran_to_end placed "
    "correct correct_strict completed dropped box_dropped placed_but_slipped slip_over_1mm".split()
)
"""Metric and column names that are integer counts whatever their pattern (:func:`is_count`)."""

_COUNT_PREFIXES = ("n_", "num_", "samples_", "cells_")
_COUNT_SUFFIXES = ("_count", "_violations", "_samples", "_steps", "_trials", "_drops", "_cells")
_NOT_COUNT_SUFFIXES = tuple(
    "_mean _std _median _rms _pct _ratio _fraction _rate _per_s _over_weld _over_setpoint".split()
)


def is_count(name: str | None) -> bool:
    """Whether the metric or table column ``name`` is an integer count.

    A count (docs/metrics.md: unit "count", or "0/1") is named so: one of :data:`COUNTS`
    ("trials", "placed", "box_dropped", ...), ``n_...``, ``samples_...``, ``cells_...``,
    ``..._count``, ``..._samples``, ``..._steps``, ``..._trials``, ``..._drops``, or any name
    with the word ``violations`` (``accel_limit_violations``, its per-group
    ``accel_limit_violations_torso``, ``fewest_violations``). A statistic of counts is not one:
    a name ending in ``_mean``, ``_std``, ``_median``, ``_rms``, ``_pct``, ``_ratio``,
    ``_fraction``, ``_rate``, ``_per_s``, ``_over_weld`` or ``_over_setpoint`` is never a count.
    None is not a count.
    """
    if name is None:
        return False
    key = name.strip().lower()
    if key in COUNTS:
        return True
    if key.endswith(_NOT_COUNT_SUFFIXES):
        return False
    return (
        key.startswith(_COUNT_PREFIXES)
        or key.endswith(_COUNT_SUFFIXES)
        or "violations" in key.split("_")
    )


def num(value: Any, name: str | None = None) -> str:
    """``value`` as text: floats to 3 significant digits (see the module docstring).

    Args:
        value: the number (or text, None, NA).
        name: the metric or column the value belongs to, or None. When it names a count
            (:func:`is_count`), a whole value is written as an integer ("8", "21695").
    """
    if value is None:
        return ""
    if value is pd.NA:
        return "-"
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, float):
        return str(value)
    if math.isnan(value):
        return "-"
    if math.isfinite(value) and value.is_integer() and is_count(name):
        return str(int(value))
    if value == 0.0 or not math.isfinite(value):
        return f"{value:g}"
    rounded = float(f"{value:.3g}")  # classified after rounding: 999.6 -> "1000"
    magnitude = abs(rounded)
    if magnitude >= _LARGE or magnitude < SMALL:
        return f"{value:.2e}"
    if magnitude >= _LARGE_INT:
        return f"{rounded:.0f}"
    return f"{rounded:#.3g}".rstrip(".")
