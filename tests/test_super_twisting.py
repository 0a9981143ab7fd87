"""The super-twisting reaching law: its gain condition, finite-time convergence, anti-windup.

The closed-loop tests run sliding mode on the exact model (the MuJoCo plant of the robot alone
and the Pinocchio model of the same description, ideal sensing) with a joint torque
disturbance ``M(q) delta(t)``: in joint-acceleration coordinates every joint then obeys
``s_i' = -k1 |s_i|^(1/2) sign(s_i) + w_i + delta_i(t)`` (docs/paper-mapping.md, eq. 30-31
row), with ``delta_i`` a sinusoid whose rate is bounded by ``L_i = A_i omega``.
"""

import numpy as np
import pytest

import dualarm as da
from control_plant import closed_loop
from dualarm.control import make_controller, reaching_time_bound, tolerated_disturbance_rate
from dualarm.control.reaching import default_super_twisting_gains, lyapunov_matrices

PHYSICS_DT = 1e-4  # [s]: the plant's step, the same for every control period below
Q_OFFSET = 0.02  # initial position error [rad] on every joint, from rest
DIST_HZ = 1.0


@pytest.fixture(scope="module")
def sda10_dyn(sda10):
    return da.Dynamics(sda10)


@pytest.fixture(scope="module")
def disturbance(sda10):
    """delta(t) = A sin(omega t + phi) per joint [rad/s^2], |A| in [1, 2]."""
    rng = np.random.default_rng(7)
    amp = rng.uniform(1.0, 2.0, sda10.nv)
    phase = rng.uniform(0.0, 2.0 * np.pi, sda10.nv)
    omega = 2.0 * np.pi * DIST_HZ
    return amp, phase, omega


def _run(sda10, sda10_dyn, disturbance, switching, dt, duration_s=0.8):
    """(t, s, tau, controller): the sliding variable the controller saw at each step."""
    amp, phase, omega = disturbance
    ctrl = make_controller("smc", sda10, dt, model=sda10_dyn, switching=switching)
    q_ref, zero = sda10.pose("ready"), np.zeros(sda10.nv)
    s_seen = []

    def record(step, episode):
        k = step.k
        e, de = step.q_meas - episode.ref.q[k], step.v_meas - episode.ref.v[k]
        s_seen.append(de + ctrl.lam * e)

    t, _, _, tau = closed_loop(
        ctrl,
        sda10,
        lambda t: (q_ref, zero, zero),
        duration_s,
        q0=q_ref + Q_OFFSET,
        n_sub=round(dt / PHYSICS_DT),
        record=record,
        disturbance=lambda t, q, v: sda10_dyn.mass_matrix(q) @ (amp * np.sin(omega * t + phase)),
    )
    return t, np.array(s_seen), tau, ctrl


@pytest.fixture(scope="module")
def runs(sda10, sda10_dyn, disturbance):
    """Super-twisting and sign, each at a 1 ms and a 0.5 ms control period."""
    return {
        (law, dt): _run(sda10, sda10_dyn, disturbance, law, dt)
        for law in ("super_twisting", "sign")
        for dt in (1e-3, 5e-4)
    }


def _steady(t, s, dt):
    """Largest |s| [rad/s] and |s'| [rad/s^2] (per-period difference) over t > 0.4 s, per joint."""
    late = t > 0.4
    ds = np.diff(s, axis=0) / dt
    return np.abs(s[late]).max(axis=0), np.abs(ds[late[1:]]).max(axis=0)


# ------------------------------------------------------------------------------ the maths
def test_gain_condition_is_where_the_lyapunov_matrices_are_definite():
    """L_max (closed form) is the largest L with Q -+ L N positive definite (bisection)."""
    rng = np.random.default_rng(0)
    for k1, k2 in rng.uniform(0.5, 40.0, (20, 2)):
        lo, hi = 0.0, k2
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            _, q_pm = lyapunov_matrices(k1, k2, mid)
            lo, hi = (mid, hi) if min(np.linalg.eigvalsh(q).min() for q in q_pm) > 0 else (lo, mid)
        l_max = float(tolerated_disturbance_rate(k1, k2))
        assert l_max == pytest.approx(lo, rel=1e-9)
        assert l_max < k2
        assert reaching_time_bound(k1, k2, 0.99 * l_max, 0.3, 1.0) > 0.0
        with pytest.raises(da.ConfigError, match=r"do not meet k2 > L .* tolerate L < "):
            reaching_time_bound(k1, k2, 1.01 * l_max, 0.3, 1.0)


def test_lyapunov_derivative_along_the_law():
    """V' along the perturbed law equals -zeta^T (Q - r L N) zeta / |zeta_1|, r = rho sgn(s)/L.

    Checked against a central difference of V along the vector field
    ``(s', z') = (-k1 |s|^(1/2) sign(s) + z, -k2 sign(s) + rho)``.
    """
    rng = np.random.default_rng(1)
    for _ in range(50):
        k1, k2 = rng.uniform(1.0, 30.0), rng.uniform(10.0, 400.0)
        rate = rng.uniform(0.05, 0.9) * float(tolerated_disturbance_rate(k1, k2))
        s, z = rng.choice([-1.0, 1.0]) * rng.uniform(0.01, 1.0), rng.normal(0.0, 5.0)
        rho = rng.uniform(-rate, rate)
        p, _ = lyapunov_matrices(k1, k2)

        def v_of(s, z, p=p):
            zeta = np.array([np.sign(s) * np.sqrt(abs(s)), z])
            return zeta @ p @ zeta

        ds, dz = -k1 * np.sqrt(abs(s)) * np.sign(s) + z, -k2 * np.sign(s) + rho
        h = 1e-7 * abs(s) / max(abs(ds), 1.0)
        dv = (v_of(s + h * ds, z + h * dz) - v_of(s - h * ds, z - h * dz)) / (2 * h)
        q_minus, q_plus = lyapunov_matrices(k1, k2, rate)[1]  # Q - L N, Q + L N
        q, n = 0.5 * (q_minus + q_plus), (q_plus - q_minus) / (2 * rate)
        r = rho * np.sign(s) / rate
        zeta = np.array([np.sign(s) * np.sqrt(abs(s)), z])
        expected = -zeta @ (q - r * rate * n) @ zeta / abs(zeta[0])
        assert dv == pytest.approx(expected, rel=1e-5, abs=1e-6)


def test_default_gains_follow_the_first_order_law():
    k, phi = np.array([4.0, 2.0]), np.array([0.05, 0.2])
    k1, k2 = default_super_twisting_gains(k, phi)
    assert k1 * np.sqrt(phi) == pytest.approx(k)  # = K sat(s / Phi) at the layer's edge
    assert k2 == pytest.approx(k1**2)
    assert tolerated_disturbance_rate(k1, k2) == pytest.approx(k2 / 2)


# ------------------------------------------------------------------------------ convergence
@pytest.mark.slow  # the four runs of the fixture: ~10 s
def test_super_twisting_reaches_zero_in_finite_time(sda10, disturbance, runs):
    """s and s' reach a neighbourhood of 0 within the theoretical time, of size O(dt^2), O(dt).

    The gains (the defaults from k = 4, Phi = 0.05) meet the condition for the disturbance's
    rate bound on every joint; halving the control period divides the steady |s| by ~4 and
    |s'| by ~2 (Levant's accuracy of the sampled law), and each joint enters that
    neighbourhood (twice its steady size) before the bound computed from its own start.
    """
    amp, phase, omega = disturbance
    rate = amp * omega  # |delta'| <= L_i [rad/s^3]
    t, s, _, ctrl = runs[("super_twisting", 1e-3)]
    k1, k2 = ctrl.twisting.k1, ctrl.twisting.k2
    assert np.all(rate < tolerated_disturbance_rate(k1, k2))
    s_ss = {}
    for dt in (1e-3, 5e-4):
        t, s, _, _ = runs[("super_twisting", dt)]
        s_ss[dt] = _steady(t, s, dt)
        s_max, ds_max = s_ss[dt]
        ds = np.vstack((np.zeros(sda10.nv), np.diff(s, axis=0) / dt))
        outside = (np.abs(s) > 2 * s_max) | (np.abs(ds) > 2 * ds_max)
        assert outside[0].all()  # every joint starts outside (s0 = lam * 0.02 = 0.4 rad/s)
        for i in range(sda10.nv):
            reached = t[np.flatnonzero(outside[:, i])[-1] + 1]
            bound = reaching_time_bound(k1[i], k2[i], rate[i], s[0, i], amp[i] * np.sin(phase[i]))
            assert reached <= bound, f"joint {i}: reached at {reached:.3f} s, bound {bound:.3f} s"
    s_ratio = s_ss[1e-3][0] / s_ss[5e-4][0]
    ds_ratio = s_ss[1e-3][1] / s_ss[5e-4][1]
    assert np.all((s_ratio > 3.5) & (s_ratio < 4.5)), f"|s| ratios {s_ratio}"
    assert np.all((ds_ratio > 1.8) & (ds_ratio < 2.2)), f"|s'| ratios {ds_ratio}"
    # the first-order sign law settles to O(dt) in s and O(1) in s' (for contrast)
    sign_1, sign_05 = (
        _steady(*runs[("sign", 1e-3)][:2], 1e-3),
        _steady(*runs[("sign", 5e-4)][:2], 5e-4),
    )
    assert np.all(np.abs(sign_1[0] / sign_05[0] - 2.0) < 0.5)
    assert np.all(np.abs(sign_1[1] / sign_05[1] - 1.0) < 0.25)


@pytest.mark.slow  # the fixture's runs, when run alone
def test_super_twisting_chatters_less_than_sign(sda10, disturbance, runs):
    """Same plant, disturbance and period: the chattering index (docs/metrics.md) is lower.

    The sign law's K = 4 rad/s^2 exceeds every |delta_i| <= 2 rad/s^2 (its reaching
    condition), as the super-twisting gains meet theirs.
    """
    amp, _, _ = disturbance
    tau_max = np.asarray(sda10.limits.tau_max)
    index = {}
    for law in ("super_twisting", "sign"):
        _, _, tau, ctrl = runs[(law, 1e-3)]
        if law == "sign":
            assert np.all(ctrl.k > amp)
        index[law] = float(np.mean(np.abs(np.diff(tau, axis=0)) / tau_max))
    assert index["super_twisting"] < index["sign"], index


# ------------------------------------------------------------------------------ anti-windup
def test_integrator_holds_while_the_governor_clips(sda10, sda10_dyn, monkeypatch):
    """A 0.1 rad step under the composite's governor (exact model, no compensation).

    While the governor limits a joint, its w does not move; after the governor lets go, s
    converges within the reaching-time bound from that moment's state (no disturbance:
    ``z = w``), and the error overshoots by less than the step. The same run with the hold
    disabled winds w up to more than 10 times the hold's largest |w|, and the error
    overshoots by more than the step.
    """
    q_ref, zero = sda10.pose("ready"), np.zeros(sda10.nv)

    def run(hold):
        ctrl = make_controller(
            "composite",
            sda10,
            1e-3,
            model=sda10_dyn,
            compensation=False,
            governor="clip",
            switching="super_twisting",
        )
        if not hold:
            integrate = ctrl.twisting.integrate
            monkeypatch.setattr(
                ctrl.twisting, "integrate", lambda s, h: integrate(s, np.zeros_like(h))
            )
        w, limited, s_seen = [], [], []

        def record(step, episode):
            w.append(ctrl.twisting.w.copy())
            limited.append(ctrl.info.accel_limited.copy())
            s_seen.append(ctrl.info.s.copy())

        t, q, qd, _ = closed_loop(
            ctrl, sda10, lambda t: (q_ref, zero, zero), 1.5, q0=q_ref + 0.1, n_sub=2, record=record
        )
        return t, q - qd, np.array(w), np.array(limited), np.array(s_seen), ctrl

    t, e, w, limited, s, ctrl = run(hold=True)
    assert limited.sum(axis=0).min() > 100  # every joint was held back for > 0.1 s
    w_before = np.vstack((np.zeros(sda10.nv), w[:-1]))
    assert np.array_equal(w[limited], w_before[limited])
    k1, k2 = ctrl.twisting.k1, ctrl.twisting.k2
    for i in range(sda10.nv):
        k = np.flatnonzero(limited[:, i])[-1] + 1  # the first step after the last limited one
        bound = reaching_time_bound(k1[i], k2[i], 0.0, s[k, i], w[k - 1, i])
        late = t > t[k] + bound
        assert late.any() and np.abs(s[late, i]).max() < 1e-3, f"joint {i}"
    _, e_wound, w_wound, _, _, _ = run(hold=False)
    assert np.abs(w_wound).max() > 10 * np.abs(w).max()
    assert _overshoot(e) < 0.1 < _overshoot(e_wound)


def _overshoot(e):
    """The largest error [rad] of the sign opposite to the start's, over time and joints."""
    return np.abs(np.where(np.sign(e) != np.sign(e[0]), e, 0.0)).max()


# ------------------------------------------------------------------------------ state, input
def test_super_twisting_state_resets_and_inputs_are_checked(sda10, sda10_dyn):
    rng = np.random.default_rng(3)
    lim = sda10.limits
    q = rng.uniform(lim.q_min, lim.q_max)
    inputs = [
        (
            q,
            rng.normal(0, 0.2, sda10.nv),
            q + rng.normal(0, 0.05, sda10.nv),
            rng.normal(0, 0.2, sda10.nv),
            rng.normal(0, 1.0, sda10.nv),
        )
        for _ in range(20)
    ]
    for name in ("smc", "composite"):
        ctrl = make_controller(
            name,
            sda10,
            1e-3,
            model=sda10_dyn,
            switching="super_twisting",
            st_k1=5.0,
            st_k2=[50.0] * sda10.nv,
        )
        first = [ctrl.compute(0.0, *x) for x in inputs]
        assert np.any(ctrl.twisting.w != 0.0)
        ctrl.reset()
        assert np.all(ctrl.twisting.w == 0.0)
        again = [ctrl.compute(0.0, *x) for x in inputs]
        assert all(np.array_equal(a, b) for a, b in zip(first, again)), name
        assert ctrl.twisting.k1 == pytest.approx(np.full(sda10.nv, 5.0))
    with pytest.raises(da.ConfigError, match="st_k1 must be > 0; entry 0 is -1"):
        make_controller("smc", sda10, 1e-3, switching="super_twisting", st_k1=-1.0)
    with pytest.raises(da.ConfigError, match="st_k2 must be a scalar or have length 15"):
        make_controller("composite", sda10, 1e-3, switching="super_twisting", st_k2=[1.0, 2.0])
    with pytest.raises(da.ConfigError, match="switching must be one of sign, sat, tanh, super_tw"):
        make_controller("smc", sda10, 1e-3, switching="twist")
