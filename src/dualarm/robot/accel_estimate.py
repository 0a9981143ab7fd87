"""Acceleration limits estimated from the torque limits and the mass matrix.

The rule (documented in ``docs/robots.md``). At the reference pose q_ref (the sidecar's
``ready`` pose, else q = 0), with M = M(q_ref) (armature included) and g = g(q_ref), the
estimate is the conservative, all-joints-at-once bound: for every joint i,

    sum_j |M_ij| a_max_j  <=  eta (tau_max_i - |g_i|),

so that all joints may accelerate at their limits at once, in the worst combination of signs,
while holding gravity, with a safety factor eta (default 0.5). Joints whose ``a_max`` is given
keep it and take their share of every row first. For the estimated joints E, with the headroom
``r_i = eta (tau_max_i - |g_i|) - sum_{j not in E} |M_ij| a_max_j``:

    a0_j    = r_j / M_jj                                   (joint j alone)
    lambda_j = min over rows i with M_ij != 0 of  r_i / sum_{k in E} |M_ik| a0_k
    a_max_j = lambda_j a0_j

Each row then holds: sum_{k in E} |M_ik| lambda_k a0_k <= r_i (every lambda_k in the row is at
most r_i / sum_k |M_ik| a0_k), and lambda_j <= 1, so no joint gets more than it could reach
alone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.errors import LimitsError

__all__ = ["DEFAULT_SAFETY_FACTOR", "estimate_a_max"]

DEFAULT_SAFETY_FACTOR = 0.5
"""eta: the share of the torque left after gravity that the estimate may spend."""


def estimate_a_max(
    mass_matrix: ArrayLike,
    gravity: ArrayLike,
    tau_max: ArrayLike,
    a_max_given: ArrayLike,
    names: Sequence[str],
    safety_factor: float = DEFAULT_SAFETY_FACTOR,
    where: str = "the sidecar FILE.limits.toml",
) -> NDArray[np.float64]:
    """The acceleration limits of the joints whose ``a_max_given`` is NaN (module rule).

    Args:
        mass_matrix: M(q_ref), shape (n, n) [kg m^2, kg].
        gravity: g(q_ref), shape (n,) [N m, N].
        tau_max: effort limits, shape (n,) [N m, N].
        a_max_given: acceleration limits, NaN where to estimate, shape (n,) [rad/s^2, m/s^2].
        names: joint names, for error messages.
        safety_factor: eta in (0, 1].
        where: where the user can give the limits instead, for error messages.

    Returns:
        a_max with every NaN replaced by its estimate [rad/s^2, m/s^2].

    Raises:
        LimitsError: eta out of range; a joint cannot hold gravity at the reference pose, or
            has no inertia (M_jj = 0) to estimate from; the given limits leave no headroom.

    """
    if not 0.0 < safety_factor <= 1.0:
        raise LimitsError(f"safety_factor must be in (0, 1], got {safety_factor!r}")
    m = np.abs(np.asarray(mass_matrix, dtype=float))
    g = np.abs(np.asarray(gravity, dtype=float))
    tau = np.asarray(tau_max, dtype=float)
    a = np.array(a_max_given, dtype=float)
    est = np.isnan(a)
    if not est.any():
        return a
    given = np.where(est, 0.0, a)
    headroom = safety_factor * (tau - g) - m @ given
    diag = np.diag(m)
    coupled = (m[:, est] > 0.0).any(axis=1)
    for i in np.flatnonzero(coupled | est):
        if headroom[i] <= 0.0:
            raise LimitsError(
                f"cannot estimate a_max: joint {names[int(i)]!r} has tau_max={tau[i]:.3g} but "
                f"needs |g|={g[i]:.3g} to hold the reference pose"
                + (f" and {(m @ given)[i]:.3g} for the given a_max" if (m @ given)[i] else "")
                + f"; give a_max (or a larger tau_max) for it in {where}, or a [poses] ready "
                "pose there that it can hold"
            )
    for j in np.flatnonzero(est):
        if diag[j] <= 0.0:
            raise LimitsError(
                f"cannot estimate a_max: joint {names[int(j)]!r} moves no inertia (M_jj = 0); give "
                f"its a_max in {where} or add the links' inertias"
            )
    a0 = np.zeros_like(a)
    a0[est] = headroom[est] / diag[est]
    demand = m @ a0
    scale = np.ones_like(a)
    for j in np.flatnonzero(est):
        rows = np.flatnonzero(m[:, j] > 0.0)
        scale[j] = min(1.0, float(np.min(headroom[rows] / demand[rows])))
    a[est] = scale[est] * a0[est]
    return a
