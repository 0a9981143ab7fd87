"""The gradient adaptation law of :meth:`FuzzyDynamics.adapt <dualarm.fuzzy.FuzzyDynamics.adapt>`.

A Slotine-Li style gradient law on the parameters, driven by the sliding variable
``s = e' + Lambda e`` (``e = q - q_d``), with ``v_ref = q_d' - Lambda e`` and
``a_ref = q_d'' - Lambda e'``. The model is linear in its parameters ``p``:

    Y(q, v, v_ref, a_ref) p = M_hat(q) a_ref + C_hat(q, v) v_ref + g_hat(q),

and one explicit Euler step of ``p' = -Gamma Y^T s`` is taken, with ``Gamma = gain_m I`` on the
parameters of ``M_hat`` (hence also of ``C_hat``) and ``gain_g I`` on those of ``g_hat``,
followed by a projection of each group onto a ball of radius ``radius_m`` / ``radius_g``
around the offline fit, so the parameters stay bounded under persistent disturbance: the
Slotine-Li law for ``tau = Y p - K s``. An adaptation step costs about 0.1 ms for ``g_hat``
alone and 0.3 ms with ``M_hat``.

The functions here give the parts of ``Y^T s`` (the gradient of ``s^T Y p``) from the features
at ``q`` (:mod:`dualarm.fuzzy.tables`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError
from dualarm.fuzzy.tables import EvaluationTables

__all__ = ["check_adaptation", "coriolis_gradient", "gravity_gradient", "mass_gradient"]


def gravity_gradient(
    tables: EvaluationTables, o: NDArray[np.float64], sa: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``zeta_g(q)^T s``: the gradient of ``s^T g_hat`` in the gravity parameters."""
    t = tables
    vt, n_el, n_m = t.values, tables.n_elements, t.n_mass_parameters
    sl = slice(t.n_mass_values, None)  # the gravity entries of the value table
    grad_g = np.bincount(
        vt.params[sl] - n_m,
        sa[vt.rows[sl] - n_el] * o[vt.cols[sl]],
        minlength=tables.n_parameters - n_m,
    ).astype(float)
    grad_g[t.bias_index[n_el:] - n_m] += sa
    return grad_g


def mass_gradient(
    tables: EvaluationTables,
    o: NDArray[np.float64],
    sa: NDArray[np.float64],
    ar: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The gradient of ``s^T M_hat a_ref`` in the parameters of ``M_hat``."""
    t = tables
    vt, n_el = t.values, tables.n_elements
    j, k = tables.elements[:, 0], tables.elements[:, 1]
    # s^T M_hat a_ref: element (j, k) enters as s_j a_k + s_k a_j (once if j == k).
    w = sa[j] * ar[k] + np.where(j != k, sa[k] * ar[j], 0.0)
    sl = slice(None, t.n_mass_values)
    grad = np.asarray(
        np.bincount(vt.params[sl], w[vt.rows[sl]] * o[vt.cols[sl]], minlength=t.n_mass_parameters),
        dtype=np.float64,
    )
    grad[t.bias_index[:n_el]] += w
    return grad


def coriolis_gradient(
    tables: EvaluationTables,
    o: NDArray[np.float64],
    sa: NDArray[np.float64],
    va: NDArray[np.float64],
    vr: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The gradient of ``s^T C_hat(q, v) v_ref`` in the parameters of ``M_hat``."""
    j, k = tables.elements[:, 0], tables.elements[:, 1]
    # s^T C_hat v_ref = sum_{p,a,b} coef[p, a, b] dM_ab/dq_p, with
    # coef = 1/2 (s_a v_p vr_b + s_a v_b vr_p - s_p v_b vr_a); element (j, k) gets
    # coef[p, j, k] + coef[p, k, j] (M_jk and M_kj share parameters; once if j == k).
    half = np.where(j != k, 0.5, 0.25)
    wd = np.multiply.outer(half * (sa[j] * vr[k] + sa[k] * vr[j]), va)
    wd += np.multiply.outer(half * (sa[j] * va[k] + sa[k] * va[j]), vr)
    wd -= np.multiply.outer(half * (va[k] * vr[j] + va[j] * vr[k]), sa)
    wd = wd.ravel()  # (n_el * n,): row e*n + p
    dtab = tables.derivs
    grad = np.bincount(
        dtab.params, wd[dtab.rows] * o[dtab.cols], minlength=tables.n_mass_parameters
    )
    return np.asarray(grad, dtype=np.float64)


def check_adaptation(
    dt: float, gain_g: float, gain_m: float, radius_g: float, radius_m: float
) -> None:
    """ConfigError unless dt, the radii are > 0 and the gains finite and >= 0."""
    for name, val in (("dt", dt), ("radius_g", radius_g), ("radius_m", radius_m)):
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not val > 0.0:
            raise ConfigError(f"{name} must be > 0, got {val!r}")
    for name, val in (("gain_g", gain_g), ("gain_m", gain_m)):
        if (
            isinstance(val, bool)
            or not isinstance(val, (int, float))
            or not (math.isfinite(val) and val >= 0.0)
        ):
            raise ConfigError(f"{name} must be finite and >= 0, got {val!r}")
