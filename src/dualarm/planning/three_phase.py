"""Single-joint three-phase profiles in closed form (paper Fig. 1, eq. 4-8).

A joint starts at position ``phi_0`` [rad] with velocity ``delta_0`` [rad/s] and follows

- phase 1, ``0 <= t < t1``: acceleration ``+phi`` (eq. 4),
- phase 2, ``t1 <= t < t2``: cruise at ``delta_0 + phi t1`` (eq. 5),
- phase 3, ``t2 <= t < tm``: acceleration ``-phi`` (eq. 6),

and arrives at ``phi_m`` (eq. 7) with velocity ``delta_m = phi (t1 + t2 - tm) + delta_0``
(eq. 8). ``phi`` is signed: a negative ``phi`` is the paper's decelerate-cruise-accelerate.

Two ways to pick ``(phi, t1, t2)`` for a given ``tm`` (the paper's two approaches):

- :func:`solve_fixed_accel`: ``|phi|`` is fixed (e.g. ``accel_scale * a_max``); solve ``t1``,
  ``t2``. With equal boundary velocities there is always exactly one solution for a feasible
  ``tm``; with different boundary velocities the fixed-``|phi|`` family has a gap (the goal
  would need a same-sign accelerate-cruise-accelerate, which is not a three-phase profile), and
  the solver raises there.
- :func:`solve_min_accel`: the least ``|phi|`` that meets the goal at ``tm``: the paper's
  ``t1 = t2`` (no cruise) triangle; when its peak velocity would exceed ``v_max`` the cruise
  velocity is pinned at ``+-v_max`` instead (the polygon A1 D1 D2 A3 C2 C1 of Fig. 1).

:func:`duration_bounds` gives the feasible durations of a joint under ``(v_max, a_max)``: the
time-optimal duration (bang-bang, with a cruise at ``+-v_max`` when needed) and, for some
nonzero boundary velocities, one blocked interval of durations that no profile can meet.

Every function here is vectorised: arguments broadcast against each other (scalars, or arrays of
shape ``(nv,)`` for one value per joint) and the maths runs on numpy arrays, not per joint.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.errors import ConfigError, InfeasibleTrajectory
from dualarm.planning.base import TrajectorySample

__all__ = [
    "DurationBounds",
    "ThreePhaseProfile",
    "duration_bounds",
    "min_duration",
    "solve_fixed_accel",
    "solve_min_accel",
]

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]


def _signs(ndim: int) -> Array:
    """``[+1, -1]`` shaped to broadcast in front of an array with ``ndim`` dimensions."""
    return np.array([1.0, -1.0]).reshape((2,) + (1,) * ndim)


# Relative tolerance of the internal branch decisions (float rounding only).
_EPS = 1e-12
# Relative tolerance of the final limit checks (accept a result only inside the limits to this).
CHECK_RTOL = 1e-9


# --------------------------------------------------------------------------- evaluation


def _coefficients(
    phi_0: Array, delta_0: Array, phi: Array, t1: Array, t2: Array, tm: Array
) -> tuple[Array, Array, Array]:
    """Per-phase coefficients of the position ``q = c0 + c1 t + c2 t^2``, read off eq. 4-6.

    Returns three arrays of shape ``shape + (4,)``: phase 1, cruise, phase 3, and after ``tm``
    (``q = phi_m + delta_m (t - tm)``, with ``phi_m`` from eq. 7 and ``delta_m`` from eq. 8).
    """
    half = 0.5 * phi
    vc = delta_0 + phi * t1  # eq. 5 velocity
    c1_3 = vc + phi * t2  # eq. 6: phi t1 + delta_0 + phi t2 (the -phi t term sits in c2)
    c0_2 = phi_0 - half * t1 * t1  # eq. 5: phi_0 - phi t1^2 / 2
    c0_3 = c0_2 - half * t2 * t2  # eq. 6: phi_0 - phi (t1^2 + t2^2) / 2
    delta_m = c1_3 - phi * tm  # eq. 8
    phi_m = c0_3 + (c1_3 - half * tm) * tm  # eq. 7
    zero = np.zeros_like(half)
    c0 = np.stack((phi_0 + zero, c0_2, c0_3, phi_m - delta_m * tm), axis=-1)
    c1 = np.stack((delta_0 + zero, vc, c1_3, delta_m), axis=-1)
    c2 = np.stack((half, zero, -half, zero), axis=-1)
    return c0, c1, c2


def _sample_flat(
    t: Array,
    e: NDArray[np.intp],
    table: tuple[Array, Array, Array, Array, Array, Array],
    every_entry: bool,
) -> tuple[Array, Array, Array]:
    """Evaluate flat profile entries ``e`` at times ``t``, both ``(M, T)`` after broadcasting.

    The time axis comes last so that numpy's inner loops run along it (long loops).
    ``table`` holds the flat switch times ``t1, t2, tm`` of shape ``(M,)`` and the coefficients
    ``c0, c1, c2`` of shape ``(4 M,)``, entry ``e`` in phase ``k`` at flat index ``4 e + k``.
    ``every_entry`` says ``e`` is ``arange(M)[:, None]`` (every entry at every time).
    """
    t1, t2, tm, c0, c1, c2 = table
    if every_entry:  # compare against the switch times as columns, no gather needed
        k = (t >= t1[:, None]).astype(np.intp)
        k += t >= t2[:, None]
        k += t >= tm[:, None]
    else:
        k = (t >= t1.take(e)).astype(np.intp)
        k += t >= t2.take(e)
        k += t >= tm.take(e)
    k += 4 * e
    q = c0.take(k)
    v = c1.take(k)
    a = c2.take(k)  # half the acceleration, doubled below
    c2t = a * t
    tmp = v + c2t
    tmp *= t
    q += tmp
    c2t *= 2.0
    v += c2t
    a *= 2.0
    return q, v, a


def _position_extrema(
    phi_0: Array, delta_0: Array, phi: Array, t1: Array, t2: Array, tm: Array
) -> tuple[Array, Array]:
    """Exact min and max position over ``[0, tm]``.

    Candidates: both ends, and where the velocity crosses zero inside a ramp. In phase 1 that
    happens iff ``delta_0`` and the cruise velocity ``vc`` differ in sign, at
    ``q = phi_0 - delta_0^2 / (2 phi)``; in phase 3 iff ``vc`` and ``delta_m`` differ in sign, at
    ``q = phi_m + delta_m^2 / (2 phi)`` (from ``v^2 - v_0^2 = 2 a dq`` on a ramp).
    """
    nz = phi != 0.0
    ps = np.where(nz, phi, 1.0)
    vc = delta_0 + phi * t1
    delta_m = vc - phi * (tm - t2)
    phi_m = phi_0 - 0.5 * phi * (t1 * t1 + t2 * t2 + tm * tm) + delta_0 * tm + phi * (t1 + t2) * tm
    q1 = np.where(nz & (delta_0 * vc <= 0.0), phi_0 - 0.5 * delta_0 * delta_0 / ps, phi_0)
    q3 = np.where(nz & (vc * delta_m <= 0.0), phi_m + 0.5 * delta_m * delta_m / ps, phi_m)
    lo = np.minimum(np.minimum(phi_0, phi_m), np.minimum(q1, q3))
    hi = np.maximum(np.maximum(phi_0, phi_m), np.maximum(q1, q3))
    return lo, hi


@dataclass(frozen=True, eq=False)
class ThreePhaseProfile:
    """Closed-form three-phase profile(s) of one joint or of many joints at once.

    All fields are arrays of one common shape (``()`` for one joint, ``(nv,)`` for one profile
    per joint); :meth:`sample` returns arrays of shape ``t.shape + shape``.

    Sampling convention: ``t < 0`` gives the state at ``t = 0``; ``t >= tm`` continues with the
    end velocity, ``q = phi_m + delta_m (t - tm)``, ``v = delta_m``, ``a = 0`` (profiles made
    by the planners continue from the requested goal state itself, which eq. 7-8 meet to
    rounding, so a held goal never drifts). At a switch time the acceleration is that of the
    phase starting there (right-continuous).

    Attributes:
        phi_0: start position [rad or m].
        delta_0: start velocity [rad/s or m/s].
        phi: signed acceleration of phase 1 [rad/s^2 or m/s^2]; phase 3 uses ``-phi``.
        t1: end of phase 1 [s], ``0 <= t1``.
        t2: start of phase 3 [s], ``t1 <= t2``.
        tm: end of the motion [s], ``t2 <= tm``.
    """

    phi_0: Array
    delta_0: Array
    phi: Array
    t1: Array
    t2: Array
    tm: Array

    def __post_init__(self) -> None:
        names = ("phi_0", "delta_0", "phi", "t1", "t2", "tm")
        arrays = []
        for key in names:
            try:
                arr = np.asarray(getattr(self, key), dtype=float)
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"{key} must be numbers, got {getattr(self, key)!r}") from exc
            if not np.all(np.isfinite(arr)):
                raise ConfigError(f"{key} must be finite, got {arr}")
            arrays.append(arr)
        try:
            arrays = [np.array(a) for a in np.broadcast_arrays(*arrays)]
        except ValueError as exc:
            shapes = ", ".join(f"{k}{a.shape}" for k, a in zip(names, arrays))
            raise ConfigError(f"profile fields must broadcast to one shape, got {shapes}") from exc
        _, _, _, t1, t2, tm = arrays
        for lo_name, lo, hi_name, hi in (("0", 0.0 * t1, "t1", t1), ("t1", t1, "t2", t2)):
            bad = np.flatnonzero(np.ravel(lo > hi))
            if bad.size:
                raise ConfigError(
                    f"switch times must satisfy 0 <= t1 <= t2 <= tm; {hi_name}="
                    f"{np.ravel(hi)[bad[0]]:g} s is below {lo_name}={np.ravel(lo)[bad[0]]:g} s"
                )
        bad = np.flatnonzero(np.ravel(t2 > tm))
        if bad.size:
            raise ConfigError(
                "switch times must satisfy 0 <= t1 <= t2 <= tm; "
                f"t2={np.ravel(t2)[bad[0]]:g} s exceeds tm={np.ravel(tm)[bad[0]]:g} s"
            )
        for key, arr in zip(names, arrays):
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)

    @classmethod
    def _unchecked(
        cls,
        phi_0: Array,
        delta_0: Array,
        phi: Array,
        t1: Array,
        t2: Array,
        tm: Array,
        end: tuple[Array, Array] | None = None,
    ) -> ThreePhaseProfile:
        """Build from arrays of one shape that the solvers already made consistent (no checks).

        ``end = (q_end, v_end)``, when given, is the requested goal state; sampling after
        ``tm`` then continues from it exactly instead of from eq. 7-8 (which agree with it up
        to rounding, checked by the planners), so a held goal does not drift.
        """
        self = object.__new__(cls)
        for key, arr in zip(
            ("phi_0", "delta_0", "phi", "t1", "t2", "tm"), (phi_0, delta_0, phi, t1, t2, tm)
        ):
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        object.__setattr__(self, "_end", end)
        return self

    @property
    def shape(self) -> tuple[int, ...]:
        """Common shape of the fields (``()`` or ``(nv,)``)."""
        return tuple(self.phi.shape)

    @property
    def cruise_velocity(self) -> Array:
        """Velocity on ``[t1, t2]``, ``delta_0 + phi t1`` [rad/s] (eq. 5)."""
        return self.delta_0 + self.phi * self.t1

    @cached_property
    def delta_m(self) -> Array:
        """End velocity ``phi t1 - phi tm + phi t2 + delta_0`` [rad/s] (eq. 8)."""
        return self.phi * self.t1 - self.phi * self.tm + self.phi * self.t2 + self.delta_0

    @cached_property
    def phi_m(self) -> Array:
        """End position [rad] (eq. 7)."""
        phi, t1, t2, tm = self.phi, self.t1, self.t2, self.tm
        return (
            self.phi_0
            - 0.5 * phi * (t1 * t1 + t2 * t2 + tm * tm)
            + self.delta_0 * tm
            + phi * t1 * tm
            + phi * t2 * tm
        )

    @property
    def peak_velocity(self) -> Array:
        """Largest ``|v|`` over ``[0, tm]`` [rad/s] (v is piecewise linear: ends and cruise)."""
        return np.maximum(
            np.maximum(np.abs(self.delta_0), np.abs(self.cruise_velocity)), np.abs(self.delta_m)
        )

    @property
    def peak_acceleration(self) -> Array:
        """Largest ``|a|`` over ``[0, tm]`` [rad/s^2] (0 when both ramps are empty)."""
        ramps = (self.t1 > 0.0) | (self.t2 < self.tm)
        return np.where(ramps, np.abs(self.phi), 0.0)

    def position_extrema(self) -> tuple[Array, Array]:
        """Exact lowest and highest position [rad] over ``[0, tm]``.

        The candidates are both ends and the instants where the velocity crosses zero inside
        phase 1 or phase 3 (overshoot caused by a boundary velocity pointing away), evaluated
        in closed form.
        """
        return _position_extrema(self.phi_0, self.delta_0, self.phi, self.t1, self.t2, self.tm)

    @cached_property
    def _table(self) -> tuple[Array, Array, Array, Array, Array, Array]:
        """Flat switch times ``(t1, t2, tm)`` and flat coefficient tables ``(c0, c1, c2)``."""
        phi_0, delta_0, phi, t1, t2, tm = (
            np.ravel(a) for a in (self.phi_0, self.delta_0, self.phi, self.t1, self.t2, self.tm)
        )
        c0, c1, c2 = _coefficients(phi_0, delta_0, phi, t1, t2, tm)
        end = getattr(self, "_end", None)
        if end is not None:  # continue after tm from the exact requested goal state
            q_end, v_end = (np.ravel(x) for x in end)
            c0[..., 3] = q_end - v_end * tm
            c1[..., 3] = v_end
        return t1, t2, tm, np.ravel(c0), np.ravel(c1), np.ravel(c2)

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Position, velocity, acceleration at time(s) ``t`` [s].

        Args:
            t: a float or an array of times of any shape.

        Returns:
            ``TrajectorySample(q, v, a)``, each of shape ``t.shape + self.shape``.
        """
        tt = np.asarray(t, dtype=float)
        if not np.isfinite(tt).all():
            raise ConfigError(f"sample times t must be finite, got {t!r}")
        table = self._table
        m = table[0].shape[0]
        flat_t = np.maximum(tt.reshape(1, -1), 0.0)
        q, v, a = _sample_flat(flat_t, np.arange(m)[:, None], table, True)
        shape = tt.shape + self.shape
        return TrajectorySample(q.T.reshape(shape), v.T.reshape(shape), a.T.reshape(shape))

    def _sample_rows(self, t: Array, rows: NDArray[np.intp]) -> TrajectorySample:
        """Sample a profile of shape ``(R, m)`` with time ``t[i]`` on row ``rows[i]``.

        ``t`` and ``rows`` have shape ``(T,)``; the result has shape ``(T, m)``. Used by paths,
        whose segments are the rows.
        """
        m = self.shape[1]
        e = rows[None, :] * m + np.arange(m)[:, None]
        q, v, a = _sample_flat(np.maximum(t, 0.0)[None, :], e, self._table, False)
        return TrajectorySample(q.T, v.T, a.T)


# --------------------------------------------------------------------------- kernels


def _fixed_kernel(
    D: Array, v0: Array, v1: Array, tm: Array, A: Array, V: Array
) -> tuple[Array, Array, Array, Mask]:
    """``|phi| = A``: solve ``t1, t2`` for displacement ``D`` in time ``tm`` (arrays, no checks).

    In the frame where ``phi = +A`` (the other sign mirrors D and the velocities), the cruise
    velocity ``vc`` solves ``vc^2 - (A tm + v0 + v1) vc + A D + (v0^2 + v1^2) / 2 = 0`` (eq. 7
    with ``t1 = (vc - v0)/A`` and ``tm - t2 = (vc - v1)/A`` from eq. 8); the smaller root keeps
    the cruise non-negative. It must satisfy ``max(v0, v1) <= vc <= v_max``.

    Returns ``(phi, t1, t2, ok)``; ``phi = 0`` where both ramps are empty (pure cruise).
    """
    s = _signs(np.ndim(D))
    Dp = s * D
    v0p = s * v0
    v1p = s * v1
    B = A * tm + v0p + v1p
    c = A * Dp + 0.5 * (v0p * v0p + v1p * v1p)
    disc = B * B - 4.0 * c
    ok = disc >= -_EPS * (B * B + 4.0 * np.abs(c))
    sq = np.sqrt(np.maximum(disc, 0.0))
    pos = B > 0.0
    vc = np.where(pos, 2.0 * c / np.where(pos, B + sq, 1.0), 0.5 * (B - sq))
    vlow = np.maximum(v0p, v1p)
    vtol = _EPS * (V + np.abs(B))
    ok &= (vc >= vlow - vtol) & (vc <= V + vtol)
    vc = np.minimum(np.maximum(vc, vlow), V)
    ta = (vc - v0p) / A
    td = (vc - v1p) / A
    ok &= ta + td <= tm * (1.0 + _EPS) + _EPS
    first = ok[0]
    phi = np.where(first, A, -A)
    t1 = np.minimum(np.where(first, ta[0], ta[1]), tm)
    t2 = np.maximum(tm - np.where(first, td[0], td[1]), t1)
    phi = np.where((t1 > 0.0) | (t2 < tm), phi, 0.0)
    return phi, t1, t2, first | ok[1]


def _min_kernel(
    D: Array, v0: Array, v1: Array, tm: Array, V: Array
) -> tuple[Array, Array, Array, Mask]:
    """Least ``|phi|`` reaching displacement ``D`` at ``tm`` with ``|v| <= V`` (arrays, no checks).

    Without a cruise (``t1 = t2 = tau``) eq. 7-8 give
    ``phi^2 tm^2 + 2 phi (tm (v0 + v1) - 2 D) - (v1 - v0)^2 = 0``; the root of larger magnitude
    keeps ``0 <= tau = tm/2 + (v1 - v0)/(2 phi) <= tm``. If its peak ``(phi tm + v0 + v1)/2``
    exceeds ``V``, the cruise is pinned at ``vc = +-V`` and
    ``phi = ((vc - v0)^2 + (vc - v1)^2) / (2 (vc tm - D))``.

    Returns ``(phi, t1, t2, ok)``; ``ok`` covers timing and velocity, not ``|phi| <= a_max``.
    """
    moving = tm > 0.0
    T = np.where(moving, tm, 1.0)
    b = T * (v0 + v1) - 2.0 * D
    dv = v1 - v0
    phi = -(b + np.copysign(np.hypot(b, dv * T), b)) / (T * T)
    nz = phi != 0.0
    tau = np.clip(0.5 * T + 0.5 * dv / np.where(nz, phi, 1.0), 0.0, T)
    vc = 0.5 * (phi * T + v0 + v1)
    cap = np.abs(vc) > V * (1.0 + _EPS)
    sv = np.copysign(V, vc)
    den = sv * T - D
    good = den * sv > 0.0
    phic = ((sv - v0) ** 2 + (sv - v1) ** 2) / (2.0 * np.where(good, den, sv))
    phics = np.where(phic != 0.0, phic, 1.0)
    ta = (sv - v0) / phics
    td = (sv - v1) / phics
    ok = np.where(cap, good & (ta + td <= T * (1.0 + _EPS)), True)
    phi = np.where(cap, phic, phi)
    t1 = np.where(cap, ta, np.where(nz, tau, 0.0))
    t2 = np.where(cap, T - td, np.where(nz, tau, T))
    t1 = np.minimum(np.maximum(t1, 0.0), T)
    t2 = np.minimum(np.maximum(t2, t1), T)
    # tm == 0: only a zero move (no displacement, no velocity change) is possible.
    ok = np.where(moving, ok, (D == 0.0) & (dv == 0.0))
    zero = np.zeros_like(phi)
    return (
        np.where(moving, phi, zero),
        np.where(moving, t1, zero),
        np.where(moving, t2, zero),
        ok,
    )


def _solve_min(
    D: Array, v0: Array, v1: Array, tm: Array, A: Array, V: Array
) -> tuple[Array, Array, Array, Mask]:
    """Least-|phi| solution with ``ok`` also requiring ``|phi| <= A``.

    At the limiting joint the least ``|phi|`` equals ``A`` up to rounding; it is clamped to
    ``A`` there (an excess beyond rounding is reported as not ok, and the caller's end-state
    check would catch any clamp that mattered).
    """
    phi, t1, t2, ok = _min_kernel(D, v0, v1, tm, V)
    ok = ok & (np.abs(phi) <= A * (1.0 + 1e-10))
    clamped: Array = np.minimum(np.maximum(phi, -A), A)
    return clamped, t1, t2, ok


def _bounds_kernel(
    D: Array, v0: Array, v1: Array, A: Array, V: Array
) -> tuple[Array, Array, Array]:
    """Time-optimal duration and the blocked interval (NaN if none) under ``|a| <= A, |v| <= V``.

    The boundaries of the set of feasible durations are the bang-bang profiles: accelerate with
    ``+A`` to a peak ``vp`` then ``-A`` (or the mirror), with ``vp^2 = A D + (v0^2 + v1^2)/2``
    and ``vp >= max(v0, v1)``; a peak above ``V`` becomes a cruise at ``V``. Both roots
    ``+-sqrt(.)`` can be valid. The smallest duration is the optimum; when three are valid, the
    open interval between the two larger ones is blocked (every profile would overshoot).
    """
    s = _signs(np.ndim(D))
    Dp = s * D
    v0p = s * v0
    v1p = s * v1
    ad = A * Dp
    w = 0.5 * (v0p * v0p + v1p * v1p)
    r2 = ad + w
    real = r2 >= -1e-15 * (np.abs(ad) + w)  # rounding of the two terms only
    r = np.sqrt(np.maximum(r2, 0.0))
    # vp = +-r must be >= vl = max(v0, v1). Compare squares through
    # g = r^2 - vl^2 = A D + (vo - vl)(vo + vl)/2 (vo = min(v0, v1)), free of cancellation,
    # so that a root just past vl is told apart from one exactly at it.
    vl = np.maximum(v0p, v1p)
    vo = np.minimum(v0p, v1p)
    prod = 0.5 * (vo - vl) * (vo + vl)
    g = ad + prod
    gtol = 1e-15 * (np.abs(ad) + np.abs(prod))
    nonpos = vl <= 0.0
    inf = np.inf
    ok_p = real & (nonpos | (g >= -gtol))
    t_p = np.where(
        r <= V,
        (2.0 * r - v0p - v1p) / A,
        (2.0 * V - v0p - v1p) / A + (r2 - V * V) / (A * V),
    )
    ok_m = real & nonpos & (g <= gtol)
    t_m = (-2.0 * r - v0p - v1p) / A
    times = np.concatenate(
        [np.where(ok_p, np.maximum(t_p, 0.0), inf), np.where(ok_m, np.maximum(t_m, 0.0), inf)]
    )
    times.sort(axis=0)
    t_min = times[0]
    lo, hi = times[1], times[2]
    finite = np.isfinite(hi)
    hi_f = np.where(finite, hi, 0.0)
    blocked = finite & (hi_f - np.where(finite, lo, 0.0) > _EPS * hi_f)
    return t_min, np.where(blocked, lo, np.nan), np.where(blocked, hi, np.nan)


def _rest_t_min(d_abs: Array, A: Array, V: Array) -> Array:
    """Rest-to-rest time-optimal duration [s]: ``2 sqrt(|D|/A)``, or bang-cruise-bang."""
    return np.where(d_abs * A <= V * V, 2.0 * np.sqrt(d_abs / A), d_abs / V + V / A)


def _rest_fixed(D: Array, d_abs: Array, tm: float, A: Array, V: Array) -> tuple[Array, Array]:
    """Rest to rest, ``|phi| = A``, ``tm > 0``: ``(phi, t1)`` with ``t2 = tm - t1``.

    ``|D| = A t1 (tm - t1)``, so ``t1 = (tm - sqrt(tm^2 - 4|D|/A)) / 2``, written without
    cancellation as ``2|D| / (A (tm + sqrt(.)))``; ``A t1 <= V`` for every ``tm >= t_min``.
    """
    root = np.sqrt(np.maximum(tm * tm - 4.0 * d_abs / A, 0.0))
    t1 = np.minimum(2.0 * d_abs / (A * (tm + root)), V / A)
    return np.copysign(A, D) * (d_abs > 0.0), t1  # phi = 0 for a joint that stays put


def _rest_min(D: Array, d_abs: Array, tm: float, A: Array, V: Array) -> tuple[Array, Array]:
    """Rest to rest, least ``|phi|``, ``tm > 0``: ``(phi, t1)`` with ``t2 = tm - t1``.

    The triangle ``phi = 4 D / tm^2``, ``t1 = tm / 2``; where its peak ``2|D|/tm`` exceeds
    ``V`` the cruise is pinned at ``V``: ``|phi| = V^2 / (V tm - |D|)``, ``t1 = tm - |D|/V``.
    For ``tm >= t_min`` this never exceeds ``A``; the clamp to ``+-A`` only removes rounding at
    the limiting joint (the caller checks the end position, which a real excess would miss).
    """
    phi = D * (4.0 / (tm * tm))
    t1 = np.where(d_abs > 0.0, 0.5 * tm, 0.0)  # a joint that stays put: phi = 0, t2 = tm
    cap = d_abs > (0.5 * tm) * V
    if cap.any():
        phi = np.where(cap, np.copysign(V * V, D) / np.where(cap, V * tm - d_abs, 1.0), phi)
        t1 = np.where(cap, tm - d_abs / V, t1)
    clamped: Array = np.minimum(np.maximum(phi, -A), A)
    return clamped, t1


# --------------------------------------------------------------------------- public API


class DurationBounds(NamedTuple):
    """Feasible durations of each joint: ``[t_min, blocked_from] U [blocked_until, inf)``.

    Attributes:
        t_min: time-optimal duration [s].
        blocked_from: start of the blocked interval [s], NaN where there is none.
        blocked_until: end of the blocked interval [s] (the next feasible duration), or NaN.
    """

    t_min: Array
    blocked_from: Array
    blocked_until: Array

    def feasible(self, tm: ArrayLike) -> NDArray[np.bool_]:
        """Whether a duration ``tm`` [s] can be met (limits on ``a`` and ``v`` only)."""
        tm = np.asarray(tm, dtype=float)
        slack = _EPS * tm  # relative: durations may be tiny
        ok = tm >= self.t_min - slack
        inside = (tm > self.blocked_from + slack) & (tm < self.blocked_until - slack)
        return ok & ~inside


def _prepare(
    phi_0: ArrayLike,
    phi_m: ArrayLike,
    a_max: ArrayLike,
    v_max: ArrayLike,
    delta_0: ArrayLike,
    delta_m: ArrayLike,
    tm: ArrayLike | None = None,
) -> tuple[Array, ...]:
    """Broadcast and check the arguments of the public single-joint functions."""
    raw = {
        "phi_0": phi_0,
        "phi_m": phi_m,
        "a_max": a_max,
        "v_max": v_max,
        "delta_0": delta_0,
        "delta_m": delta_m,
    }
    if tm is not None:
        raw["tm"] = tm
    arrays = {}
    for key, value in raw.items():
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{key} must be numbers, got {value!r}") from exc
        bad = np.flatnonzero(~np.isfinite(np.ravel(arr)))
        if bad.size:
            raise ConfigError(f"{key} must be finite; entry {int(bad[0])} is {arr.flat[bad[0]]}")
        arrays[key] = arr
    try:
        out = dict(zip(arrays, np.broadcast_arrays(*arrays.values())))
    except ValueError as exc:
        shapes = ", ".join(f"{k}{a.shape}" for k, a in arrays.items())
        raise ConfigError(f"arguments must broadcast to one shape, got {shapes}") from exc
    for key in ("a_max", "v_max"):
        bad = np.flatnonzero(np.ravel(out[key]) <= 0.0)
        if bad.size:
            raise ConfigError(f"{key} must be > 0; entry {int(bad[0])} is {out[key].flat[bad[0]]}")
    if tm is not None:
        bad = np.flatnonzero(np.ravel(out["tm"]) < 0.0)
        if bad.size:
            raise ConfigError(f"tm must be >= 0 s; entry {int(bad[0])} is {out['tm'].flat[bad[0]]}")
    for key in ("delta_0", "delta_m"):
        bad = np.flatnonzero(np.ravel(np.abs(out[key]) > out["v_max"]))
        if bad.size:
            i = int(bad[0])
            raise InfeasibleTrajectory(
                f"{key} entry {i} is {out[key].flat[i]:g}, outside the valid range "
                f"[-v_max, v_max] = [{-out['v_max'].flat[i]:g}, {out['v_max'].flat[i]:g}]"
            )
    return tuple(np.array(out[k], dtype=float) for k in out)


def _joint_label(index: int, names: tuple[str, ...] | None) -> str:
    if names:
        return f"joint {names[index]!r}"
    return f"joint {index}"


def _explain_infeasible(
    index: int,
    bounds: DurationBounds,
    tm: float,
    mode: str,
    names: tuple[str, ...] | None = None,
) -> str:
    """Why joint ``index`` cannot arrive at ``tm`` [s] (for error messages).

    Args:
        index: flat joint index.
        bounds: the joints' :class:`DurationBounds`.
        tm: the requested arrival time [s].
        mode: ``"fixed_accel"`` or ``"min_accel"``.
        names: optional joint names.
    """
    label = _joint_label(index, names)
    t_min = float(np.ravel(bounds.t_min)[index])
    lo = float(np.ravel(bounds.blocked_from)[index])
    hi = float(np.ravel(bounds.blocked_until)[index])
    if tm < t_min * (1.0 - _EPS):
        return f"{label} needs at least {t_min:.9g} s, more than tm={tm:.9g} s"
    if np.isfinite(lo) and lo < tm < hi:
        return (
            f"{label} cannot arrive at tm={tm:.9g} s: its boundary velocities make every "
            f"duration in the blocked interval ({lo:.9g}, {hi:.9g}) s overshoot the goal"
        )
    if mode == "fixed_accel":
        return (
            f"{label} has no three-phase profile with |phi| fixed at the acceleration bound "
            f"that arrives at tm={tm:.9g} s: its start and goal velocities differ and the goal "
            "falls in the gap of the fixed-acceleration family; mode='min_accel' can reach it"
        )
    return f"{label} has no three-phase profile within the limits that arrives at tm={tm:.9g} s"


def duration_bounds(
    phi_0: ArrayLike,
    phi_m: ArrayLike,
    a_max: ArrayLike,
    v_max: ArrayLike,
    *,
    delta_0: ArrayLike = 0.0,
    delta_m: ArrayLike = 0.0,
) -> DurationBounds:
    """Feasible durations [s] of a joint moving ``phi_0 -> phi_m`` under ``(v_max, a_max)``.

    Args:
        phi_0: start position [rad].
        phi_m: goal position [rad].
        a_max: acceleration bound [rad/s^2], > 0 (e.g. ``accel_scale * limits.a_max``).
        v_max: velocity bound [rad/s], > 0.
        delta_0: start velocity [rad/s], ``|delta_0| <= v_max``.
        delta_m: goal velocity [rad/s], ``|delta_m| <= v_max``.

    Returns:
        :class:`DurationBounds`; rest to rest there is never a blocked interval.
    """
    p0, p1, A, V, v0, v1 = _prepare(phi_0, phi_m, a_max, v_max, delta_0, delta_m)
    return DurationBounds(*_bounds_kernel(p1 - p0, v0, v1, A, V))


def min_duration(
    phi_0: ArrayLike,
    phi_m: ArrayLike,
    a_max: ArrayLike,
    v_max: ArrayLike,
    *,
    delta_0: ArrayLike = 0.0,
    delta_m: ArrayLike = 0.0,
) -> Array:
    """Time-optimal duration [s] of ``phi_0 -> phi_m`` under ``(v_max, a_max)``.

    Rest to rest this is ``2 sqrt(|D|/a)`` when ``sqrt(|D| a) <= v_max``, else
    ``|D|/v_max + v_max/a`` (bang-cruise-bang), with ``D = phi_m - phi_0``. Arguments as in
    :func:`duration_bounds`.
    """
    return duration_bounds(phi_0, phi_m, a_max, v_max, delta_0=delta_0, delta_m=delta_m).t_min


def _raise_first(
    ok: Mask,
    D: Array,
    v0: Array,
    v1: Array,
    tm: Array,
    A: Array,
    V: Array,
    mode: str,
    names: tuple[str, ...] | None,
) -> None:
    bad = np.flatnonzero(~np.ravel(ok))
    if bad.size:
        i = int(bad[0])
        bounds = DurationBounds(*_bounds_kernel(D, v0, v1, A, V))
        raise InfeasibleTrajectory(_explain_infeasible(i, bounds, float(tm.flat[i]), mode, names))


def solve_fixed_accel(
    phi_0: ArrayLike,
    phi_m: ArrayLike,
    tm: ArrayLike,
    a_max: ArrayLike,
    v_max: ArrayLike,
    *,
    delta_0: ArrayLike = 0.0,
    delta_m: ArrayLike = 0.0,
    names: tuple[str, ...] | None = None,
) -> ThreePhaseProfile:
    """Profile(s) with ``|phi| = a_max`` arriving at ``(phi_m, delta_m)`` exactly at ``tm``.

    Solves eq. 7-8 for ``t1, t2`` with the acceleration magnitude fixed; the sign of ``phi``
    (accelerate-cruise-decelerate or the reverse) is chosen so that the switch times are
    ordered. Rest to rest the profile is symmetric, ``t2 = tm - t1`` with
    ``phi_m - phi_0 = phi t1 (tm - t1)``.

    Args:
        phi_0: start position [rad].
        phi_m: goal position [rad].
        tm: arrival time [s], >= 0.
        a_max: the fixed acceleration magnitude [rad/s^2], > 0.
        v_max: velocity bound [rad/s], > 0; the cruise stays within ``+-v_max``.
        delta_0: start velocity [rad/s].
        delta_m: goal velocity [rad/s].
        names: optional joint names for error messages.

    Raises:
        InfeasibleTrajectory: naming the first joint with no such profile (``tm`` too short,
            inside a blocked interval, or in the gap of the fixed-acceleration family).
    """
    p0, p1, A, V, v0, v1, T = _prepare(phi_0, phi_m, a_max, v_max, delta_0, delta_m, tm)
    D = p1 - p0
    phi, t1, t2, ok = _fixed_kernel(D, v0, v1, T, A, V)
    _raise_first(ok, D, v0, v1, T, A, V, "fixed_accel", names)
    return ThreePhaseProfile._unchecked(p0, v0, phi, t1, t2, T)


def solve_min_accel(
    phi_0: ArrayLike,
    phi_m: ArrayLike,
    tm: ArrayLike,
    a_max: ArrayLike,
    v_max: ArrayLike,
    *,
    delta_0: ArrayLike = 0.0,
    delta_m: ArrayLike = 0.0,
    names: tuple[str, ...] | None = None,
) -> ThreePhaseProfile:
    """Profile(s) with the least ``|phi|`` arriving at ``(phi_m, delta_m)`` exactly at ``tm``.

    The paper's ``t1 = t2`` (no cruise) solution; when its peak velocity would exceed
    ``v_max``, the cruise is pinned at ``+-v_max``. Rest to rest without the cap this is
    ``phi = 4 (phi_m - phi_0) / tm^2`` with ``t1 = t2 = tm / 2``. Whenever ``tm`` is feasible
    under ``a_max`` (see :func:`duration_bounds`) the result has ``|phi| <= a_max``, i.e. never
    more than :func:`solve_fixed_accel` uses.

    Args:
        phi_0: start position [rad].
        phi_m: goal position [rad].
        tm: arrival time [s], >= 0.
        a_max: acceleration bound [rad/s^2], > 0; a larger least ``|phi|`` raises.
        v_max: velocity bound [rad/s], > 0.
        delta_0: start velocity [rad/s].
        delta_m: goal velocity [rad/s].
        names: optional joint names for error messages.

    Raises:
        InfeasibleTrajectory: naming the first joint that cannot arrive at ``tm`` within
            ``(v_max, a_max)``.
    """
    p0, p1, A, V, v0, v1, T = _prepare(phi_0, phi_m, a_max, v_max, delta_0, delta_m, tm)
    D = p1 - p0
    phi, t1, t2, ok = _solve_min(D, v0, v1, T, A, V)
    _raise_first(ok, D, v0, v1, T, A, V, "min_accel", names)
    return ThreePhaseProfile._unchecked(p0, v0, phi, t1, t2, T)
