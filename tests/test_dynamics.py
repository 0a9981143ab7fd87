"""Rigid-body dynamics: SPD mass matrix, skew symmetry, RNEA identity, MuJoCo cross-check."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import dualarm as da
from conftest import random_state


@pytest.fixture(scope="module")
def dyn_cache():
    return {}


def dynamics(robot, cache):
    key = (robot.name, robot.carrier)
    if key not in cache:
        cache[key] = da.Dynamics(robot)
    return cache[key]


def test_mass_matrix_symmetric_positive_definite(any_robot, dyn_cache, rng):
    dyn = dynamics(any_robot, dyn_cache)
    qs, _, _ = random_state(any_robot, rng, n=100)
    for q in qs:
        m = dyn.mass_matrix(q)
        assert np.array_equal(m, m.T)
        assert np.linalg.eigvalsh(m).min() > 0.0


def test_skew_symmetry_of_mdot_minus_2c(any_robot, dyn_cache, rng):
    dyn = dynamics(any_robot, dyn_cache)
    qs, vs, _ = random_state(any_robot, rng, n=20)
    h = 1e-6
    for q, v in zip(qs, vs):
        mdot = (dyn.mass_matrix(q + h * v) - dyn.mass_matrix(q - h * v)) / (2 * h)
        n = mdot - 2.0 * dyn.coriolis_matrix(q, v)
        scale = np.abs(mdot).max()
        assert np.abs(n + n.T).max() <= 1e-6 * scale
        # and the Coriolis matrix is the real one: C v + g is Pinocchio's nonlinear effects
        nle = dyn.coriolis_matrix(q, v) @ v + dyn.gravity(q)
        assert nle == pytest.approx(dyn.nonlinear_effects(q, v), abs=1e-9)


def test_rnea_identity(any_robot, dyn_cache, rng):
    dyn = dynamics(any_robot, dyn_cache)
    qs, vs, accs = random_state(any_robot, rng, n=50)
    for q, v, a in zip(qs, vs, accs):
        lhs = dyn.inverse_dynamics(q, v, a)
        rhs = dyn.mass_matrix(q) @ a + dyn.coriolis_matrix(q, v) @ v + dyn.gravity(q)
        assert np.abs(lhs - rhs).max() <= 1e-9
        # forward dynamics inverts inverse dynamics
        assert dyn.forward_dynamics(q, v, lhs) == pytest.approx(a, abs=1e-9)


def test_regressor_reproduces_inverse_dynamics(sda10, dyn_cache, rng):
    dyn = dynamics(sda10, dyn_cache)
    qs, vs, accs = random_state(sda10, rng, n=10)
    pi = dyn.inertial_parameters()
    for q, v, a in zip(qs, vs, accs):
        tau_rigid = dyn.inverse_dynamics(q, v, a) - sda10.armature * a
        assert dyn.regressor(q, v, a) @ pi == pytest.approx(tau_rigid, abs=1e-9)


def mujoco_inverse(robot, dyn, states):
    model = robot.build_mjspec().compile()
    # no contacts, limits, damping or friction: only the rigid-body dynamics are compared
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    assert np.all(model.dof_damping == 0) and np.all(model.dof_frictionloss == 0)
    data = mujoco.MjData(model)
    dof = np.array([model.joint(n).dofadr[0] for n in robot.joint_names])
    qpos = np.array([model.joint(n).qposadr[0] for n in robot.joint_names])
    assert model.nv == robot.nv
    errors = []
    for q, v, a in zip(*states):
        data.qpos[qpos], data.qvel[dof], data.qacc[dof] = q, v, a
        mujoco.mj_inverse(model, data)
        tau_mj = data.qfrc_inverse[dof]
        tau_pin = dyn.inverse_dynamics(q, v, a)
        errors.append(np.abs(tau_mj - tau_pin).max() / np.abs(tau_pin).max())
    return np.array(errors)


def test_pinocchio_matches_mujoco(any_robot, dyn_cache, rng):
    dyn = dynamics(any_robot, dyn_cache)
    errors = mujoco_inverse(any_robot, dyn, random_state(any_robot, rng, n=100))
    assert errors.max() <= 1e-8, f"max relative error {errors.max():.2e}"


def test_pinocchio_matches_mujoco_gravity_direction(sda10, rng):
    """A settable gravity vector: the same tilted gravity on both sides agrees too."""
    g = np.array([1.5, -0.5, -9.0])
    dyn = da.Dynamics(sda10, gravity=g)
    assert dyn.gravity_vector == pytest.approx(g)
    model = sda10.build_mjspec().compile()
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    model.opt.gravity[:] = g
    data = mujoco.MjData(model)
    dof = np.array([model.joint(n).dofadr[0] for n in sda10.joint_names])
    q, _, _ = random_state(sda10, rng, n=1)
    data.qpos[dof] = q[0]
    mujoco.mj_inverse(model, data)
    assert data.qfrc_inverse[dof] == pytest.approx(dyn.gravity(q[0]), rel=1e-9, abs=1e-9)


def point_jacobian(dyn, q, frame, offset):
    pose = dyn.frame_pose(q, frame)
    jac = dyn.frame_jacobian(q, frame)
    r = pose[:3, :3] @ offset
    skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    return jac[:3] - skew @ jac[3:]


def test_payload_copy_changes_gravity_by_jacobian_weight(sda10, dyn_cache, rng):
    dyn = dynamics(sda10, dyn_cache)
    mass, offset = 7.5, np.array([0.02, -0.03, 0.1])
    heavy = dyn.with_payload(mass, frame="left", com_offset_m=offset)
    assert heavy.total_mass() == pytest.approx(dyn.total_mass() + mass)
    qs, _, _ = random_state(sda10, rng, n=10)
    for q in qs:
        j_com = point_jacobian(dyn, q, "left", offset)
        expected = -j_com.T @ (mass * dyn.gravity_vector)
        assert heavy.gravity(q) - dyn.gravity(q) == pytest.approx(expected, abs=1e-9)
    # the original is untouched
    assert dyn.total_mass() == pytest.approx(99.0)


def test_each_dynamics_owns_its_pinocchio_model(sda10, dyn_cache, rng):
    """Scaling one Dynamics' link inertias (a mismatched belief) leaves any other untouched."""
    dyn = dynamics(sda10, dyn_cache)
    q = rng.uniform(sda10.limits.q_min, sda10.limits.q_max)
    nominal = dyn.mass_matrix(q)
    other = da.Dynamics(sda10)
    model = other.model
    for j in range(1, model.njoints):
        body = model.inertias[j]
        model.inertias[j] = pin.Inertia(body.mass * 1.1, body.lever, body.inertia * 1.1)
    assert other.total_mass() == pytest.approx(1.1 * dyn.total_mass())
    assert not np.allclose(other.mass_matrix(q), nominal)
    assert np.array_equal(dyn.mass_matrix(q), nominal)
    assert dyn.total_mass() == pytest.approx(99.0)


def test_unchecked_paths_return_fresh_arrays(sda10, dyn_cache, rng):
    dyn = dynamics(sda10, dyn_cache)
    qs, vs, acc = random_state(sda10, rng, n=2)
    tau = dyn.rnea(qs[0], vs[0], acc[0])
    kept = tau.copy()
    assert not np.shares_memory(tau, dyn.data.tau)
    dyn.rnea(qs[1], vs[1], acc[1])
    assert np.array_equal(tau, kept)
    assert tau == pytest.approx(dyn.inverse_dynamics(qs[0], vs[0], acc[0]), rel=1e-12, abs=1e-12)
    a = dyn.aba(qs[0], vs[0], tau)
    kept = a.copy()
    assert not np.shares_memory(a, dyn.data.ddq)
    dyn.aba(qs[1], vs[1], tau)
    assert np.array_equal(a, kept)
    assert a == pytest.approx(dyn.forward_dynamics(qs[0], vs[0], tau), rel=1e-12, abs=1e-12)
    assert a == pytest.approx(acc[0], rel=1e-8, abs=1e-8)


def test_dynamics_rejects_bad_input(sda10, dyn_cache):
    dyn = dynamics(sda10, dyn_cache)
    q = np.zeros(sda10.nv)
    q[3] = np.nan
    with pytest.raises(da.ConfigError, match="q must be finite; entry 3 is nan"):
        dyn.mass_matrix(q)
    with pytest.raises(da.ConfigError, match="q must have length 15, got length 3"):
        dyn.gravity(np.zeros(3))
    with pytest.raises(da.ModelError, match="unknown frame 'hand'.*'left', 'right'"):
        dyn.frame_pose(np.zeros(sda10.nv), "hand")
    with pytest.raises(da.ConfigError, match="payload mass_kg must be .* > 0, got -1"):
        dyn.with_payload(-1.0)
    with pytest.raises(da.ConfigError, match="gravity must have length 3"):
        dyn.gravity_vector = [0.0, -9.81]
