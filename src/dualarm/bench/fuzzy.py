"""Fuzzy benchmark: the per-joint compensation bank and FuzzyDynamics against Pinocchio.

Two baselines are measured in the same run: one Pinocchio ``rnea`` call on the same model,
and one bare numpy ufunc call on a (15, 2) array (the floor of any numpy-based step).

Cases:

* ``FuzzyBank`` for 15 joints, each a 2-input 5x5 = 25-rule system on ``(e_i, e'_i)``: the
  basis alone and basis + output (what the adaptive compensator calls every step).
* ``FuzzyDynamics`` ``M_hat``, ``C_hat``, ``g_hat`` at a new state every call, on a 4-joint
  spatial test arm (nv = 4, the arm of ``tests/test_fuzzy_dynamics.py``) and on the SDA10
  (nv = 15), fitted over a +-0.8 / +-0.5 rad box; the SDA10's fit report and fit time too.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from dualarm.bench.timing import check_count, cycling, time_us
from dualarm.dynamics import Dynamics
from dualarm.fuzzy import FuzzyBank, FuzzyDynamics, GaussianGrid
from dualarm.robot import load_robot

__all__ = ["PinocchioModel", "bench_fuzzy"]


# The 4-joint spatial test arm of tests/test_fuzzy_dynamics.py.
_ARM4_LINKS = [
    ("base", 2.0, (0, 0, 0.05), (0.01, 0.01, 0.01)),
    ("l1", 3.0, (0, 0, 0.15), (0.03, 0.03, 0.01)),
    ("l2", 2.5, (0.2, 0, 0.02), (0.01, 0.04, 0.04)),
    ("l3", 1.5, (0.15, 0.03, 0), (0.005, 0.02, 0.02)),
    ("l4", 1.0, (0.1, 0, 0.03), (0.004, 0.01, 0.01)),
]
_ARM4_JOINTS = [
    ((0, 0, 0.1), (0, 0, 1)),
    ((0, 0, 0.3), (0, 1, 0)),
    ((0.4, 0, 0), (1, 0, 0)),
    ((0.3, 0, 0), (0, 1, 0)),
]


def _arm4_urdf() -> str:
    parts = ['<robot name="arm4">']
    for name, mass, com, inertia in _ARM4_LINKS:
        parts.append(
            f'<link name="{name}"><inertial><origin xyz="{com[0]} {com[1]} {com[2]}"/>'
            f'<mass value="{mass}"/><inertia ixx="{inertia[0]}" iyy="{inertia[1]}" '
            f'izz="{inertia[2]}" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        )
    for i, (xyz, axis) in enumerate(_ARM4_JOINTS):
        parent, child = _ARM4_LINKS[i][0], _ARM4_LINKS[i + 1][0]
        parts.append(
            f'<joint name="j{i + 1}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="0 0 0"/>'
            f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
            f'<limit lower="-2.8" upper="2.8" effort="100" velocity="3.0"/></joint>'
        )
    parts.append("</robot>")
    return "".join(parts)


class PinocchioModel:
    """The nominal-model interface of FuzzyDynamics.fit, on a bare Pinocchio model.

    For models that are not a :class:`~dualarm.robot.RobotModel` (the test arms); a robot's
    own is :class:`dualarm.Dynamics`.
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.data = model.createData()
        self.nv = int(model.nv)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q)`` [kg m^2], symmetric (Pinocchio's crba fills the upper triangle)."""
        m = pin.crba(self.model, self.data, np.asarray(q, dtype=float))
        return np.triu(m) + np.triu(m, 1).T

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The Christoffel ``C(q, v)`` [kg m^2/s]."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``g(q)`` [N m]."""
        q = np.asarray(q, dtype=float)
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()


def _dynamics_cases(
    label: str,
    fuzzy: FuzzyDynamics,
    model: pin.Model,
    lo: np.ndarray,
    hi: np.ndarray,
    v_max: np.ndarray,
    n_repeats: int,
    rng: np.random.Generator,
) -> dict[str, dict[str, float]]:
    """Fuzzy M + C + g per new state, one Pinocchio rnea, and their ratio."""
    n = fuzzy.nv
    qs = rng.uniform(lo, hi, (256, n))
    vs = rng.uniform(-v_max, v_max, (256, n))
    acc = rng.normal(size=(256, n))
    nxt = cycling(len(qs))

    def mcg() -> object:
        i = nxt()
        q, v = qs[i], vs[i]
        return fuzzy.mass_matrix(q), fuzzy.coriolis_matrix(q, v), fuzzy.gravity(q)

    def evaluate() -> object:
        i = nxt()
        return fuzzy.evaluate(qs[i], vs[i])

    def mass_only() -> object:
        return fuzzy.mass_matrix(qs[nxt()])

    data = model.createData()

    def rnea() -> object:
        i = nxt()
        return pin.rnea(model, data, qs[i], vs[i], acc[i])

    nominal = PinocchioModel(model)

    def nominal_mcg() -> object:
        i = nxt()
        q, v = qs[i], vs[i]
        return nominal.mass_matrix(q), nominal.coriolis_matrix(q, v), nominal.gravity(q)

    adapted = fuzzy.with_parameters(fuzzy.parameters)

    def adapt_g() -> None:
        i = nxt()
        adapted.adapt(qs[i], vs[i] * 0.01, 1e-3, gain_g=0.1, radius_g=1.0)

    def adapt_all() -> None:
        i = nxt()
        adapted.adapt(
            qs[i],
            vs[i] * 0.01,
            1e-3,
            gain_g=0.1,
            gain_m=0.01,
            v=vs[i],
            v_ref=vs[i],
            a_ref=acc[i],
            radius_g=1.0,
            radius_m=0.1,
        )

    out: dict[str, dict[str, float]] = {}
    out[f"{label}: fuzzy M + C + g (3 calls, new state)"] = time_us(mcg, n_repeats)
    out[f"{label}: fuzzy evaluate(q, v) -> M, C, g"] = time_us(evaluate, n_repeats)
    out[f"{label}: fuzzy mass_matrix alone"] = time_us(mass_only, n_repeats)
    out[f"{label}: fuzzy adapt, gravity only"] = time_us(adapt_g, n_repeats)
    out[f"{label}: fuzzy adapt, M (with C) and g"] = time_us(adapt_all, max(20, n_repeats // 4))
    out[f"{label}: pinocchio crba + coriolis + gravity"] = time_us(nominal_mcg, n_repeats)
    out[f"{label}: pinocchio rnea (one call)"] = time_us(rnea, n_repeats)
    ratio = (
        out[f"{label}: fuzzy M + C + g (3 calls, new state)"]["median_us"]
        / out[f"{label}: pinocchio rnea (one call)"]["median_us"]
    )
    out[f"{label}: ratio fuzzy M+C+g / rnea (median)"] = {"ratio": ratio}
    return out


def bench_fuzzy(n_repeats: int = 5000, seed: int = 0) -> dict[str, Any]:
    """Time the bank and FuzzyDynamics (see the module docstring).

    Args:
        n_repeats: timed calls per case (after a warm-up of up to 50).
        seed: seeds the states and the fits.

    Returns:
        ``{case: {"median_us", "p99_us"}}``, ``{ratio case: {"ratio"}}`` and the SDA10's
        ``{"fit_seconds", <fit report>}``.
    """
    n_repeats = check_count("n_repeats", n_repeats)
    rng = np.random.default_rng(seed)
    results: dict[str, Any] = {}

    # The compensation bank: 15 joints x (e_i, e'_i), 5 x 5 = 25 rules each.
    grids = (GaussianGrid.uniform(-0.1, 0.1, 5), GaussianGrid.uniform(-0.5, 0.5, 5))
    bank = FuzzyBank.shared(grids, 15)
    xs = rng.normal(size=(256, 15, 2)) * np.array([0.05, 0.25])
    theta = rng.normal(size=(15, bank.n_rules))
    nxt = cycling(len(xs))
    results["bank 15 x 25 rules: basis"] = time_us(lambda: bank.basis(xs[nxt()]), n_repeats)
    results["bank 15 x 25 rules: basis + output"] = time_us(
        lambda: bank.basis_and_output(xs[nxt()], theta), n_repeats
    )
    small = xs[0]
    results["baseline: one numpy ufunc on (15, 2)"] = time_us(
        lambda: np.add(small, small), n_repeats
    )
    results["ratio bank basis+output / numpy ufunc (median)"] = {
        "ratio": results["bank 15 x 25 rules: basis + output"]["median_us"]
        / results["baseline: one numpy ufunc on (15, 2)"]["median_us"]
    }

    # FuzzyDynamics on the 4-joint test arm.
    arm = pin.buildModelFromXML(_arm4_urdf())
    lo4, hi4, vmax4 = np.full(4, 0.3 - 0.8), np.full(4, 0.3 + 0.8), np.full(4, 2.0)
    fuzzy4 = FuzzyDynamics.fit(PinocchioModel(arm), lo4, hi4, vmax4, seed=seed)
    results.update(_dynamics_cases("arm4 (nv=4)", fuzzy4, arm, lo4, hi4, vmax4, n_repeats, rng))

    # FuzzyDynamics on the project's SDA10 (15 joints), over a +-0.5 rad box around mid-range.
    robot = load_robot("sda10")
    dyn = Dynamics(robot)
    lim = robot.limits
    mid = 0.5 * (lim.q_min + lim.q_max)
    lo, hi = np.maximum(mid - 0.5, lim.q_min), np.minimum(mid + 0.5, lim.q_max)
    t0 = time.perf_counter()
    fuzzy = FuzzyDynamics.fit(dyn, lo, hi, lim.v_max, seed=seed)
    fit_s = time.perf_counter() - t0
    results.update(
        _dynamics_cases(f"sda10 (nv={dyn.nv})", fuzzy, dyn.model, lo, hi, lim.v_max, n_repeats, rng)
    )
    report = fuzzy.fit_report.as_dict() if fuzzy.fit_report is not None else {}
    results["sda10 fit (box +-0.5 rad, defaults)"] = {"fit_seconds": fit_s, **report}
    return results
