"""Gaussian memberships and GaussianGrid: hand-computed values, normalisation, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dualarm.fuzzy as fz
from dualarm.errors import ConfigError
from dualarm.fuzzy import GaussianGrid, gaussian

# The paper's eq. 11 example: c = 1.24, sigma = 0.7.
C_PAPER, S_PAPER = 1.24, 0.7


def test_public_names_import() -> None:
    for name in fz.__all__:
        assert getattr(fz, name) is not None


def test_paper_membership_by_hand() -> None:
    assert gaussian(1.24, C_PAPER, S_PAPER) == 1.0
    # one width away: exp(-1/2)
    assert gaussian(1.94, C_PAPER, S_PAPER) == pytest.approx(math.exp(-0.5), abs=1e-15)
    # two widths below: exp(-2)
    assert gaussian(1.24 - 1.4, C_PAPER, S_PAPER) == pytest.approx(math.exp(-2.0), abs=1e-15)
    # x = 0: z = -1.24 / 0.7 = -1.771428..., z^2 / 2 = 1.568979..., eta = 0.2082576...
    assert gaussian(0.0, C_PAPER, S_PAPER) == pytest.approx(
        math.exp(-0.5 * (1.24 / 0.7) ** 2), abs=1e-15
    )
    assert gaussian(0.0, C_PAPER, S_PAPER) == pytest.approx(0.2082576, abs=1e-7)


def test_grid_membership_vectorised() -> None:
    grid = GaussianGrid([C_PAPER], [S_PAPER])
    eta = grid.membership([1.24, 1.94, 0.54])
    assert eta.shape == (3, 1)
    np.testing.assert_allclose(eta[:, 0], [1.0, math.exp(-0.5), math.exp(-0.5)], atol=1e-15)
    batch = grid.membership(np.zeros((4, 2)))
    assert batch.shape == (4, 2, 1)


def test_uniform_grid_by_hand() -> None:
    grid = GaussianGrid.uniform(-1.0, 1.0, 5, overlap=0.5)
    np.testing.assert_allclose(grid.centres, [-1.0, -0.5, 0.0, 0.5, 1.0], atol=1e-15)
    # neighbours 0.5 apart cross at 0.5: exp(-1/2 (0.25 / sigma)^2) = 0.5
    sigma = 0.25 / math.sqrt(2.0 * math.log(2.0))
    np.testing.assert_allclose(grid.widths, sigma, rtol=1e-15)
    eta = grid.membership(-0.75)
    np.testing.assert_allclose(eta[:2], [0.5, 0.5], rtol=1e-14)


@pytest.mark.parametrize("overlap", [0.1, 0.5, 0.8, 0.95])
def test_uniform_neighbours_cross_at_overlap(overlap: float) -> None:
    grid = GaussianGrid.uniform(2.0, 5.0, 4, overlap=overlap)
    mids = 0.5 * (grid.centres[:-1] + grid.centres[1:])
    for k, x in enumerate(mids):
        eta = grid.membership(x)
        assert eta[k] == pytest.approx(overlap, rel=1e-13)
        assert eta[k + 1] == pytest.approx(overlap, rel=1e-13)


def test_normalized_by_hand() -> None:
    grid = GaussianGrid([0.0, 1.0], [1.0, 0.5])
    x = 0.4
    e0, e1 = math.exp(-0.5 * 0.4**2), math.exp(-0.5 * (0.6 / 0.5) ** 2)
    np.testing.assert_allclose(grid.normalized(x), [e0 / (e0 + e1), e1 / (e0 + e1)], rtol=1e-14)


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=-1e100, max_value=1e100, allow_nan=False))
def test_normalized_sums_to_one_and_is_non_negative(x: float) -> None:
    for grid in (
        GaussianGrid.uniform(-1.0, 1.0, 5),
        GaussianGrid([-1.0, 0.0, 0.5, 2.0, 3.0], [0.3, 0.5, 0.2, 1.0, 0.4]),
    ):
        mu = grid.normalized(x)
        assert np.all(np.isfinite(mu))
        assert np.all(mu >= 0.0)
        assert mu.sum() == pytest.approx(1.0, abs=1e-14)
        if abs(x) < 5.0:
            assert np.all(mu > 0.0)


def test_far_out_is_one_hot_on_the_dominant_membership() -> None:
    # Beyond the saturation points the input is clipped: the others are below exp(-50).
    tol = 4 * math.exp(-50.0)
    grid = GaussianGrid.uniform(-1.0, 1.0, 5)
    np.testing.assert_allclose(grid.normalized(1e300), [0, 0, 0, 0, 1], rtol=0, atol=tol)
    np.testing.assert_allclose(grid.normalized(-1e300), [1, 0, 0, 0, 0], rtol=0, atol=tol)
    np.testing.assert_array_equal(grid.normalized(1e300), grid.normalized(1e6))
    # with unequal widths the widest membership wins far away, on both sides
    wide = GaussianGrid([0.0, 1.0, 2.0], [0.3, 2.0, 0.3])
    np.testing.assert_allclose(wide.normalized(1e12), [0, 1, 0], rtol=0, atol=tol)
    np.testing.assert_allclose(wide.normalized(-1e12), [0, 1, 0], rtol=0, atol=tol)
    # no NaN from 0/0 where every raw membership underflows
    assert np.all(grid.membership(1e3) == 0.0)
    assert grid.normalized(1e3).sum() == 1.0


def test_saturation_points() -> None:
    grid = GaussianGrid([-1.0, 0.0, 0.5, 2.0, 3.0], [0.3, 0.5, 0.2, 1.0, 0.4])
    lo, hi = grid.saturation
    assert lo < -1.0 and hi > 3.0
    for x in (lo, hi):
        ell = grid.log_membership(x)
        gap = np.sort(ell)[-1] - np.sort(ell)[-2]
        assert gap >= 50.0 - 1e-9
    # beyond them, the exact (unclipped) log-ratios only grow
    for x in (lo - 10.0, hi + 10.0):
        ell = grid.log_membership(x)
        assert np.sort(ell)[-1] - np.sort(ell)[-2] > 50.0


def test_derivative_matches_finite_differences() -> None:
    grid = GaussianGrid([-1.0, 0.0, 0.5, 2.0], [0.3, 0.5, 0.2, 1.0])
    x = np.linspace(-1.5, 2.5, 17)
    mu, dmu = grid.normalized_and_derivative(x)
    np.testing.assert_allclose(mu, grid.normalized(x), atol=1e-15)
    h = 1e-6
    fd = (grid.normalized(x + h) - grid.normalized(x - h)) / (2 * h)
    np.testing.assert_allclose(dmu, fd, atol=1e-7)


@pytest.mark.parametrize(
    ("centres", "widths", "field"),
    [
        ([0.0, 1.0], [1.0, 0.0], "widths"),
        ([0.0, 1.0], [1.0, -2.0], "widths"),
        ([0.0, 1.0], [1.0], "widths"),
        ([1.0, 0.0], [1.0, 1.0], "centres"),
        ([0.0, 0.0], [1.0, 1.0], "centres"),
        ([0.0, float("nan")], [1.0, 1.0], "centres"),
        ([0.0, 1.0], [1.0, float("inf")], "widths"),
        ([], [], "centres"),
    ],
)
def test_bad_grid_raises_config_error(
    centres: list[float], widths: list[float], field: str
) -> None:
    with pytest.raises(ConfigError, match=field):
        GaussianGrid(centres, widths)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"lo": 0.0, "hi": 1.0, "n": 1}, "n"),
        ({"lo": 0.0, "hi": 1.0, "n": 2.5}, "n"),
        ({"lo": 1.0, "hi": 1.0, "n": 3}, "lo"),
        ({"lo": 0.0, "hi": 1.0, "n": 3, "overlap": 1.0}, "overlap"),
        ({"lo": 0.0, "hi": 1.0, "n": 3, "overlap": 0.0}, "overlap"),
    ],
)
def test_bad_uniform_raises_config_error(kwargs: dict[str, float], field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        GaussianGrid.uniform(**kwargs)  # type: ignore[arg-type]


def test_bad_width_in_gaussian_raises() -> None:
    with pytest.raises(ConfigError, match="width"):
        gaussian(0.0, 0.0, 0.0)


def test_grid_arrays_are_read_only() -> None:
    grid = GaussianGrid.uniform(0.0, 1.0, 3)
    with pytest.raises(ValueError):
        grid.centres[0] = 5.0
