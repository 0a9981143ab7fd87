"""The gradient adaptation law of :meth:`FuzzyDynamics.adapt <dualarm.fuzzy.FuzzyDynamics.adapt>`.

A Slotine-Li style gradient law on the parameters, driven by the sliding variable
``s = e' + Lambda e`` (``e = q - q_d``), with ``v_ref = q_d' - Lambda e`` and
``a_ref = q_d'' - Lambda e'``. The model is linear in its parameters ``p``:

    Y(q, v, v_ref, a_ref) p = M_hat(q) a_ref + C_hat(q, v) v_ref + g_hat(q),

and one explicit Euler step of ``p' = -Gamma Y^T s`` is taken, with ``Gamma = gain_m I`` on the
parameters of ``M_hat`` (hence also of ``C_hat``) and ``gain_g I`` on those of ``g_hat``,
followed by a projection of each group onto a ball of radius ``radius_m`` / ``radius_g``
around the offline fit, so the parameters stay bounded under persistent disturbance: the
Slotine-Li law for ``tau = Y p - K s``.

The functions here give ``Y^T s`` (the gradient of ``s^T Y p``) from the features at ``q``
(:mod:`dualarm.fuzzy.tables`): ``g_hat`` alone by :func:`gravity_gradient`, every parameter by
:func:`model_gradient`, which weights the rows of the evaluation vector (``M_hat`` elements,
``g_hat`` entries, the derivatives ``dM_hat_e/dq_p`` behind ``C_hat``) and reads the gradient
from the term blocks (:mod:`dualarm.fuzzy.term_blocks`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError
from dualarm.fuzzy.tables import EvaluationTables
from dualarm.fuzzy.term_blocks import TermBlocks

__all__ = [
    "check_adaptation",
    "coriolis_weights",
    "gravity_gradient",
    "mass_weights",
    "model_gradient",
]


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


def mass_weights(
    tables: EvaluationTables, sa: NDArray[np.float64], ar: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The weights of the ``M_hat`` elements in ``s^T M_hat a_ref``, shape (E,)."""
    j, k = tables.elements[:, 0], tables.elements[:, 1]
    # s^T M_hat a_ref: element (j, k) enters as s_j a_k + s_k a_j (once if j == k).
    w: NDArray[np.float64] = sa[j] * ar[k] + np.where(j != k, sa[k] * ar[j], 0.0)
    return w


def coriolis_weights(
    tables: EvaluationTables,
    sa: NDArray[np.float64],
    va: NDArray[np.float64],
    vr: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The weights of the ``dM_hat_e/dq_p`` in ``s^T C_hat(q, v) v_ref``, (E n,): row e n + p."""
    j, k = tables.elements[:, 0], tables.elements[:, 1]
    # s^T C_hat v_ref = sum_{p,a,b} coef[p, a, b] dM_ab/dq_p, with
    # coef = 1/2 (s_a v_p vr_b + s_a v_b vr_p - s_p v_b vr_a); element (j, k) gets
    # coef[p, j, k] + coef[p, k, j] (M_jk and M_kj share parameters; once if j == k).
    half = np.where(j != k, 0.5, 0.25)
    wd = np.multiply.outer(half * (sa[j] * vr[k] + sa[k] * vr[j]), va)
    wd += np.multiply.outer(half * (sa[j] * va[k] + sa[k] * va[j]), vr)
    wd -= np.multiply.outer(half * (va[k] * vr[j] + va[j] * vr[k]), sa)
    out: NDArray[np.float64] = wd.ravel()
    return out


def model_gradient(  # noqa: PLR0913 - the regressor's inputs, each optional
    blocks: TermBlocks,
    o: NDArray[np.float64],
    sa: NDArray[np.float64],
    sa_g: NDArray[np.float64] | None,
    ar: NDArray[np.float64] | None,
    velocities: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
) -> NDArray[np.float64]:
    """``Y^T s`` in every parameter, one pass over the term blocks.

    The gradient of ``s^T (M_hat a_ref + C_hat(q, v) v_ref) + s_g^T g_hat``: the rows of the
    evaluation vector weighted (``M_hat`` elements, ``g_hat`` entries, the ``dM_hat_e/dq_p``
    behind ``C_hat``), then :meth:`TermBlocks.gradient`.

    Args:
        blocks: the model's term blocks.
        o: the features at q.
        sa: the sliding variable of the ``M_hat`` terms.
        sa_g: that of the ``g_hat`` terms (per-joint gains folded in); None: no g part.
        ar: ``a_ref``; None: no ``M_hat a_ref`` part.
        velocities: ``(v, v_ref)``; None: no ``C_hat v_ref`` part.
    """
    tables = blocks.tables
    n_el, n = tables.n_elements, sa.shape[0]
    lam = np.zeros(blocks.n_weights)
    if ar is not None:
        lam[:n_el] = mass_weights(tables, sa, ar)
    if sa_g is not None:
        lam[n_el : n_el + n] = sa_g
    if velocities is not None:
        lam[n_el + n : -1] = coriolis_weights(tables, sa, *velocities)
    return blocks.gradient(o, lam)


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
