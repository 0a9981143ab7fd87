"""Adaptive fuzzy compensation (paper eq. 25-26 and the adaptive law of section 3).

One zero-order TSK system per joint on ``x_i = (e_i, e'_i)`` estimates the lumped uncertainty
theta_i (in joint acceleration units) that the nominal model misses:

    theta_hat_i = zeta(x_i)^T Theta_i,      Theta_i' = Gamma_i zeta(x_i) s_i

with ``Theta_i`` projected back onto the ball ``||Theta_i|| <= rho_i`` after each step (and an
optional sigma-modification leak ``- sigma Gamma_i Theta_i``), so the parameters stay bounded
under persistent disturbance; the paper's proof assumes none. Because the basis sums to one,
``|theta_hat_i| <= rho_i``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dualarm.fuzzy import FuzzyBank, GaussianGrid
from dualarm.fuzzy.bank import rowdot

__all__ = ["AdaptiveFuzzyCompensator"]


class AdaptiveFuzzyCompensator:
    """Per-joint adaptive fuzzy estimate of the uncertainty, in [rad/s^2].

    Args:
        nv: number of joints.
        e_range: the error grid spans [-e_range, e_range] [rad].
        de_range: the error-rate grid spans [-de_range, de_range] [rad/s].
        n_sets: memberships per input (n_sets^2 rules per joint).
        gamma: adaptation gain Gamma_i per joint [1/s^2 per rad... see module docstring].
        rho: projection radius per joint [rad/s^2].
        sigma: sigma-modification leak [1/(rad/s)^... dimensionless rate], 0 turns it off.
    """

    def __init__(
        self,
        nv: int,
        e_range: float,
        de_range: float,
        n_sets: int,
        gamma: NDArray[np.float64],
        rho: NDArray[np.float64],
        sigma: float = 0.0,
        bias: bool = False,
    ) -> None:
        grids = (
            GaussianGrid.uniform(-e_range, e_range, n_sets),
            GaussianGrid.uniform(-de_range, de_range, n_sets),
        )
        self.bank = FuzzyBank.shared(grids, nv)
        self._weights = self.bank.weights
        self.gamma = gamma
        self.rho = rho
        self.rho_squared = rho * rho
        self.sigma = float(sigma)
        self.theta = np.zeros((nv, self.bank.n_rules))
        self.use_bias = bool(bias)
        self.bias = np.zeros(nv)
        self._step_dt = np.nan  # the dt the per-step gains below were computed for
        self._step_gain = np.zeros(nv)
        self._step_leak = np.zeros((nv, 1))

    def set_gamma(self, gamma: NDArray[np.float64]) -> None:
        """A new adaptation gain Gamma_i per joint, shape (nv,), from the next :meth:`adapt` on.

        (A gain schedule: the parameters adapted so far are kept.)
        """
        self.gamma = gamma
        self._step_dt = np.nan  # the per-step gains are recomputed for the new gain

    def reset(self) -> None:
        """Parameters back to zero."""
        self.theta = np.zeros_like(self.theta)
        self.bias = np.zeros_like(self.bias)

    @property
    def input_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(lo, hi)``, each (nv, 2): where the inputs ``(e_i, e'_i)`` are clipped to."""
        return self.bank.input_bounds

    def estimate(
        self, x: NDArray[np.float64], clipped: bool = False
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(theta_hat, w, total)`` for inputs ``x`` of shape (nv, 2), rows ``(e_i, e'_i)``.

        Returns the estimate per joint [rad/s^2], shape (nv,), and the rule weights ``w``
        (nv, n_rules) with their sums ``total`` (nv,) for :meth:`adapt` (the bases are
        ``w / total[:, None]``).

        Args:
            x: the inputs [rad, rad/s].
            clipped: ``x`` is already within :attr:`input_bounds`.
        """
        w, total = self._weights(x, clipped)
        theta_hat = rowdot(w, self.theta)
        theta_hat /= total
        if self.use_bias:
            theta_hat += self.bias
        return theta_hat, w, total

    def adapt(
        self,
        w: NDArray[np.float64],
        total: NDArray[np.float64],
        s: NDArray[np.float64],
        dt: float,
        active: NDArray[np.bool_] | None = None,
    ) -> None:
        """One explicit-Euler step of ``Theta_i' = Gamma_i zeta_i s_i`` plus projection.

        Args:
            w: the rule weights from :meth:`estimate` at this step (consumed: overwritten).
            total: their sums from :meth:`estimate`.
            s: sliding variable per joint [rad/s].
            dt: step [s].
            active: joints allowed to adapt this step (None: all).
        """
        if dt != self._step_dt:
            self._step_dt = dt
            self._step_gain = dt * self.gamma
            self._step_leak = (dt * self.sigma * self.gamma)[:, None]
        gain = self._step_gain * s
        if active is not None:
            gain *= active
        if self.use_bias:
            bias = self.bias
            bias += gain
            np.clip(bias, -self.rho, self.rho, out=bias)
        gain /= total  # gain_i zeta_i = (gain_i / total_i) w_i
        theta = self.theta
        if self.sigma > 0.0:
            theta -= self._step_leak * theta
        theta += np.multiply(w, gain[:, None], out=w)
        norms2 = rowdot(theta, theta)
        over = norms2 > self.rho_squared
        if np.count_nonzero(over):
            theta[over] *= (self.rho[over] / np.sqrt(norms2[over]))[:, None]
