"""The controller base contract: the per-step info record, the one saturation definition, the
governor's result, subclass construction order and the model protocols."""

import dataclasses

import numpy as np
import pytest

import dualarm as da
from dualarm.control import (
    CONTROLLERS,
    AccelerationGovernor,
    ControlInfo,
    Controller,
    ControllerParams,
    GovernedAcceleration,
    make_controller,
    saturate,
)
from dualarm.control.composite import Composite
from dualarm.dynamics import InverseDynamicsModel, RegressorModel

DT = 1e-3


@pytest.fixture(scope="module")
def sda10_dyn(sda10):
    return da.Dynamics(sda10)


def random_inputs(robot, n, seed, error=0.05, accel=1.0):
    """n tuples (q, v, q_d, v_d, a_d) with errors of about ``error`` rad."""
    rng = np.random.default_rng(seed)
    lim = robot.limits
    out = []
    for _ in range(n):
        q = rng.uniform(lim.q_min, lim.q_max)
        out.append(
            (
                q,
                rng.uniform(-1, 1, robot.nv) * lim.v_max,
                q + rng.normal(0, error, robot.nv),
                rng.normal(0, 0.2, robot.nv),
                rng.normal(0, accel, robot.nv) * lim.a_max,
            )
        )
    return out


# ------------------------------------------------------------------------------ saturation
def test_saturate_is_the_one_definition():
    tau_max = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    tau = np.array([0.5, -2.5, 3.0, np.inf, np.nan])
    out, saturated = saturate(tau, tau_max)
    assert out[:4].tolist() == [0.5, -2.0, 3.0, 4.0]
    # exactly at the limit is not saturated; beyond it (and NaN) is
    assert saturated.tolist() == [False, True, False, True, True]
    same, again = saturate(tau, tau_max, -tau_max)
    assert np.array_equal(same, out, equal_nan=True) and np.array_equal(again, saturated)


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_info_saturated_matches_the_torque_limits(name, sda10):
    # the composite's governor keeps these inputs off the torque limits: turn it off
    ctrl = make_controller(name, sda10, DT, **({"governor": "off"} if name == "composite" else {}))
    lim = sda10.limits
    seen = np.zeros(sda10.nv, dtype=bool)
    for x in random_inputs(sda10, 20, seed=1, error=0.5, accel=5.0):
        tau = ctrl.compute(0.0, *x)
        sat = ctrl.info.saturated
        assert np.all(np.abs(tau) <= lim.tau_max)
        # saturated joints sit on a limit; the others are within it
        assert np.array_equal(np.abs(tau[sat]), lim.tau_max[sat])
        assert np.all(np.abs(tau[~sat]) <= lim.tau_max[~sat])
        seen |= sat
    assert seen.any(), "large errors must saturate some joint"


# ------------------------------------------------------------------------------ info record
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_info_is_a_frozen_per_step_record(name, sda10):
    ctrl = make_controller(name, sda10, DT)
    nv = sda10.nv
    start = ctrl.info
    assert isinstance(start, ControlInfo)
    assert not start.saturated.any() and not start.accel_limited.any() and start.s is None
    inputs = random_inputs(sda10, 3, seed=2, error=0.5, accel=5.0)
    ctrl.compute(0.0, *inputs[0])
    first = ctrl.info
    kept = (
        first.saturated.copy(),
        first.accel_limited.copy(),
        None if first.s is None else first.s.copy(),
    )
    assert first.saturated.dtype == bool and first.saturated.shape == (nv,)
    assert first.accel_limited.dtype == bool and first.accel_limited.shape == (nv,)
    assert ctrl.saturated is first.saturated  # the read-only alias the simulation loop uses
    with pytest.raises(dataclasses.FrozenInstanceError):
        first.saturated = np.ones(nv, dtype=bool)  # type: ignore[misc]
    # the next call makes a new record and leaves the old one as it was
    ctrl.compute(0.0, *inputs[1])
    assert ctrl.info is not first
    assert np.array_equal(first.saturated, kept[0])
    assert np.array_equal(first.accel_limited, kept[1])
    if kept[2] is not None:
        assert np.array_equal(first.s, kept[2])
    ctrl.reset()
    assert not ctrl.info.saturated.any() and ctrl.info.s is None


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_info_sliding_variable(name, sda10):
    ctrl = make_controller(name, sda10, DT)
    q, v, q_d, v_d, a_d = random_inputs(sda10, 1, seed=3)[0]
    ctrl.compute(0.0, q, v, q_d, v_d, a_d)
    if name in ("pid", "computed_torque"):
        assert ctrl.info.s is None
    else:
        assert ctrl.info.s == pytest.approx((v - v_d) + ctrl.lam * (q - q_d), rel=1e-12)
    if name != "composite":
        assert not ctrl.info.accel_limited.any()


def test_info_accel_limited_marks_the_governed_joints(sda10, sda10_dyn):
    q = sda10.pose("ready")
    z = np.zeros(sda10.nv)
    a_d = np.zeros(sda10.nv)
    a_d[[1, 4]] = 3.0 * sda10.limits.a_max[[1, 4]]  # asks two joints for 3 a_max
    for mode, expected in (("clip", {1, 4}), ("scale", set(range(sda10.nv)))):
        ctrl = make_controller("composite", sda10, DT, model=sda10_dyn, governor=mode)
        ctrl.compute(0.0, q, z, q, z, a_d)
        assert set(np.flatnonzero(ctrl.info.accel_limited)) == expected
        ctrl.compute(0.0, q, z, q, z, z)
        assert not ctrl.info.accel_limited.any()
    ctrl = make_controller("composite", sda10, DT, model=sda10_dyn, governor="off")
    ctrl.compute(0.0, q, z, q, z, a_d)
    assert not ctrl.info.accel_limited.any()


# ------------------------------------------------------------------------------ governor
def test_governor_reports_what_it_limited():
    gov = AccelerationGovernor(np.array([1.0, 2.0, 3.0]), "clip")
    inside = gov.apply(np.array([0.5, -2.0, 1.0]))
    assert isinstance(inside, GovernedAcceleration)
    assert not inside.any_limited and not inside.limited.any()
    assert inside.a.tolist() == [0.5, -2.0, 1.0]
    out = gov.apply(np.array([0.5, -4.0, 1.0]))
    assert out.any_limited and out.limited.tolist() == [False, True, False]
    assert out.a.tolist() == [0.5, -2.0, 1.0]
    scaled = AccelerationGovernor(np.array([1.0, 2.0, 3.0]), "scale").apply(
        np.array([0.5, -4.0, 1.0])
    )
    assert scaled.any_limited and scaled.limited.all()
    assert scaled.a == pytest.approx([0.25, -2.0, 0.5])


class CopyingGovernor(AccelerationGovernor):
    """Returns fresh copies of everything, whether it limited or not."""

    def apply(self, a):
        res = super().apply(a)
        return GovernedAcceleration(res.a.copy(), res.limited.copy(), res.any_limited)


@pytest.mark.parametrize("mode", ["clip", "scale"])
@pytest.mark.parametrize("limited_adaptation", ["hedge", "freeze"])
def test_hedging_does_not_depend_on_the_governor_returning_its_input(
    sda10, sda10_dyn, mode, limited_adaptation
):
    kwargs = {"governor": mode, "limited_adaptation": limited_adaptation}
    plain = make_controller("composite", sda10, DT, model=sda10_dyn, **kwargs)
    copying = make_controller("composite", sda10, DT, model=sda10_dyn, **kwargs)
    copying.governor = CopyingGovernor(sda10.limits.a_max, mode)
    # a run near the ready pose that goes in and out of the governor's limits
    rng = np.random.default_rng(4)
    lim = sda10.limits
    q0 = sda10.pose("ready")
    inputs = []
    for k in range(60):
        q_d = q0 + 0.1 * np.sin(0.05 * k)
        v_d = np.full(sda10.nv, 0.005 * np.cos(0.05 * k))
        a_d = rng.uniform(-0.3, 0.3, sda10.nv) * lim.a_max * (4.0 if 10 <= k < 20 else 1.0)
        q = q_d + rng.normal(0.0, 1e-3, sda10.nv)
        v = v_d + rng.normal(0.0, 1e-2, sda10.nv)
        inputs.append((q, v, q_d, v_d, a_d))
    limited_steps = 0
    for x in inputs:
        a = plain.compute(0.0, *x)
        b = copying.compute(0.0, *x)
        assert np.array_equal(a, b)
        assert np.array_equal(plain.info.accel_limited, copying.info.accel_limited)
        limited_steps += bool(plain.info.accel_limited.any())
    assert 0 < limited_steps < len(inputs)
    if limited_adaptation == "hedge":
        assert plain.xi.any()  # the hedge was active
    assert np.array_equal(plain.theta, copying.theta)
    assert np.array_equal(plain.xi, copying.xi)


# ------------------------------------------------------------------------------ init order
@dataclasses.dataclass(frozen=True)
class CounterParams(ControllerParams):
    gain: float = 2.0


class Counter(Controller):
    """Sets all of its state after ``super().__init__``; counts its calls."""

    name = "counter"
    Params = CounterParams

    def __init__(self, robot, dt, model, params):
        super().__init__(robot, dt, model, params)
        self.gain = params.gain
        self.calls = 0
        self.resets = 0

    def _reset(self):
        self.calls = 0
        self.resets += 1

    def _compute(self, q, v, q_d, v_d, a_d):
        self.calls += 1
        return self._limited(-self.gain * (q - q_d) + self.calls)


def test_subclass_state_may_be_set_after_super_init(sda10):
    ctrl = Counter(sda10, DT, None, CounterParams())
    assert ctrl.resets == 0  # the base constructor calls no subclass method
    z = np.zeros(sda10.nv)
    q = np.full(sda10.nv, 0.1)
    first = ctrl.compute(0.0, q, z, z, z, z)
    assert first == pytest.approx(-0.2 + 1.0)
    ctrl.compute(0.0, q, z, z, z, z)
    ctrl.reset()
    assert ctrl.resets == 1 and ctrl.calls == 0
    assert np.array_equal(ctrl.compute(0.0, q, z, z, z, z), first)
    assert ctrl.control_dt_s == DT


class TracedComposite(Composite):
    """A composite subclass with its own state, set after ``super().__init__``."""

    def __init__(self, robot, dt, model, params):
        super().__init__(robot, dt, model, params)
        self.steps = 0

    def _reset(self):
        super()._reset()
        self.steps = 0

    def _compute(self, q, v, q_d, v_d, a_d):
        self.steps += 1
        return super()._compute(q, v, q_d, v_d, a_d)


def test_composite_subclass_state_after_super_init(sda10, sda10_dyn):
    params = Composite.Params()
    traced = TracedComposite(sda10, DT, sda10_dyn, params)
    plain = make_controller("composite", sda10, DT, model=sda10_dyn)
    inputs = random_inputs(sda10, 5, seed=6, error=0.01, accel=0.2)
    for x in inputs:
        assert np.array_equal(traced.compute(0.0, *x), plain.compute(0.0, *x))
    assert traced.steps == 5
    traced.reset()
    assert traced.steps == 0 and not traced.theta.any()


# ------------------------------------------------------------------------------ model protocols
class MatricesOnly:
    """A dynamics model with M, C and g only (no regressor, no fast inverse dynamics)."""

    def __init__(self, dyn):
        self.nv = dyn.nv
        self._dyn = dyn

    def mass_matrix(self, q):
        return self._dyn.mass_matrix(q)

    def coriolis_matrix(self, q, v):
        return self._dyn.coriolis_matrix(q, v)

    def gravity(self, q):
        return self._dyn.gravity(q)


def test_model_protocols(sda10, sda10_dyn):
    assert isinstance(sda10_dyn, RegressorModel)
    assert isinstance(sda10_dyn, InverseDynamicsModel)
    plain = MatricesOnly(sda10_dyn)
    assert not isinstance(plain, RegressorModel)
    assert not isinstance(plain, InverseDynamicsModel)
    with pytest.raises(
        da.ConfigError, match="slotine_li needs a model with a joint-torque regressor"
    ):
        make_controller("slotine_li", sda10, DT, model=plain)


@pytest.mark.parametrize("name", ["computed_torque", "smc", "composite"])
def test_a_model_without_fast_inverse_dynamics_gives_the_same_torques(name, sda10, sda10_dyn):
    fast = make_controller(name, sda10, DT, model=sda10_dyn)
    slow = make_controller(name, sda10, DT, model=MatricesOnly(sda10_dyn))
    for x in random_inputs(sda10, 5, seed=7, error=0.01, accel=0.2):
        assert slow.compute(0.0, *x) == pytest.approx(fast.compute(0.0, *x), rel=1e-9, abs=1e-9)


def test_model_based_controllers_need_a_model(sda10):
    params = CONTROLLERS["smc"].Params()
    with pytest.raises(da.ConfigError, match="smc needs a dynamics model"):
        CONTROLLERS["smc"](sda10, DT, None, params)


# ------------------------------------------------------------------------------ input check
def test_inputs_other_than_float_arrays_are_converted(sda10):
    a = make_controller("computed_torque", sda10, DT)
    b = make_controller("computed_torque", sda10, DT)
    q = sda10.pose("ready")
    z = np.zeros(sda10.nv)
    ints = np.arange(sda10.nv) % 3 - 1
    expected = a.compute(0.0, q, ints.astype(float), q, z, ints.astype(float))
    assert np.array_equal(b.compute(0.0, list(q), ints, tuple(q), list(z), ints), expected)
    # finite but huge: the quick dot-product check overflows, the full check passes them
    huge = np.full(sda10.nv, 1e200)
    assert np.all(np.isfinite(a.compute(0.0, q, z, q, huge, huge)))
    with pytest.raises(da.ConfigError, match="a_d must be finite; entry 2 is inf"):
        bad = z.copy()
        bad[2] = np.inf
        a.compute(0.0, q, z, q, z, bad)
