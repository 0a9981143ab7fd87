"""Zero-order TSK FuzzySystem and FuzzyBank: a hand-worked example, identities, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dualarm.errors import ConfigError
from dualarm.fuzzy import FuzzyBank, FuzzySystem, GaussianGrid

G1 = GaussianGrid([0.0, 1.0], [1.0, 1.0])
G2 = GaussianGrid([-1.0, 1.0], [0.5, 2.0])
IRREGULAR = GaussianGrid([-1.0, 0.0, 0.5, 2.0, 3.0], [0.3, 0.5, 0.2, 1.0, 0.4])


def test_hand_worked_two_input_example() -> None:
    """2 inputs x 2 memberships, x = (0.3, 0.2), Theta = (1, -2, 0.5, 3).

    Memberships (eq. 11 form):
      input 1 (c = 0, 1; sigma = 1, 1):   eta = exp(-0.045) = 0.955997481833,
                                                exp(-0.245) = 0.782704538242
      input 2 (c = -1, 1; sigma = 0.5, 2): eta = exp(-2.88) = 0.056134762834,
                                                exp(-0.08) = 0.923116346387
    Rules, last input fastest: (1,1), (1,2), (2,1), (2,2); product t-norm firing
      w = 0.053664691913, 0.882496902585, 0.043936933623, 0.722527353642;  sum 1.702625881763
    Normalised basis (eq. 10): zeta = w / sum
      = 0.031518780777, 0.518315216535, 0.025805395122, 0.424360607566
    Output (eq. 9): Y = zeta^T Theta = 0.280872867965
    """
    system = FuzzySystem((G1, G2), theta=[1.0, -2.0, 0.5, 3.0])
    x = np.array([0.3, 0.2])
    np.testing.assert_allclose(G1.membership(0.3), [0.955997481833, 0.782704538242], atol=1e-12)
    np.testing.assert_allclose(G2.membership(0.2), [0.056134762834, 0.923116346387], atol=1e-12)
    e1 = [math.exp(-0.045), math.exp(-0.245)]
    e2 = [math.exp(-2.88), math.exp(-0.08)]
    w = np.array([e1[0] * e2[0], e1[0] * e2[1], e1[1] * e2[0], e1[1] * e2[1]])
    np.testing.assert_allclose(
        w, [0.053664691913, 0.882496902585, 0.043936933623, 0.722527353642], atol=1e-12
    )
    zeta = system.basis(x)
    np.testing.assert_allclose(zeta, w / w.sum(), rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        zeta, [0.031518780777, 0.518315216535, 0.025805395122, 0.424360607566], atol=1e-12
    )
    assert float(system.output(x)) == pytest.approx(0.280872867965, abs=1e-12)
    assert float(system(x)) == pytest.approx(float(zeta @ [1.0, -2.0, 0.5, 3.0]), abs=1e-15)
    np.testing.assert_array_equal(system.rules, [[0, 0], [0, 1], [1, 0], [1, 1]])


def test_batch_and_multi_output_shapes() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(7, 2))
    single = FuzzySystem((G1, G2), theta=rng.normal(size=4))
    assert single.basis(x).shape == (7, 4)
    assert single.output(x).shape == (7,)
    multi = single.with_theta(rng.normal(size=(4, 3)))
    assert multi.output(x).shape == (7, 3)
    assert multi.output(x[0]).shape == (3,)
    assert multi.n_outputs == 3
    for b in range(7):
        np.testing.assert_allclose(multi.output(x)[b], multi.basis(x[b]) @ multi.theta, atol=1e-15)


def test_basis_is_the_gradient_with_respect_to_theta() -> None:
    rng = np.random.default_rng(1)
    system = FuzzySystem((G1, G2, IRREGULAR), theta=rng.normal(size=2 * 2 * 5))
    x = np.array([0.2, -0.4, 1.1])
    zeta = system.basis(x)
    theta = np.asarray(system.theta)
    h = 1e-3
    for k in range(system.n_rules):
        bumped = theta.copy()
        bumped[k] += h
        diff = float(system.with_theta(bumped).output(x)) - float(system.output(x))
        assert diff / h == pytest.approx(zeta[k], abs=1e-10)


finite = st.floats(min_value=-1e100, max_value=1e100, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(arrays(np.float64, (3,), elements=finite))
def test_basis_sums_to_one_and_is_non_negative(x: np.ndarray) -> None:
    full = FuzzySystem((G1, G2, IRREGULAR))
    pruned = FuzzySystem((G1, G2, IRREGULAR), rules=full.rules[::3].copy())
    for system in (full, pruned):
        zeta = system.basis(x)
        assert np.all(np.isfinite(zeta))
        assert np.all(zeta >= 0.0)
        assert zeta.sum() == pytest.approx(1.0, abs=1e-13)
        if np.all(np.abs(x) < 3.0):
            assert np.all(zeta > 0.0)


def test_far_from_every_centre_no_nan() -> None:
    system = FuzzySystem((G1, G2))
    zeta = system.basis([[1e6, -1e6], [1e300, 1e300], [-40.0, 40.0]])
    assert np.all(np.isfinite(zeta))
    np.testing.assert_allclose(zeta.sum(axis=1), 1.0, atol=1e-15)


def test_full_rule_list_in_any_order_equals_the_full_grid() -> None:
    rng = np.random.default_rng(2)
    full = FuzzySystem((G1, IRREGULAR), theta=rng.normal(size=10))
    perm = rng.permutation(10)
    shuffled = FuzzySystem((G1, IRREGULAR), rules=full.rules[perm], theta=full.theta[perm])
    assert not shuffled.full_grid
    x = rng.normal(size=(20, 2)) * 2.0
    np.testing.assert_allclose(shuffled.basis(x), full.basis(x)[:, perm], atol=1e-15)
    np.testing.assert_allclose(shuffled.output(x), full.output(x), atol=1e-14)


def test_pruned_basis_is_the_renormalised_restriction_of_the_full_basis() -> None:
    rng = np.random.default_rng(3)
    grids = (GaussianGrid.uniform(-1, 1, 3),) * 4  # 3^4 = 81 rules
    full = FuzzySystem(grids)
    keep = np.sort(rng.choice(81, size=33, replace=False))  # the paper keeps 33 rules
    pruned = FuzzySystem(grids, rules=full.rules[keep])
    x = rng.normal(size=(50, 4))
    restricted = full.basis(x)[:, keep]
    np.testing.assert_allclose(
        pruned.basis(x), restricted / restricted.sum(axis=1, keepdims=True), atol=1e-14
    )


def test_prune_keeps_the_rules_that_fire_most() -> None:
    grids = (GaussianGrid.uniform(-1, 1, 3),) * 2
    rng = np.random.default_rng(4)
    theta = rng.normal(size=9)
    full = FuzzySystem(grids, theta=theta)
    # samples near (1, 1): the rules touching membership 2 of both inputs fire most
    x = 1.0 + 0.05 * rng.normal(size=(200, 2))
    totals = full.firing_totals(x)
    pruned = full.prune(x, 4)
    expected = np.sort(np.argsort(-totals)[:4])
    np.testing.assert_array_equal(pruned.rules, full.rules[expected])
    np.testing.assert_array_equal(pruned.theta, theta[expected])
    assert [2, 2] in pruned.rules.tolist()
    assert full.prune(x, 9).basis(x[:3]) == pytest.approx(full.basis(x[:3]), abs=1e-15)


def test_least_squares_recovers_an_exactly_representable_function() -> None:
    rng = np.random.default_rng(5)
    grids = (GaussianGrid.uniform(-1, 1, 5), GaussianGrid.uniform(0, 3, 4))
    theta_true = rng.normal(size=20)
    system = FuzzySystem(grids)
    x = np.column_stack([rng.uniform(-1.2, 1.2, 400), rng.uniform(-0.2, 3.2, 400)])
    y = system.basis(x) @ theta_true
    fitted = system.fit(x, y)
    np.testing.assert_allclose(fitted.theta, theta_true, atol=1e-8)
    two = system.fit(x, np.column_stack([y, 2 * y]))
    np.testing.assert_allclose(two.theta[:, 1], 2 * theta_true, atol=1e-8)


def _bank_reference(bank: FuzzyBank, x: np.ndarray, theta: np.ndarray) -> tuple:
    zetas, ys = [], []
    for i in range(bank.n_systems):
        system = FuzzySystem(bank.system_grids(i), theta=theta[i])
        zetas.append(system.basis(x[i]))
        ys.append(float(system.output(x[i])))
    return np.array(zetas), np.array(ys)


@pytest.mark.parametrize("scale", [0.1, 1.0, 30.0, 1e6])
def test_bank_equals_single_systems_joint_by_joint(scale: float) -> None:
    rng = np.random.default_rng(6)
    grids = (GaussianGrid.uniform(-0.2, 0.2, 5), GaussianGrid.uniform(-1.0, 1.0, 5))
    bank = FuzzyBank.shared(grids, 15)
    assert bank.n_rules == 25
    theta = rng.normal(size=(15, 25))
    x = rng.normal(size=(15, 2)) * np.array([0.2, 1.0]) * scale
    zeta, y = bank.basis_and_output(x, theta)
    zeta_ref, y_ref = _bank_reference(bank, x, theta)
    np.testing.assert_allclose(zeta, zeta_ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(y, y_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(bank.basis(x), zeta, atol=0)
    np.testing.assert_allclose(bank.output(x, theta), y, atol=0)


def test_bank_with_per_system_and_irregular_grids() -> None:
    rng = np.random.default_rng(7)
    per = [(GaussianGrid.uniform(-s, s, 5), IRREGULAR) for s in np.linspace(0.1, 1.0, 6)]
    bank = FuzzyBank.per_system(per)
    theta = rng.normal(size=(6, 25))
    x = rng.normal(size=(6, 2)) * 2.0
    zeta, y = bank.basis_and_output(x, theta)
    zeta_ref, y_ref = _bank_reference(bank, x, theta)
    np.testing.assert_allclose(zeta, zeta_ref, atol=1e-14)
    np.testing.assert_allclose(y, y_ref, atol=1e-13)
    mixed = FuzzyBank.shared((G1, IRREGULAR, G2), 3)  # sizes 2, 5, 2: unstacked path
    x3 = rng.normal(size=(3, 3))
    th3 = rng.normal(size=(3, 20))
    z3, y3 = mixed.basis_and_output(x3, th3)
    z3_ref, y3_ref = _bank_reference(mixed, x3, th3)
    np.testing.assert_allclose(z3, z3_ref, atol=1e-14)
    np.testing.assert_allclose(y3, y3_ref, atol=1e-13)


@settings(max_examples=100, deadline=None)
@given(arrays(np.float64, (15, 2), elements=finite))
def test_bank_basis_sums_to_one_everywhere(x: np.ndarray) -> None:
    bank = FuzzyBank.shared(
        (GaussianGrid.uniform(-0.2, 0.2, 5), GaussianGrid.uniform(-1, 1, 5)), 15
    )
    zeta = bank.basis(x)
    assert np.all(np.isfinite(zeta))
    assert np.all(zeta >= 0.0)
    np.testing.assert_allclose(zeta.sum(axis=1), 1.0, atol=1e-13)


def test_bad_inputs_raise_config_error_naming_the_field() -> None:
    system = FuzzySystem((G1, G2))
    with pytest.raises(ConfigError, match="x must have shape"):
        system.basis([1.0, 2.0, 3.0])
    with pytest.raises(ConfigError, match="x must be finite"):
        system.basis([np.nan, 0.0])
    with pytest.raises(ConfigError, match="theta"):
        FuzzySystem((G1, G2), theta=np.zeros(5))
    with pytest.raises(ConfigError, match="rules"):
        FuzzySystem((G1, G2), rules=[[0, 2]])
    with pytest.raises(ConfigError, match="rules"):
        FuzzySystem((G1, G2), rules=[[0, 1], [0, 1]])
    with pytest.raises(ConfigError, match="rules"):
        FuzzySystem((G1, G2), rules=[[0.0, 1.0]])
    with pytest.raises(ConfigError, match="grids"):
        FuzzySystem(())
    with pytest.raises(ConfigError, match=r"grids\[1\]"):
        FuzzySystem((G1, "not a grid"))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="n_keep"):
        system.prune(np.zeros((3, 2)), 0)
    with pytest.raises(ConfigError, match="ridge"):
        system.fit(np.zeros((3, 2)), np.zeros(3), ridge=-1.0)
    with pytest.raises(ConfigError, match="y must"):
        system.fit(np.zeros((3, 2)), np.zeros(4))
    bank = FuzzyBank.shared((G1, G2), 3)
    with pytest.raises(ConfigError, match="x must have shape"):
        bank.basis(np.zeros((2, 2)))
    with pytest.raises(ConfigError, match="theta must have shape"):
        bank.output(np.zeros((3, 2)), np.zeros((3, 5)))
    with pytest.raises(ConfigError, match="n_systems"):
        FuzzyBank.shared((G1, G2), 0)
    with pytest.raises(ConfigError, match=r"grids\[1\]"):
        FuzzyBank.per_system([(G1, G2), (G1, IRREGULAR)])
