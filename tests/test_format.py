"""The one number formatter of the terminal and the report: 3 significant digits."""

import math

import numpy as np
import pandas as pd
import pytest

from dualarm._format import num


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (0.000123456, "0.000123"),  # plain decimals down to 1e-4
        (0.00116, "0.00116"),
        (9.2e-05, "9.20e-05"),  # below 1e-4: scientific
        (9.9996e-05, "0.000100"),  # classified after rounding
        (0.5, "0.500"),  # trailing zeros kept: always 3 significant digits
        (1.0, "1.00"),
        (96.44, "96.4"),
        (99.96, "100"),
        (100.0, "100"),
        (999.6, "1000"),
        (1234.5, "1230"),  # [1e3, 1e5): rounded, written as an integer
        (12345.6, "12300"),
        (123456.0, "1.23e+05"),  # from 1e5: scientific
        (-0.00123, "-0.00123"),
        (0.0, "0"),
        (math.inf, "inf"),
        (math.nan, "-"),
        (None, ""),
        (pd.NA, "-"),
        (3, "3"),  # counts stay counts
        (np.int64(21695), "21695"),
        (np.float64(0.062), "0.0620"),
        (True, "True"),
        ("composite", "composite"),
    ],
)
def test_known_answers(value, text):
    assert num(value) == text


def test_a_small_non_zero_value_never_shows_as_zeros():
    for exponent in range(-12, 6):
        for mantissa in (1.0, 1.234, 4.9999, 9.87):
            text = num(mantissa * 10.0**exponent)
            assert float(text) != 0.0, text
            assert float(text) == pytest.approx(mantissa * 10.0**exponent, rel=6e-3)
