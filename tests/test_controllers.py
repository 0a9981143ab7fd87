"""Controllers on the MuJoCo plant: contract, convergence, Lyapunov, adaptation, governor."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dualarm as da
from control_plant import closed_loop
from dualarm.control import CONTROLLERS, make_controller

DT = 1e-3


@pytest.fixture(scope="module")
def sda10_dyn(sda10):
    return da.Dynamics(sda10)


def constant_reference(q_ref):
    z = np.zeros_like(q_ref)
    return lambda t: (q_ref, z, z)


def sine_reference(q0, amp, w):
    amp = np.broadcast_to(amp, np.shape(q0))

    def ref(t):
        return q0 + amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w**2 * np.sin(w * t)

    return ref


# ------------------------------------------------------------------------------ contract
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
@pytest.mark.parametrize("robot_name", ["sda10", "baxter"])
def test_controller_contract(name, robot_name, request):
    robot = request.getfixturevalue(robot_name)
    rng = np.random.default_rng(3)
    lim = robot.limits
    inputs = []
    for _ in range(30):
        q = rng.uniform(lim.q_min, lim.q_max)
        inputs.append(
            (
                q,
                rng.uniform(-1, 1, robot.nv) * lim.v_max,
                q + rng.normal(0, 0.05, robot.nv),
                rng.normal(0, 0.2, robot.nv),
                rng.normal(0, 1.0, robot.nv),
            )
        )
    ctrl = make_controller(name, robot, DT)
    first = [ctrl.compute(0.001 * k, *x) for k, x in enumerate(inputs)]
    for tau in first:
        assert tau.shape == (robot.nv,)
        assert np.all(np.isfinite(tau))
        assert np.all(np.abs(tau) <= lim.tau_max)
    assert ctrl.saturated.dtype == bool and ctrl.saturated.shape == (robot.nv,)
    # reset restores the initial behaviour exactly
    ctrl.reset()
    again = [ctrl.compute(0.001 * k, *x) for k, x in enumerate(inputs)]
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    # a second, fresh controller gives the same outputs for the same inputs
    other = make_controller(name, robot, DT)
    third = [other.compute(0.001 * k, *x) for k, x in enumerate(inputs)]
    assert all(np.array_equal(a, b) for a, b in zip(first, third))
    # unknown parameters are rejected with the valid names listed
    with pytest.raises(da.ConfigError, match=r"unknown parameter\(s\) 'bogus'.*valid: "):
        make_controller(name, robot, DT, bogus=1.0)


def test_bad_controller_inputs(sda10):
    with pytest.raises(da.ConfigError, match="unknown controller 'lqr'; valid: pid, "):
        make_controller("lqr", sda10, DT)
    with pytest.raises(da.ConfigError, match="dt must be a finite control period > 0"):
        make_controller("pid", sda10, 0.0)
    with pytest.raises(da.ConfigError, match="switching must be one of sign, sat, tanh"):
        make_controller("smc", sda10, DT, switching="bang")
    with pytest.raises(da.ConfigError, match="governor must be one of clip, scale, off"):
        make_controller("composite", sda10, DT, governor="hard")
    with pytest.raises(da.ConfigError, match="lam must be > 0; entry 0 is -1"):
        make_controller("smc", sda10, DT, lam=-1.0)
    with pytest.raises(da.ConfigError, match="k must be a scalar or have length 15"):
        make_controller("smc", sda10, DT, k=[1.0, 2.0])
    with pytest.raises(da.ConfigError, match="unknown model 'exact'"):
        make_controller("composite", sda10, DT, model="exact")
    ctrl = make_controller("pid", sda10, DT)
    z = np.zeros(sda10.nv)
    bad = z.copy()
    bad[4] = np.nan
    with pytest.raises(da.ConfigError, match="v must be finite; entry 4 is nan"):
        ctrl.compute(0.0, z, bad, z, z, z)
    with pytest.raises(da.ConfigError, match=r"q_d must have shape \(15,\), got \(3,\)"):
        ctrl.compute(0.0, z, z, np.zeros(3), z, z)


# ------------------------------------------------------------------------------ convergence
@pytest.mark.parametrize("name", ["computed_torque", "composite"])
def test_exact_model_step_error_converges(name, sda10, sda10_dyn):
    q_ref = sda10.pose("ready")
    ctrl = make_controller(name, sda10, DT, model=sda10_dyn)
    t, q, qd, _ = closed_loop(ctrl, sda10, constant_reference(q_ref), 2.0, q0=q_ref + 0.05)
    err = np.abs(q - qd).max(axis=1)
    assert err[0] == pytest.approx(0.05)
    assert err[-1] < 1e-5, f"{name}: final error {err[-1]:.2e} rad"


# ------------------------------------------------------------------------------ Lyapunov
def test_lyapunov_function_does_not_increase(sda10, sda10_dyn):
    """Eq. 30-31 for the law as implemented (acceleration form, see docs/paper-mapping.md).

    Plant = model plus a known bounded disturbance torque d = M(q) delta, delta a constant
    joint acceleration, so the ideal fuzzy parameters are Theta*_i = delta_i (the basis sums
    to one) and V = 1/2 s^T s + 1/2 sum_i |Theta*_i - Theta_i|^2 / Gamma_i.
    """
    rng = np.random.default_rng(5)
    delta = rng.uniform(-1.0, 1.0, sda10.nv)
    q_ref = sda10.pose("ready")
    gamma, boundary_layer = 50.0, 0.05
    ctrl = make_controller(
        "composite",
        sda10,
        DT,
        model=sda10_dyn,
        governor="off",
        gamma=gamma,
        boundary_layer=boundary_layer,
        rho=100.0,
        freeze_when_limited=False,
    )
    values, outside, s_max = [], [], []

    def record(step, episode):
        controller, k = episode.controller, step.k
        q_d, v_d = episode.ref.q[k], episode.ref.v[k]
        s = (step.v_meas - v_d) + controller.lam * (step.q_meas - q_d)
        theta_err = delta[:, None] - controller.theta
        values.append(0.5 * s @ s + 0.5 * np.sum(theta_err**2) / gamma)
        outside.append(np.abs(s).max() > boundary_layer)
        s_max.append(np.abs(s).max())

    closed_loop(
        ctrl,
        sda10,
        constant_reference(q_ref),
        1.0,
        q0=q_ref + 0.01,
        n_sub=20,
        disturbance=lambda t, q, v: sda10_dyn.mass_matrix(q) @ delta,
        record=record,
    )
    v = np.array(values)
    dv = np.diff(v)
    assert np.any(outside), "the run must start outside the boundary layer"
    # non-increasing, up to the O(dt^2) error of the zero-order hold
    assert np.all(dv <= 1e-6 * v[:-1] + 1e-12), f"max increase {dv.max():.3e}"
    # the sliding variable reaches the boundary layer (Theta~ need not vanish without
    # persistent excitation, so V itself need not go to zero)
    assert s_max[0] > boundary_layer and s_max[-1] < boundary_layer


# ------------------------------------------------------------------------------ adaptation
def test_adaptation_beats_plain_sliding_mode(sda10, sda10_dyn):
    """Unknown constant torque disturbance and a 30 % payload error: composite >= 5x better.

    The acceleration-form laws have a torque authority proportional to each joint's inertia,
    so the disturbance is sized per joint (a constant torque M(q0) delta0, |delta0| = 2 rad/s^2)
    and the payload (2 kg per gripper, the model believes 1.4 kg) keeps the wrist joints'
    uncertainty below the switching gain, where plain sliding mode is still well behaved.
    """
    model = sda10_dyn.with_payload(1.4, "left").with_payload(1.4, "right")  # the plant has 2 kg
    q0 = sda10.pose("ready")
    signs = np.random.default_rng(1).choice([-1.0, 1.0], sda10.nv)
    d_const = sda10_dyn.mass_matrix(q0) @ (2.0 * signs)
    ref = sine_reference(q0, 0.15, 1.0)
    gains = {"lam": 15.0, "k": 20.0, "boundary_layer": 0.2}
    errors = {}
    for name, extra in (("smc", {}), ("composite", {"gamma": 1000.0})):
        ctrl = make_controller(name, sda10, DT, model=model, **gains, **extra)
        t, q, qd, _ = closed_loop(
            ctrl, sda10, ref, 8.0, payload_kg=2.0, disturbance=lambda t, q, v: d_const
        )
        late = t > 4.0
        errors[name] = np.abs(q - qd)[late].mean()
    ratio = errors["smc"] / errors["composite"]
    assert ratio >= 5.0, f"smc {errors['smc']:.2e} rad, composite {errors['composite']:.2e} rad"


@pytest.mark.slow
def test_parameters_stay_bounded_under_persistent_vibration(sda10, sda10_dyn):
    """60 s of a 5 Hz sinusoidal disturbance: Theta stays in its ball and tracking stays bounded."""
    q0 = sda10.pose("ready")
    amp = sda10_dyn.mass_matrix(q0) @ np.full(sda10.nv, 3.0)  # 3 rad/s^2 on every joint
    rho = 5.0
    ctrl = make_controller("composite", sda10, DT, model=sda10_dyn, rho=rho, gamma=400.0)
    norms = []

    def record(step, episode):
        norms.append(np.linalg.norm(episode.controller.theta, axis=1).max())

    _, q, qd, _ = closed_loop(
        ctrl,
        sda10,
        sine_reference(q0, 0.1, 0.5),
        60.0,
        q0=q0,
        disturbance=lambda t, q, v: amp * np.sin(2 * np.pi * 5.0 * t),
        record=record,
    )
    norms = np.array(norms)
    assert np.all(np.isfinite(norms))
    assert norms.max() <= rho * (1 + 1e-12)
    err = np.abs(q - qd).max(axis=1)
    assert err[-10000:].max() < 0.02
    # and it did adapt: the parameters moved off zero
    assert norms[-1] > 0.01 * rho


# ------------------------------------------------------------------------------ governor
@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), scale=st.floats(0.01, 2.0))
def test_governor_limits_the_acceleration_asked_of_the_joints(sda10, sda10_dyn, seed, scale):
    rng = np.random.default_rng(seed)
    lim = sda10.limits
    q_d = rng.uniform(lim.q_min, lim.q_max)
    q = np.clip(q_d + rng.normal(0.0, scale * 0.1, sda10.nv), lim.q_min, lim.q_max)
    v = rng.uniform(-0.5, 0.5, sda10.nv) * lim.v_max
    v_d = v + rng.normal(0.0, scale, sda10.nv)
    a_d = rng.uniform(-1.0, 1.0, sda10.nv) * lim.a_max
    # a clipped torque changes every joint's acceleration through M^-1, so the model
    # acceleration is checked on unsaturated steps (the governor's own output always)
    for mode in ("clip", "scale"):
        ctrl = make_controller(
            "composite", sda10, DT, model=sda10_dyn, governor=mode, compensation=False
        )
        tau = ctrl.compute(0.0, q, v, q_d, v_d, a_d)
        if not ctrl.saturated.any():
            a_model = sda10_dyn.forward_dynamics(q, v, tau)
            assert np.all(np.abs(a_model) <= lim.a_max * (1 + 1e-9) + 1e-9)
        a_gov = ctrl.governor.apply(ctrl.nominal_acceleration(q, v, q_d, v_d, a_d)).a
        assert np.all(np.abs(a_gov) <= lim.a_max * (1 + 1e-12))
    # with the compensation on, the governed part is bounded and theta_hat rides on top
    ctrl = make_controller("composite", sda10, DT, model=sda10_dyn)
    for _ in range(5):
        tau = ctrl.compute(0.0, q, v, q_d, v_d, a_d)
    if not ctrl.saturated.any():
        a_model = sda10_dyn.forward_dynamics(q, v, tau)
        assert np.all(np.abs(a_model + ctrl.theta_hat) <= lim.a_max * (1 + 1e-9) + 1e-9)


# ------------------------------------------------------------------------------ Slotine-Li
def test_slotine_li_regressor_by_polarisation(sda10, sda10_dyn):
    ctrl = make_controller("slotine_li", sda10, DT, model=sda10_dyn)
    rng = np.random.default_rng(2)
    q = rng.uniform(sda10.limits.q_min, sda10.limits.q_max)
    v, w, a = rng.normal(0, 1, (3, sda10.nv))
    pi = ctrl.pi_0
    # with v_r = v it is the ordinary inverse dynamics (armature is added separately)
    y = ctrl.reference_regressor(q, v, v, a)
    assert y @ pi + sda10.armature * a == pytest.approx(
        sda10_dyn.inverse_dynamics(q, v, a), abs=1e-8
    )
    # the mixed term is symmetric in (v, v_r): the Christoffel C(q, v) v_r
    mixed = lambda x, z: ctrl.reference_regressor(q, x, z, np.zeros(sda10.nv)) @ pi  # noqa: E731
    g = sda10_dyn.gravity(q)
    assert mixed(v, w) - g == pytest.approx(mixed(w, v) - g, abs=1e-9)
    # and that C makes dM/dt - 2C skew-symmetric
    c = np.column_stack([mixed(v, e) - g for e in np.eye(sda10.nv)])
    h = 1e-6
    mdot = (sda10_dyn.mass_matrix(q + h * v) - sda10_dyn.mass_matrix(q - h * v)) / (2 * h)
    n = mdot - 2 * c
    assert np.abs(n + n.T).max() < 1e-6 * np.abs(mdot).max()


def test_slotine_li_learns_an_unknown_payload(sda10, sda10_dyn):
    q0 = sda10.pose("ready")  # the plant carries 8 kg per gripper, the model does not know
    period = 2 * np.pi / 1.5
    ref = sine_reference(q0, 0.2, 1.5)
    ctrl = make_controller("slotine_li", sda10, DT, model=sda10_dyn, gamma=0.5)
    t, q, qd, _ = closed_loop(ctrl, sda10, ref, 5 * period, payload_kg=8.0)
    err = np.abs(q - qd).mean(axis=1)
    first = err[t < period].mean()
    last = err[t > 4 * period].mean()
    assert last < 0.5 * first, f"first period {first:.2e} rad, last {last:.2e} rad"
    # the estimate moved away from the payload-free start
    assert not np.allclose(ctrl.pi_hat, ctrl.pi_0)
