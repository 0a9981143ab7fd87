"""The cubic a robot controller rebuilds between two goal points, and its analytic checks.

MotoROS2 ignores a point's accelerations and, like a ros2_control JointTrajectoryController
given positions and velocities only, joins consecutive points ``(p0, v0) -> (p1, v1)`` over
``T = t1 - t0`` with the cubic Hermite segment

    p(tau) = p0 + v0 tau + c2 tau^2 + c3 tau^3,   tau in [0, T]
    c2 = (3 (p1 - p0) / T - 2 v0 - v1) / T
    c3 = (2 (p0 - p1) / T + v0 + v1) / T^2

Its acceleration ``a(tau) = 2 c2 + 6 c3 tau`` is linear in time, so its peak magnitude is at
an end: ``max(|a(0)|, |a(T)|)``, exact. Its velocity is a parabola, largest in magnitude at
an end or at the vertex ``tau* = -c2 / (3 c3)``; its position is extreme at an end or where
the velocity is zero (the roots of the parabola). Every check here is closed form.

All functions take the points as arrays ``t_s (N,)``, ``q, v (N, nv)`` and work per segment
(``N - 1`` of them) and joint.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "CubicSegments",
    "cubic_segments",
    "cubic_velocity_extrema",
    "cubic_position_extrema",
]

Array = NDArray[np.float64]


class CubicSegments(NamedTuple):
    """The cubic Hermite segments between consecutive points.

    Attributes:
        t0: start time of each segment [s], shape (N-1,).
        duration: its length T [s], shape (N-1,), > 0.
        p0, v0: position [rad] and velocity [rad/s] at its start, shape (N-1, nv).
        c2: quadratic coefficient [rad/s^2], shape (N-1, nv).
        c3: cubic coefficient [rad/s^3], shape (N-1, nv).
    """

    t0: Array
    duration: Array
    p0: Array
    v0: Array
    c2: Array
    c3: Array

    @property
    def accel_start(self) -> Array:
        """Acceleration at each segment's start [rad/s^2], shape (N-1, nv)."""
        return 2.0 * self.c2

    @property
    def accel_end(self) -> Array:
        """Acceleration at each segment's end [rad/s^2], shape (N-1, nv)."""
        return 2.0 * self.c2 + 6.0 * self.c3 * self.duration[:, None]

    def peak_accel(self) -> Array:
        """Peak |acceleration| of each segment and joint [rad/s^2], exact, shape (N-1, nv)."""
        return np.maximum(np.abs(self.accel_start), np.abs(self.accel_end))

    def evaluate(self, segment: int, t_s: Array) -> tuple[Array, Array, Array]:
        """Position, velocity, acceleration of one segment at times ``t_s`` [s], (len, nv)."""
        tau = (np.asarray(t_s, dtype=float) - self.t0[segment])[:, None]
        p0, v0 = self.p0[segment], self.v0[segment]
        c2, c3 = self.c2[segment], self.c3[segment]
        q = p0 + tau * (v0 + tau * (c2 + tau * c3))
        v = v0 + tau * (2.0 * c2 + 3.0 * c3 * tau)
        a = 2.0 * c2 + 6.0 * c3 * tau
        return q, v, a


def cubic_segments(t_s: Array, q: Array, v: Array) -> CubicSegments:
    """The cubic Hermite segments through points ``(t_s[i], q[i], v[i])``.

    Args:
        t_s: point times [s], shape (N,), strictly increasing, N >= 2.
        q: positions [rad or m], shape (N, nv).
        v: velocities [rad/s or m/s], shape (N, nv).
    """
    t = np.asarray(t_s, dtype=float)
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    big_t = np.diff(t)
    dt = big_t[:, None]
    dq = q[1:] - q[:-1]
    c2 = (3.0 * dq / dt - 2.0 * v[:-1] - v[1:]) / dt
    c3 = (-2.0 * dq / dt + v[:-1] + v[1:]) / dt**2
    return CubicSegments(t[:-1], big_t, q[:-1], v[:-1], c2, c3)


def cubic_velocity_extrema(seg: CubicSegments) -> Array:
    """Peak |velocity| of each segment and joint [rad/s], exact, shape (N-1, nv)."""
    big_t = seg.duration[:, None]
    v_end = seg.v0 + big_t * (2.0 * seg.c2 + 3.0 * seg.c3 * big_t)
    peak = np.maximum(np.abs(seg.v0), np.abs(v_end))
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(seg.c3 != 0.0, -seg.c2 / (3.0 * seg.c3), -1.0)
    inside = (tau > 0.0) & (tau < big_t)
    v_vertex = seg.v0 + tau * (2.0 * seg.c2 + 3.0 * seg.c3 * tau)
    return np.where(inside, np.maximum(peak, np.abs(v_vertex)), peak)


def cubic_position_extrema(seg: CubicSegments) -> tuple[Array, Array]:
    """Lowest and highest position of each segment and joint [rad], exact, (N-1, nv) each."""
    big_t = seg.duration[:, None]
    p_end = seg.p0 + big_t * (seg.v0 + big_t * (seg.c2 + big_t * seg.c3))
    low, high = np.minimum(seg.p0, p_end), np.maximum(seg.p0, p_end)
    # v(tau) = v0 + 2 c2 tau + 3 c3 tau^2 = 0
    qa, qb, qc = 3.0 * seg.c3, 2.0 * seg.c2, seg.v0
    disc = qb * qb - 4.0 * qa * qc
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.where(disc >= 0.0, disc, 0.0))
        quadratic = qa != 0.0
        linear = np.where(qb != 0.0, -qc / qb, -1.0)
        roots = (
            np.where(quadratic, (-qb - root) / (2.0 * qa), linear),
            np.where(quadratic, (-qb + root) / (2.0 * qa), -1.0),
        )
    real = disc >= 0.0
    for tau in roots:
        inside = real & (tau > 0.0) & (tau < big_t)
        p = seg.p0 + tau * (seg.v0 + tau * (seg.c2 + tau * seg.c3))
        low = np.where(inside, np.minimum(low, p), low)
        high = np.where(inside, np.maximum(high, p), high)
    return low, high
