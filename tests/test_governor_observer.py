"""The governor of the executed acceleration: observer, offset bound, reserve, constant basis.

Known answers: the observer's estimate of a constant disturbance converges as the closed form
of its discrete first-order law; the governor's bound on ``a + offset``; the constant basis
integrates a constant s.
"""

import numpy as np
import pytest

from dualarm.control.compensation import AdaptiveFuzzyCompensator
from dualarm.control.composite import CompositeParams
from dualarm.control.governor import AccelerationGovernor
from dualarm.control.observer import AccelerationObserver
from dualarm.errors import ConfigError

DT = 1e-3


def _observe(observer, delta, a_cmd, n, v0=0.3):
    """Run the observer on v' = a_cmd + delta (exact Euler), return delta_hat per step."""
    v = np.full(len(delta), v0)
    out = []
    for _ in range(n):
        out.append(observer.estimate(v.copy()).copy())
        observer.commanded(a_cmd)
        v = v + DT * (a_cmd + delta)
    return np.array(out)


def test_observer_converges_to_a_constant_disturbance_as_its_closed_form():
    omega = np.array([150.0, 40.0, 0.0])
    delta = np.array([7.5, -2.0, 3.0])
    a_cmd = np.array([-1.0, 0.5, 2.0])
    est = _observe(AccelerationObserver(3, omega, DT), delta, a_cmd, 200)
    k = np.arange(200)[:, None]
    # delta_hat[k + 1] = delta_hat[k] + omega dt (delta - delta_hat[k]), delta_hat[0] = 0
    expected = delta * (1.0 - (1.0 - omega * DT) ** k)
    np.testing.assert_allclose(est, expected, rtol=0, atol=1e-9)
    assert np.all(est[:, 2] == 0.0)  # bandwidth 0: not observed


def test_observer_reset_starts_again_from_the_velocity():
    obs = AccelerationObserver(2, 100.0, DT)
    _observe(obs, np.array([5.0, 5.0]), np.zeros(2), 50)
    assert np.all(obs.delta_hat > 1.0)
    obs.reset()
    assert np.all(obs.estimate(np.array([9.0, -9.0])) == 0.0)


@pytest.mark.parametrize(
    ("bandwidth", "match"),
    [
        (-1.0, r"bandwidth must be >= 0 \[rad/s\] per joint, some > 0; got \[-1.0, -1.0\]"),
        (0.0, r"some > 0; got \[0.0, 0.0\]"),
        (1000.0, r"bandwidth 1000 rad/s is too high .*\(bandwidth < 1000 rad/s\)"),
        (float("nan"), r"per joint, some > 0"),
    ],
)
def test_observer_rejects_bad_bandwidths(bandwidth, match):
    with pytest.raises(ConfigError, match=match):
        AccelerationObserver(2, bandwidth, DT)


def test_governor_bounds_the_predicted_executed_acceleration():
    a_max = np.array([2.0, 4.0, 6.0])
    gov = AccelerationGovernor(a_max, "clip", margin=np.array([0.5, 0.25, 0.0]))
    np.testing.assert_allclose(gov.a_max, [1.0, 3.0, 6.0])
    a = np.array([0.5, 2.5, -5.0])
    offset = np.array([0.8, -1.0, -2.0])  # predicted executed: 1.3, 1.5, -7.0
    out = gov.apply(a, offset)
    np.testing.assert_allclose(out.a + offset, [1.0, 1.5, -6.0])
    assert out.limited.tolist() == [True, False, True] and out.any_limited
    # nothing to limit: the input itself comes back
    quiet = gov.apply(np.zeros(3), np.array([0.1, 0.1, 0.1]))
    assert not quiet.any_limited and np.all(quiet.a == 0.0)
    # a reserve lowers the bound by that much, never below 0
    reserved = AccelerationGovernor(a_max, "clip", np.array([0.5, 0.25, 0.0]), [2.0, 1.0, 0.5])
    np.testing.assert_allclose(reserved.a_max, [0.0, 2.0, 5.5])
    np.testing.assert_allclose(reserved.apply(a, offset).a + offset, [0.0, 1.5, -5.5])


def test_governor_scale_mode_keeps_the_direction_within_the_reserved_bound():
    gov = AccelerationGovernor(np.array([2.0, 4.0]), "scale", reserve=np.array([0.0, 1.0]))
    out = gov.apply(np.array([3.0, 3.0]))
    np.testing.assert_allclose(out.a, [2.0, 2.0])  # joint 0 binds: factor 2/3
    assert out.limited.all()


@pytest.mark.parametrize("margin", [-0.1, 1.0, float("inf")])
def test_governor_rejects_a_margin_outside_0_1(margin):
    with pytest.raises(ConfigError, match=r"governor margin must be in \[0, 1\) per joint"):
        AccelerationGovernor(np.ones(2), "clip", margin)


@pytest.mark.parametrize("reserve", [-0.5, float("nan")])
def test_governor_rejects_a_negative_reserve(reserve):
    with pytest.raises(ConfigError, match=r"governor reserve must be >= 0 \[rad/s\^2\]"):
        AccelerationGovernor(np.ones(2), "clip", 0.0, reserve)


def test_the_constant_basis_integrates_a_constant_sliding_variable():
    gamma, rho = np.array([100.0, 100.0]), np.array([50.0, 0.2])
    comp = AdaptiveFuzzyCompensator(2, 0.1, 1.0, 5, gamma, rho, bias=True)
    x = np.zeros((2, 2))
    s = np.array([0.02, 0.02])
    for _ in range(100):
        _, w, total = comp.estimate(x)
        comp.adapt(w, total, s, DT)
    # b' = gamma s: 100 steps of 1 ms give 0.2 (rad/s^2); the second is projected at rho = 0.2
    np.testing.assert_allclose(comp.bias, [0.2, 0.2], rtol=1e-12)
    more = [comp.adapt(*comp.estimate(x)[1:], s, DT) for _ in range(100)]
    assert len(more) == 100
    np.testing.assert_allclose(comp.bias, [0.4, 0.2], rtol=1e-12)
    theta_hat, _, _ = comp.estimate(x)
    rules = theta_hat - comp.bias  # the fuzzy rules learned the same s through their bases
    assert np.all(rules > 0)
    comp.reset()
    assert np.all(comp.bias == 0.0)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("prediction_weight_s", -0.1, r"prediction_weight_s must be >= 0 \[s\]"),
        ("compensator_bias", "yes", r"compensator_bias must be true or false, got 'yes'"),
    ],
)
def test_composite_params_reject_bad_governor_settings(field, value, match):
    with pytest.raises(ConfigError, match=match):
        CompositeParams(**{field: value})
