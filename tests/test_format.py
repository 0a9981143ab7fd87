"""The one number formatter of the terminal and the report: 3 significant digits."""

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dualarm._format import is_count, num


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


METRICS_DOC = Path(__file__).resolve().parents[1] / "docs" / "metrics.md"


def _documented_metrics():
    """(name, unit) of every metric in docs/metrics.md's metric tables (not the measures')."""
    rows, section = [], ""
    for line in METRICS_DOC.read_text().splitlines():
        if line.startswith("## "):
            section = line
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if "metrics" not in section.lower() and "task" not in section.lower():
            continue
        if len(cells) == 3 and re.fullmatch(r"`[a-z0-9_]+`", cells[0]):
            rows.append((cells[0].strip("`"), cells[2]))
    return rows


def test_the_documented_metrics_are_counts_exactly_when_their_unit_is_one():
    rows = _documented_metrics()
    assert len(rows) > 20 and ("accel_limit_violations", "count") in rows
    for name, unit in rows:
        assert is_count(name) == (unit in ("count", "0/1")), (name, unit)
    # the per-group breakdown (`<metric>_<group>`) is what its metric is
    for name in ("accel_limit_violations", "accel_peak_ratio", "tracking_error_max_rad"):
        for group in ("left", "right", "torso", "carrier"):
            assert is_count(f"{name}_{group}") == is_count(name), (name, group)


@pytest.mark.parametrize(
    ("value", "name", "text"),
    [
        (8.0, "accel_limit_violations", "8"),  # a count held as a float
        (np.float64(3.0), "accel_limit_violations_torso", "3"),
        (21695.0, "samples_over_a_max", "21695"),  # every digit, not 3 significant ones
        (0.0, "box_dropped", "0"),
        (1.0, "box_dropped", "1"),
        (12.0, "n_placed", "12"),
        (5.0, "fewest_violations", "5"),
        (8.0, None, "8.00"),  # no name: the 3-digit rule, as before
        (8.0, "tracking_error_max_rad", "8.00"),  # whole, but radians
        (8.0, "internal_force_max_n", "8.00"),  # "_n" is newtons, not a count
        (8.0, "accel_limit_violations_mean", "8.00"),  # a statistic of counts is not one
        (2.5, "accel_limit_violations", "2.50"),  # not whole: no digit lost
        (math.nan, "accel_limit_violations", "-"),
        (math.inf, "trials", "inf"),
        (7, "trials", "7"),
    ],
)
def test_counts_print_as_integers_by_their_name(value, name, text):
    assert num(value, name) == text


def test_count_names():
    counts = (
        "accel_limit_violations pid_accel_limit_violations start_violations samples_over_a_max "
        "cells_over_a_max n n_trials trials placed correct_strict dropped placed_but_slipped "
        "planned_samples step_count ran_to_end"
    ).split()
    others = (
        "accel_peak_ratio trials_per_s env_steps_per_s violation_stop_s squeeze_setpoint_n "
        "completion_pct tracking_error_mean_rad_over_weld seed_mean composite"
    ).split()
    assert all(is_count(n) for n in counts), [n for n in counts if not is_count(n)]
    assert not any(is_count(n) for n in others), [n for n in others if is_count(n)]
    assert not is_count(None) and not is_count("")
