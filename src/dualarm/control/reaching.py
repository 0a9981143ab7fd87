"""The super-twisting reaching law (Levant's second-order sliding mode) and its gain conditions.

Per joint, on the sliding variable s [rad/s] of
:class:`~dualarm.control.sliding_mode.SlidingSurface`:

    u = -k1 |s|^(1/2) sign(s) + w,    w' = -k2 sign(s)

in place of the first-order laws' ``-K sw(s / Phi)`` (``a_cmd = a_d - Lambda e' + u``).
``k1`` [(rad/s)^(1/2)/s] and ``k2`` [rad/s^3] are the parameters ``st_k1`` and ``st_k2``;
``w`` [rad/s^2] is the controller's integrator state (zero after construction and reset). The
control is continuous (not the discontinuous first-order ``sign``), yet it rejects a
disturbance exactly: on an exact model with a disturbance ``delta(t)`` in joint-acceleration
units, ``s' = -k1 |s|^(1/2) sign(s) + z`` and ``z' = -k2 sign(s) + delta'`` for
``z = w + delta``, so s and s' reach zero in finite time when ``|delta'| <= L`` and the gains
meet the condition below. Sampled at period dt (explicit Euler on w, the control held over
the period), s settles to ``O(dt^2)`` and s' to ``O(dt)`` (Levant 1993, 2003).

**Gain condition and reaching time** (:func:`tolerated_disturbance_rate`,
:func:`reaching_time_bound`). With ``zeta = (|s|^(1/2) sign(s), z)``, Moreno and Osorio's
quadratic strict Lyapunov function (J. A. Moreno, M. Osorio, "Strict Lyapunov functions for
the super-twisting algorithm", IEEE Trans. Automatic Control 57(4), 2012, 1035-1040)

    V = zeta^T P zeta,   P = 1/2 [[4 k2 + k1^2, -k1], [-k1, 2]]

has, along the unperturbed law, ``V' = -zeta^T Q zeta / |zeta_1|`` with
``Q = k1/2 [[2 k2 + k1^2, -k1], [-k1, 1]]``. The perturbation ``rho = delta'`` adds
``rho dV/dz = rho (2 zeta_2 - k1 zeta_1)``, which for ``|rho| <= L`` is
``zeta^T (r L N) zeta / |zeta_1|`` with ``N = [[-k1, 1], [1, 0]]`` and some ``|r| <= 1``
(derived here, for a perturbation in the integral channel only). ``Q - r L N`` is affine in r,
so it is positive definite for every ``|r| <= 1`` iff it is at ``r = +-1``; its determinants
``k1^2 (k2 -+ L) / 2 - L^2`` give the sufficient condition used here:

    k2 > L   and   k1^2 (k2 - L) > 2 L^2,

that is ``L < L_max = (sqrt(k1^4 + 8 k1^2 k2) - k1^2) / 4``. Then, with ``mu`` the least
generalised eigenvalue of ``(Q - r L N, P)`` over ``r = +-1`` (it is concave in r) and
``c = 2 k2 + k1^2 / 4`` the Schur complement of P's second entry (``V >= c zeta_1^2``),
``V' <= -mu V / |zeta_1| <= -mu c^(1/2) V^(1/2)``, so s = 0 and z = 0 (hence s' = 0) are
reached within

    T <= 2 V(0)^(1/2) / (mu c^(1/2)).

(Moreno and Osorio's own last steps, ``zeta^T Q zeta >= lambda_min(Q) V / lambda_max(P)`` and
``zeta_1^2 <= V / lambda_min(P)``, give the same form with a bound several times larger.)

**Defaults.** Without ``st_k1``, ``st_k2`` the gains follow from the first-order law's K
[rad/s^2] and boundary layer Phi [rad/s]: ``k1 = K / Phi^(1/2)`` (the same authority as
``K sat(s / Phi)`` at the layer's edge) and ``k2 = K^2 / Phi`` (``= k1^2``), which tolerate
``L_max = k2 / 2`` (160 rad/s^3 for the shipped K = 4, Phi = 0.05).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from dualarm.errors import ConfigError

__all__ = [
    "SuperTwisting",
    "default_super_twisting_gains",
    "lyapunov_matrices",
    "reaching_time_bound",
    "tolerated_disturbance_rate",
]


def default_super_twisting_gains(
    k: NDArray[np.float64], boundary_layer: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(k1, k2) = (K / Phi^(1/2), K^2 / Phi)`` from the first-order law's gains.

    Args:
        k: switching gain K [rad/s^2] per joint.
        boundary_layer: boundary-layer half-width Phi [rad/s] per joint, > 0.

    Returns:
        k1 [(rad/s)^(1/2)/s] and k2 [rad/s^3] per joint.
    """
    return k / np.sqrt(boundary_layer), k**2 / boundary_layer


def tolerated_disturbance_rate(k1: ArrayLike, k2: ArrayLike) -> NDArray[np.float64]:
    """``L_max`` [rad/s^3]: the gains meet the condition for every ``|delta'| <= L < L_max``.

    ``L_max = (sqrt(k1^4 + 8 k1^2 k2) - k1^2) / 4``, the positive root of
    ``k1^2 (k2 - L) = 2 L^2`` (it is below k2, so ``k2 > L`` holds too).

    Args:
        k1: gain on ``|s|^(1/2)`` [(rad/s)^(1/2)/s], >= 0.
        k2: integral gain [rad/s^3], >= 0.
    """
    a = np.asarray(k1, dtype=float) ** 2
    b = np.asarray(k2, dtype=float)
    return np.asarray((np.sqrt(a * a + 8.0 * a * b) - a) / 4.0)


def lyapunov_matrices(
    k1: float, k2: float, rate_bound: float = 0.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Moreno and Osorio's ``P`` and the worst-case ``Q`` pair of the module docstring.

    Args:
        k1: gain on ``|s|^(1/2)`` [(rad/s)^(1/2)/s].
        k2: integral gain [rad/s^3].
        rate_bound: L [rad/s^3], the bound on ``|delta'|``.

    Returns:
        ``P`` (2, 2) and ``Q_pm`` (2, 2, 2): ``Q - L N`` and ``Q + L N``.
    """
    p = 0.5 * np.array([[4.0 * k2 + k1**2, -k1], [-k1, 2.0]])
    q = 0.5 * k1 * np.array([[2.0 * k2 + k1**2, -k1], [-k1, 1.0]])
    n = np.array([[-k1, 1.0], [1.0, 0.0]])
    return p, np.stack((q - rate_bound * n, q + rate_bound * n))


def reaching_time_bound(k1: float, k2: float, rate_bound: float, s0: float, z0: float) -> float:
    """The time [s] within which s and ``z = w + delta`` reach zero (module docstring).

    Args:
        k1: gain on ``|s|^(1/2)`` [(rad/s)^(1/2)/s], > 0.
        k2: integral gain [rad/s^3], > 0.
        rate_bound: L [rad/s^3], the bound on ``|delta'|``, >= 0.
        s0: the sliding variable at the start [rad/s].
        z0: ``w + delta`` at the start [rad/s^2] (``delta(0)`` when w starts at 0).

    Raises:
        ConfigError: the gains do not meet the condition for ``rate_bound`` (the message gives
            the largest rate they tolerate).
    """
    if not (k1 > 0 and k2 > 0 and rate_bound >= 0):
        raise ConfigError(
            f"reaching_time_bound needs k1 > 0, k2 > 0 and rate_bound >= 0; got k1={k1!r}, "
            f"k2={k2!r}, rate_bound={rate_bound!r}"
        )
    p, q_pm = lyapunov_matrices(k1, k2, rate_bound)
    mu = float(min(scipy.linalg.eigh(q, p, eigvals_only=True).min() for q in q_pm))
    if mu <= 0.0:
        raise ConfigError(
            f"super-twisting gains k1={k1:g}, k2={k2:g} do not meet k2 > L and "
            f"k1^2 (k2 - L) > 2 L^2 for L = rate_bound = {rate_bound:g} rad/s^3; they "
            f"tolerate L < {float(tolerated_disturbance_rate(k1, k2)):g}"
        )
    zeta = np.array([math.copysign(math.sqrt(abs(s0)), s0), z0])
    v0 = float(zeta @ p @ zeta)
    schur = 2.0 * k2 + 0.25 * k1**2  # p11 - p12^2 / p22
    return 2.0 * math.sqrt(v0) / (mu * math.sqrt(schur))


class SuperTwisting:
    """``k1 |s|^(1/2) sign(s) - w``: the super-twisting law in the place of ``K sw(s / Phi)``.

    The first-order laws subtract ``K sw(s / Phi)`` from the reference acceleration; this
    object returns the term subtracted instead, ``-u = k1 |s|^(1/2) sign(s) - w`` [rad/s^2],
    for ``s`` of shape (nv,) or rows (r, nv) (w is shared by the rows). :meth:`integrate`
    advances ``w' = -k2 sign(s)`` by one control period, held on the joints the caller says
    are limited (anti-windup).

    Args:
        k1: gain on ``|s|^(1/2)`` [(rad/s)^(1/2)/s] per joint, >= 0.
        k2: integral gain [rad/s^3] per joint, >= 0.
        control_dt_s: control period [s], > 0.
    """

    def __init__(
        self, k1: NDArray[np.float64], k2: NDArray[np.float64], control_dt_s: float
    ) -> None:
        self.k1 = np.array(k1, dtype=float)
        self.k2 = np.array(k2, dtype=float)
        self._k2_dt = self.k2 * float(control_dt_s)
        self.w = np.zeros(self.k1.shape)

    def __call__(self, s: NDArray[np.float64]) -> NDArray[np.float64]:
        """``k1 |s|^(1/2) sign(s) - w`` [rad/s^2] for the sliding variable(s) s [rad/s]."""
        return self.k1 * np.sqrt(np.abs(s)) * np.sign(s) - self.w

    def integrate(self, s: NDArray[np.float64], hold: NDArray[np.bool_]) -> None:
        """``w <- w - k2 dt sign(s)`` on every joint but those in ``hold``.

        Args:
            s: this period's sliding variable [rad/s], shape (nv,).
            hold: joints whose integrator holds this period (the governor limited their
                acceleration or their torque saturated: integrating there would wind up).
        """
        step = self._k2_dt * np.sign(s)
        if np.count_nonzero(hold):
            step[hold] = 0.0
        self.w -= step

    def reset(self) -> None:
        """Zero the integrator state."""
        self.w = np.zeros(self.k1.shape)
