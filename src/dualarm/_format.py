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
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["SMALL", "num"]

SMALL = 1e-4
"""Below this magnitude :func:`num` writes scientific notation."""

_LARGE_INT = 1e3
_LARGE = 1e5


def num(value: Any) -> str:
    """``value`` as text: floats to 3 significant digits (see the module docstring)."""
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
    if value == 0.0 or not math.isfinite(value):
        return f"{value:g}"
    rounded = float(f"{value:.3g}")  # classified after rounding: 999.6 -> "1000"
    magnitude = abs(rounded)
    if magnitude >= _LARGE or magnitude < SMALL:
        return f"{value:.2e}"
    if magnitude >= _LARGE_INT:
        return f"{rounded:.0f}"
    return f"{rounded:#.3g}".rstrip(".")
