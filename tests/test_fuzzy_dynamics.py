"""FuzzyDynamics on small Pinocchio models and on a closed-form two-link arm.

Held-out error bounds asserted here (4-joint spatial arm, box +-0.8 rad around q = 0.3 rad,
default settings; measured values in brackets):
  M: median < 1 %  [0.27 %], max < 5 %  [2.2 %]
  g: median < 1 %  [0.13 %], max < 4 %  [0.9 %]
  C v: median < 8 %  [2.1 %];  C: median < 10 %  [3.0 %]
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from dualarm.bench.fuzzy import PinocchioModel
from dualarm.errors import ConfigError
from dualarm.fuzzy import DynamicsTerms, FitReport, FuzzyDynamics
from dualarm.fuzzy.term_blocks import TermBlocks


def _link(name: str, mass: float, com: tuple, inertia: tuple) -> str:
    return (
        f'<link name="{name}"><inertial><origin xyz="{com[0]} {com[1]} {com[2]}"/>'
        f'<mass value="{mass}"/><inertia ixx="{inertia[0]}" iyy="{inertia[1]}" '
        f'izz="{inertia[2]}" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    )


def _joint(name: str, parent: str, child: str, xyz: tuple, axis: tuple) -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="0 0 0"/>'
        f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
        f'<limit lower="-2.8" upper="2.8" effort="100" velocity="3.0"/></joint>'
    )


# A 4-joint spatial arm: yaw, pitch, roll, pitch, with offset centres of mass.
ARM4 = (
    '<robot name="arm4">'
    + _link("base", 2.0, (0, 0, 0.05), (0.01, 0.01, 0.01))
    + _link("l1", 3.0, (0, 0, 0.15), (0.03, 0.03, 0.01))
    + _joint("j1", "base", "l1", (0, 0, 0.1), (0, 0, 1))
    + _link("l2", 2.5, (0.2, 0, 0.02), (0.01, 0.04, 0.04))
    + _joint("j2", "l1", "l2", (0, 0, 0.3), (0, 1, 0))
    + _link("l3", 1.5, (0.15, 0.03, 0), (0.005, 0.02, 0.02))
    + _joint("j3", "l2", "l3", (0.4, 0, 0), (1, 0, 0))
    + _link("l4", 1.0, (0.1, 0, 0.03), (0.004, 0.01, 0.01))
    + _joint("j4", "l3", "l4", (0.3, 0, 0), (0, 1, 0))
    + "</robot>"
)

# A small tree: a torso yaw joint carrying two 2-joint branches ("left" and "right").
TREE5 = (
    '<robot name="tree5">'
    + _link("base", 2.0, (0, 0, 0.05), (0.01, 0.01, 0.01))
    + _link("torso", 8.0, (0, 0, 0.2), (0.2, 0.2, 0.1))
    + _joint("t", "base", "torso", (0, 0, 0.5), (0, 0, 1))
    + _link("la", 2.0, (0, 0.15, 0), (0.02, 0.005, 0.02))
    + _joint("l1", "torso", "la", (0, 0.2, 0.4), (1, 0, 0))
    + _link("lb", 1.0, (0, 0.12, 0), (0.01, 0.003, 0.01))
    + _joint("l2", "la", "lb", (0, 0.3, 0), (0, 0, 1))
    + _link("ra", 2.0, (0, -0.15, 0), (0.02, 0.005, 0.02))
    + _joint("r1", "torso", "ra", (0, -0.2, 0.4), (1, 0, 0))
    + _link("rb", 1.0, (0, -0.12, 0), (0.01, 0.003, 0.01))
    + _joint("r2", "ra", "rb", (0, -0.3, 0), (0, 0, 1))
    + "</robot>"
)


class TwoLinkPlanar:
    """Closed-form planar two-link arm in a vertical plane (Spong's textbook model)."""

    nv = 2
    m1, m2, l1, lc1, lc2, i1, i2, g0 = 2.0, 1.5, 0.5, 0.25, 0.2, 0.05, 0.03, 9.81

    def _consts(self) -> tuple[float, float, float]:
        a = self.m1 * self.lc1**2 + self.m2 * (self.l1**2 + self.lc2**2) + self.i1 + self.i2
        b = self.m2 * self.l1 * self.lc2
        c = self.m2 * self.lc2**2 + self.i2
        return a, b, c

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        a, b, c = self._consts()
        c2 = math.cos(q[1])
        return np.array([[a + 2 * b * c2, c + b * c2], [c + b * c2, c]])

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        h = -self._consts()[1] * math.sin(q[1])
        return np.array([[h * v[1], h * (v[0] + v[1])], [-h * v[0], 0.0]])

    def gravity(self, q: np.ndarray) -> np.ndarray:
        k1 = (self.m1 * self.lc1 + self.m2 * self.l1) * self.g0
        k2 = self.m2 * self.lc2 * self.g0
        return np.array(
            [k1 * math.cos(q[0]) + k2 * math.cos(q[0] + q[1]), k2 * math.cos(q[0] + q[1])]
        )


Q0 = 0.3
HALF = 0.8


@pytest.fixture(scope="module")
def arm() -> PinocchioModel:
    return PinocchioModel(pin.buildModelFromXML(ARM4))


@pytest.fixture(scope="module")
def arm_fit(arm: PinocchioModel) -> FuzzyDynamics:
    n = arm.nv
    return FuzzyDynamics.fit(arm, np.full(n, Q0 - HALF), np.full(n, Q0 + HALF), np.full(n, 2.0))


def _states(n: int, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(Q0 - HALF, Q0 + HALF, (count, n)), rng.uniform(-2.0, 2.0, (count, n))


def test_held_out_errors_are_within_the_stated_bounds(arm_fit: FuzzyDynamics) -> None:
    report = arm_fit.fit_report
    assert isinstance(report, FitReport)
    assert report.n_train == 3000 and report.n_test == 200
    assert report.n_parameters == arm_fit.n_parameters
    assert report.m_rel_err_median < 0.01
    assert report.m_rel_err_max < 0.05
    assert report.g_rel_err_median < 0.01
    assert report.g_rel_err_max < 0.04
    assert report.cv_rel_err_median < 0.08
    assert report.c_rel_err_median < 0.10
    assert report.m_not_pd_fraction == 0.0
    assert set(report.as_dict()) >= {"m_rel_err_median", "g_rel_err_max", "cv_rel_err_median"}


def test_independent_check_against_pinocchio(arm: PinocchioModel, arm_fit: FuzzyDynamics) -> None:
    qs, vs = _states(arm.nv, 50, seed=11)
    err_m = [
        np.linalg.norm(arm_fit.mass_matrix(q) - arm.mass_matrix(q))
        / np.linalg.norm(arm.mass_matrix(q))
        for q in qs
    ]
    g_rms = np.sqrt(np.mean([np.sum(arm.gravity(q) ** 2) for q in qs]))
    err_g = [np.linalg.norm(arm_fit.gravity(q) - arm.gravity(q)) / g_rms for q in qs]
    assert np.median(err_m) < 0.01 and np.max(err_m) < 0.05
    assert np.median(err_g) < 0.01 and np.max(err_g) < 0.04


def test_structure_serial_chain(arm_fit: FuzzyDynamics) -> None:
    # M of a serial chain never depends on the first joint; the last diagonal entry of a chain
    # whose last joint is a plain rotation is constant.
    for j in range(4):
        for k in range(j, 4):
            assert 0 not in arm_fit.mass_inputs(j, k)
    assert arm_fit.mass_inputs(3, 3) == ()
    # a yaw first axis does not move any mass against gravity
    assert arm_fit.gravity_inputs(0) == ()
    np.testing.assert_allclose(arm_fit.gravity(np.full(4, 0.1))[0], 0.0, atol=1e-9)


def test_mass_matrix_is_symmetric(arm_fit: FuzzyDynamics) -> None:
    qs, _ = _states(4, 10, seed=1)
    for q in qs:
        m = arm_fit.mass_matrix(q)
        np.testing.assert_array_equal(m, m.T)
        assert np.linalg.eigvalsh(m)[0] > 0.0


def test_mass_derivative_matches_finite_differences(arm_fit: FuzzyDynamics) -> None:
    qs, _ = _states(4, 5, seed=2)
    h = 1e-6
    for q in qs:
        d = arm_fit.mass_matrix_derivative(q)
        for p in range(4):
            e = np.zeros(4)
            e[p] = h
            fd = (arm_fit.mass_matrix(q + e) - arm_fit.mass_matrix(q - e)) / (2 * h)
            np.testing.assert_allclose(d[:, :, p], fd, atol=1e-7)


def test_mdot_minus_two_c_is_skew_symmetric(arm_fit: FuzzyDynamics) -> None:
    qs, vs = _states(4, 8, seed=3)
    h = 1e-6
    for q, v in zip(qs, vs):
        mdot = (arm_fit.mass_matrix(q + h * v) - arm_fit.mass_matrix(q - h * v)) / (2 * h)
        n = mdot - 2.0 * arm_fit.coriolis_matrix(q, v)
        scale = np.abs(mdot).max()
        np.testing.assert_allclose(n + n.T, 0.0, atol=1e-6 * scale)


def test_coriolis_is_the_christoffel_form_of_m_hat(arm_fit: FuzzyDynamics) -> None:
    # C_hat v = dM_hat/dt v - 1/2 d(v^T M_hat v)/dq, both sides by finite differences of M_hat.
    qs, vs = _states(4, 5, seed=4)
    h = 1e-6
    for q, v in zip(qs, vs):
        mdot = (arm_fit.mass_matrix(q + h * v) - arm_fit.mass_matrix(q - h * v)) / (2 * h)
        grad = np.zeros(4)
        for p in range(4):
            e = np.zeros(4)
            e[p] = h
            grad[p] = (v @ arm_fit.mass_matrix(q + e) @ v - v @ arm_fit.mass_matrix(q - e) @ v) / (
                2 * h
            )
        expected = mdot @ v - 0.5 * grad
        np.testing.assert_allclose(arm_fit.coriolis_matrix(q, v) @ v, expected, atol=1e-6)


def test_evaluate_equals_separate_calls(arm_fit: FuzzyDynamics) -> None:
    qs, vs = _states(4, 3, seed=5)
    for q, v in zip(qs, vs):
        terms = arm_fit.evaluate(q, v)
        assert isinstance(terms, DynamicsTerms)
        fresh = arm_fit.with_parameters(arm_fit.parameters)  # no shared cache
        np.testing.assert_array_equal(terms.mass, fresh.mass_matrix(q))
        np.testing.assert_array_equal(terms.coriolis, fresh.coriolis_matrix(q, v))
        np.testing.assert_array_equal(terms.gravity, fresh.gravity(q))


def test_rnea_is_the_inverse_dynamics_of_the_matrices(arm_fit: FuzzyDynamics) -> None:
    qs, vs = _states(4, 6, seed=8)
    rng = np.random.default_rng(8)
    far = np.array([50.0, -50.0, 0.3, 0.0])  # clipped inputs too
    for q, v in [*zip(qs, vs), (far, vs[0])]:
        a = rng.normal(0.0, 1.0, 4)
        expected = arm_fit.mass_matrix(q) @ a + arm_fit.coriolis_matrix(q, v) @ v
        expected += arm_fit.gravity(q)
        tau = arm_fit.rnea(q, v, a)
        np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
        # a fresh array, unaffected by later calls
        kept = tau.copy()
        arm_fit.rnea(qs[0], vs[0], a)
        np.testing.assert_array_equal(tau, kept)


def test_the_private_sparse_kernel_equals_scipys_public_product(arm_fit: FuzzyDynamics) -> None:
    """The evaluation calls scipy's private BSR kernel unchecked: it must be ``bias + S @ x``."""
    adapted = arm_fit.with_parameters(arm_fit.parameters)
    qs, vs = _states(4, 6, seed=11)
    for q, v in zip(qs, vs):
        adapted.adapt(q, 0.1 * v, 1e-2, gain_g=1.0, gain_m=0.1, a_ref=v)  # new parameters
    far = np.array([50.0, -50.0, 0.3, 0.0])
    for model in (arm_fit, adapted):
        tables = model._tables
        for q in [*qs, far]:
            features = tables.features(q)
            expected = tables.bias + tables.matrix @ features
            np.testing.assert_allclose(
                tables.evaluate(features), expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max()
            )


def test_inputs_outside_the_grid_are_clipped(arm_fit: FuzzyDynamics) -> None:
    far = np.full(4, 50.0)
    edge = np.array([g.centres[-1] for g in arm_fit.grids])
    np.testing.assert_allclose(arm_fit.mass_matrix(far), arm_fit.mass_matrix(edge), atol=1e-15)
    np.testing.assert_array_equal(arm_fit.coriolis_matrix(far, np.ones(4)), 0.0)


def test_tree_cross_branch_elements_are_structural_zeros() -> None:
    tree = PinocchioModel(pin.buildModelFromXML(TREE5))
    n = tree.nv  # torso, l1, l2, r1, r2
    fd = FuzzyDynamics.fit(tree, np.full(n, Q0 - HALF), np.full(n, Q0 + HALF), np.full(n, 2.0))
    modelled = {tuple(e) for e in fd.mass_elements.tolist()}
    for left in (1, 2):
        for right in (3, 4):
            assert (left, right) not in modelled
            assert fd.mass_inputs(left, right) == ()
    q, v = _states(n, 1, seed=6)
    m = fd.mass_matrix(q[0])
    assert m[1, 3] == 0.0 and m[2, 4] == 0.0 and m[4, 1] == 0.0
    report = fd.fit_report
    assert report is not None
    assert report.m_rel_err_median < 0.01 and report.g_rel_err_median < 0.02


def test_any_model_object_closed_form_two_link() -> None:
    model = TwoLinkPlanar()
    lo, hi = np.array([-1.0, -1.5]), np.array([1.0, 1.5])
    fd = FuzzyDynamics.fit(model, lo, hi, np.array([2.0, 2.0]), seed=3)
    # M depends on q2 only, and g_2 on both joints
    assert fd.mass_inputs(0, 0) == (1,)
    assert fd.mass_inputs(1, 1) == ()
    assert fd.gravity_inputs(1) == (0, 1)
    report = fd.fit_report
    assert report is not None
    assert report.m_rel_err_max < 0.01
    assert report.g_rel_err_max < 0.02
    assert report.c_rel_err_median < 0.05
    rng = np.random.default_rng(8)
    for _ in range(5):
        q = rng.uniform(lo, hi)
        m_true = model.mass_matrix(q)
        np.testing.assert_allclose(fd.mass_matrix(q), m_true, atol=0.01 * np.abs(m_true).max())


def test_fit_is_deterministic(arm: PinocchioModel) -> None:
    args = (arm, np.full(4, -0.5), np.full(4, 0.5), np.full(4, 1.0))
    a = FuzzyDynamics.fit(*args, n_samples=1900, seed=7, n_test=5)
    b = FuzzyDynamics.fit(*args, n_samples=1900, seed=7, n_test=5)
    np.testing.assert_array_equal(a.parameters, b.parameters)
    assert a.fit_report == b.fit_report


def _adaptation_objective(fd: FuzzyDynamics, q, v, s, v_ref, a_ref) -> float:
    terms = fd.evaluate(q, v)
    return float(s @ (terms.mass @ a_ref + terms.coriolis @ v_ref + terms.gravity))


def test_adapt_is_the_exact_gradient_law(arm_fit: FuzzyDynamics) -> None:
    """p <- p - dt gain Y^T s, Y p = M a_ref + C v_ref + g: checked by directional derivatives."""
    fd = arm_fit.with_parameters(arm_fit.parameters)
    rng = np.random.default_rng(9)
    q, v = _states(4, 1, seed=10)
    q, v = q[0], v[0]
    s, v_ref, a_ref = rng.normal(size=4), rng.normal(size=4), rng.normal(size=4)
    p0 = fd.parameters
    dt, gain = 1e-3, 2.0
    fd.adapt(q, s, dt, gain_g=gain, gain_m=gain, v=v, v_ref=v_ref, a_ref=a_ref)
    grad = -(fd.parameters - p0) / (dt * gain)  # = Y^T s
    f0 = _adaptation_objective(fd.with_parameters(p0), q, v, s, v_ref, a_ref)
    for _ in range(3):
        delta = rng.normal(size=p0.shape[0])
        f1 = _adaptation_objective(fd.with_parameters(p0 + delta), q, v, s, v_ref, a_ref)
        assert f1 - f0 == pytest.approx(grad @ delta, rel=1e-8, abs=1e-9)
    # gravity-only law: p_g' = -gain zeta_g(q)^T s, M parameters untouched
    fd.reset()
    np.testing.assert_array_equal(fd.parameters, p0)
    fd.adapt(q, s, dt, gain_g=gain)
    change = fd.parameters - p0
    assert np.all(change[: fd.n_mass_parameters] == 0.0)
    g_grad = -change / (dt * gain)
    delta = rng.normal(size=p0.shape[0])
    delta[: fd.n_mass_parameters] = 0.0
    g0 = float(s @ fd.with_parameters(p0).gravity(q))
    g1 = float(s @ fd.with_parameters(p0 + delta).gravity(q))
    assert g1 - g0 == pytest.approx(g_grad @ delta, rel=1e-8, abs=1e-9)


def test_per_joint_gravity_gains_are_the_law_joint_by_joint(arm_fit: FuzzyDynamics) -> None:
    """gain_g per joint: g_hat_j's parameters move by gain_g[j] times their scalar-gain step."""
    rng = np.random.default_rng(21)
    q, _ = _states(4, 1, seed=22)
    s = rng.normal(size=4)
    p0 = arm_fit.parameters
    unit = arm_fit.with_parameters(p0)
    unit.adapt(q[0], s, 1e-3, gain_g=1.0)
    step = unit.parameters - p0
    gains = np.array([0.0, 2.0, 0.5, 3.0])
    per_joint = arm_fit.with_parameters(p0)
    per_joint.adapt(q[0], s, 1e-3, gain_g=gains)
    # each g_hat_j's parameters see s_j alone: scaling s_j scales exactly their step
    scaled = arm_fit.with_parameters(p0)
    scaled.adapt(q[0], s * gains, 1e-3, gain_g=1.0)
    np.testing.assert_allclose(per_joint.parameters, scaled.parameters, rtol=0, atol=1e-15)
    # the joint with gain 0 keeps its gravity exactly, the others move
    g0, g1 = arm_fit.gravity(q[0]), per_joint.gravity(q[0])
    assert g1[0] == g0[0] and np.all(g1[1:] != g0[1:])
    assert np.any(step != 0.0)
    with pytest.raises(ConfigError, match="gain_g"):
        arm_fit.with_parameters(p0).adapt(q[0], s, 1e-3, gain_g=[1.0, -1.0, 1.0, 1.0])
    with pytest.raises(ConfigError, match="gain_g"):
        arm_fit.with_parameters(p0).adapt(q[0], s, 1e-3, gain_g=np.ones(3))


def test_block_parameter_copy_equals_the_entry_by_entry_copy(arm_fit: FuzzyDynamics) -> None:
    """The adaptation writes parameters by term blocks; the tables' own copy agrees."""
    fd = arm_fit.with_parameters(arm_fit.parameters)
    tables = fd._tables
    blocks = TermBlocks(tables)
    p = np.random.default_rng(23).normal(size=fd.n_parameters)
    tables.set_parameters(p)
    data, bias = tables.data.copy(), tables.bias.copy()
    tables.set_parameters(np.zeros_like(p))
    blocks.copy_parameters(p)
    np.testing.assert_array_equal(tables.data, data)
    np.testing.assert_array_equal(tables.bias, bias)


def test_adapt_projects_onto_the_balls(arm_fit: FuzzyDynamics) -> None:
    fd = arm_fit.with_parameters(arm_fit.parameters)
    p0 = fd.parameters
    q, v = _states(4, 1, seed=12)
    s = np.full(4, 50.0)
    nm = fd.n_mass_parameters
    fd.adapt(q[0], s, 1.0, gain_g=10.0, gain_m=10.0, a_ref=np.ones(4), radius_g=0.5, radius_m=0.01)
    dev = fd.parameters - p0
    assert np.linalg.norm(dev[:nm]) == pytest.approx(0.01, rel=1e-12)
    assert np.linalg.norm(dev[nm:]) == pytest.approx(0.5, rel=1e-12)
    # the adapted parameters are used in evaluation
    assert not np.allclose(fd.gravity(q[0]), arm_fit.gravity(q[0]))
    fd.reset()
    np.testing.assert_array_equal(fd.gravity(q[0]), arm_fit.gravity(q[0]))


def test_gravity_adaptation_converges_to_a_heavier_payload(arm_fit: FuzzyDynamics) -> None:
    """Drive g_hat towards g_true = 1.2 g_hat0 with s = g_hat - g_true at fixed states."""
    fd = arm_fit.with_parameters(arm_fit.parameters)
    qs, _ = _states(4, 20, seed=13)
    target = [1.2 * arm_fit.gravity(q) for q in qs]
    before = np.mean([np.linalg.norm(fd.gravity(q) - t) for q, t in zip(qs, target)])
    for _ in range(150):
        for q, t in zip(qs, target):
            fd.adapt(q, fd.gravity(q) - t, 0.05, gain_g=1.0)
    after = np.mean([np.linalg.norm(fd.gravity(q) - t) for q, t in zip(qs, target)])
    assert after < 0.2 * before


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"q_min": np.full(4, 1.0)}, "q_min"),
        ({"q_max": np.full(3, 1.0)}, "q_max"),
        ({"v_max": np.zeros(4)}, "v_max"),
        ({"q_min": [0.0, 0.0, np.nan, 0.0]}, "q_min"),
        ({"n_samples": 10}, "n_samples"),
        ({"n_memberships": 1}, "n_memberships"),
        ({"overlap": 1.5}, "overlap"),
        ({"ridge": 0.0}, "ridge"),
        ({"max_pairs": -1}, "max_pairs"),
        ({"grid_margin": -0.1}, "grid_margin"),
    ],
)
def test_bad_fit_arguments_raise_config_error(
    arm: PinocchioModel, kwargs: dict, field: str
) -> None:
    args = {"q_min": np.full(4, -0.5), "q_max": np.full(4, 0.5), "v_max": np.ones(4)}
    args.update(kwargs)
    with pytest.raises(ConfigError, match=field):
        FuzzyDynamics.fit(arm, **args)


def test_bad_model_and_state_raise_config_error(arm_fit: FuzzyDynamics) -> None:
    class NoGravity:
        nv = 2

        def mass_matrix(self, q):
            return np.eye(2)

        def coriolis_matrix(self, q, v):
            return np.zeros((2, 2))

    with pytest.raises(ConfigError, match="gravity"):
        FuzzyDynamics.fit(NoGravity(), np.zeros(2), np.ones(2), np.ones(2))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="q must have length 4"):
        arm_fit.mass_matrix(np.zeros(3))
    with pytest.raises(ConfigError, match="q must be finite"):
        arm_fit.gravity([0.0, np.nan, 0.0, 0.0])
    with pytest.raises(ConfigError, match="v must have length 4"):
        arm_fit.coriolis_matrix(np.zeros(4), np.zeros(5))
    with pytest.raises(ConfigError, match="dt"):
        arm_fit.adapt(np.zeros(4), np.zeros(4), 0.0, gain_g=1.0)
    with pytest.raises(ConfigError, match="gain_g"):
        arm_fit.adapt(np.zeros(4), np.zeros(4), 1e-3, gain_g=-1.0)
    with pytest.raises(ConfigError, match="a_ref"):
        arm_fit.adapt(np.zeros(4), np.zeros(4), 1e-3, gain_g=1.0, gain_m=1.0)
    with pytest.raises(ConfigError, match="parameters"):
        arm_fit.with_parameters(np.zeros(3))
