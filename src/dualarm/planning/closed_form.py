"""Closed forms of the three-phase profile (paper eq. 4-8) on checked arrays: the kernels.

The notation of every kernel: ``D`` displacement ``q_goal - q_start`` [rad], ``v0``/``v1``
start and goal velocity [rad/s], ``tm`` arrival time [s], ``A`` acceleration bound [rad/s^2]
and ``V`` velocity bound [rad/s]. A kernel returns the signed phase-1 acceleration ``a_phase``
[rad/s^2] (``phi`` in the paper; phase 3 uses ``-a_phase``) and the switch times ``t1, t2``
[s]. Arguments broadcast against each other; nothing is checked here (the callers in
:mod:`.three_phase` and :mod:`.sync` check the inputs first and the results after).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "CHECK_RTOL",
    "EPS",
    "KERNELS",
    "REST_KERNELS",
    "bounds_kernel",
    "fixed_kernel",
    "least_accel",
    "min_kernel",
    "rest_fixed",
    "rest_min",
    "rest_t_min",
]

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

# Relative tolerance of the internal branch decisions (float rounding only).
EPS = 1e-12
# Relative tolerance of the final limit checks (accept a result only inside the limits to this).
CHECK_RTOL = 1e-9


def _signs(ndim: int) -> Array:
    """``[+1, -1]`` shaped to broadcast in front of an array with ``ndim`` dimensions."""
    return np.array([1.0, -1.0]).reshape((2,) + (1,) * ndim)


def fixed_kernel(
    D: Array, v0: Array, v1: Array, tm: Array, A: Array, V: Array
) -> tuple[Array, Array, Array, Mask]:
    """``|a_phase| = A``: solve ``t1, t2`` for displacement ``D`` in time ``tm``.

    In the frame where ``a_phase = +A`` (the other sign mirrors D and the velocities), the
    cruise velocity ``vc`` solves ``vc^2 - (A tm + v0 + v1) vc + A D + (v0^2 + v1^2) / 2 = 0``
    (eq. 7 with ``t1 = (vc - v0)/A`` and ``tm - t2 = (vc - v1)/A`` from eq. 8); the smaller
    root keeps the cruise non-negative. It must satisfy ``max(v0, v1) <= vc <= v_max``.

    Returns ``(a_phase, t1, t2, ok)``; ``a_phase = 0`` where both ramps are empty (pure cruise).
    """
    s = _signs(np.ndim(D))
    Dp = s * D
    v0p = s * v0
    v1p = s * v1
    B = A * tm + v0p + v1p
    c = A * Dp + 0.5 * (v0p * v0p + v1p * v1p)
    disc = B * B - 4.0 * c
    ok = disc >= -EPS * (B * B + 4.0 * np.abs(c))
    sq = np.sqrt(np.maximum(disc, 0.0))
    pos = B > 0.0
    vc = np.where(pos, 2.0 * c / np.where(pos, B + sq, 1.0), 0.5 * (B - sq))
    vlow = np.maximum(v0p, v1p)
    vtol = EPS * (V + np.abs(B))
    ok &= (vc >= vlow - vtol) & (vc <= V + vtol)
    vc = np.minimum(np.maximum(vc, vlow), V)
    ta = (vc - v0p) / A
    td = (vc - v1p) / A
    ok &= ta + td <= tm * (1.0 + EPS) + EPS
    first = ok[0]
    a_phase = np.where(first, A, -A)
    t1 = np.minimum(np.where(first, ta[0], ta[1]), tm)
    t2 = np.maximum(tm - np.where(first, td[0], td[1]), t1)
    a_phase = np.where((t1 > 0.0) | (t2 < tm), a_phase, 0.0)
    return a_phase, t1, t2, first | ok[1]


def min_kernel(
    D: Array, v0: Array, v1: Array, tm: Array, V: Array
) -> tuple[Array, Array, Array, Mask]:
    """Least ``|a_phase|`` reaching displacement ``D`` at ``tm`` with ``|v| <= V``.

    Without a cruise (``t1 = t2 = tau``) eq. 7-8 give
    ``a^2 tm^2 + 2 a (tm (v0 + v1) - 2 D) - (v1 - v0)^2 = 0`` for ``a = a_phase``; the root of
    larger magnitude keeps ``0 <= tau = tm/2 + (v1 - v0)/(2 a) <= tm``. If its peak
    ``(a tm + v0 + v1)/2`` exceeds ``V``, the cruise is pinned at ``vc = +-V`` and
    ``a = ((vc - v0)^2 + (vc - v1)^2) / (2 (vc tm - D))``.

    Returns ``(a_phase, t1, t2, ok)``; ``ok`` covers timing and velocity, not the bound on
    ``|a_phase|`` (see :func:`least_accel`).
    """
    moving = tm > 0.0
    T = np.where(moving, tm, 1.0)
    b = T * (v0 + v1) - 2.0 * D
    dv = v1 - v0
    a_phase = -(b + np.copysign(np.hypot(b, dv * T), b)) / (T * T)
    nz = a_phase != 0.0
    tau = np.clip(0.5 * T + 0.5 * dv / np.where(nz, a_phase, 1.0), 0.0, T)
    vc = 0.5 * (a_phase * T + v0 + v1)
    cap = np.abs(vc) > V * (1.0 + EPS)
    sv = np.copysign(V, vc)
    den = sv * T - D
    good = den * sv > 0.0
    a_cap = ((sv - v0) ** 2 + (sv - v1) ** 2) / (2.0 * np.where(good, den, sv))
    a_cap_safe = np.where(a_cap != 0.0, a_cap, 1.0)
    ta = (sv - v0) / a_cap_safe
    td = (sv - v1) / a_cap_safe
    ok = np.where(cap, good & (ta + td <= T * (1.0 + EPS)), True)
    a_phase = np.where(cap, a_cap, a_phase)
    t1 = np.where(cap, ta, np.where(nz, tau, 0.0))
    t2 = np.where(cap, T - td, np.where(nz, tau, T))
    t1 = np.minimum(np.maximum(t1, 0.0), T)
    t2 = np.minimum(np.maximum(t2, t1), T)
    # tm == 0: only a zero move (no displacement, no velocity change) is possible.
    ok = np.where(moving, ok, (D == 0.0) & (dv == 0.0))
    zero = np.zeros_like(a_phase)
    return (
        np.where(moving, a_phase, zero),
        np.where(moving, t1, zero),
        np.where(moving, t2, zero),
        ok,
    )


def least_accel(
    D: Array, v0: Array, v1: Array, tm: Array, A: Array, V: Array
) -> tuple[Array, Array, Array, Mask]:
    """:func:`min_kernel` with ``ok`` also requiring ``|a_phase| <= A``.

    At the limiting joint the least ``|a_phase|`` equals ``A`` up to rounding; it is clamped to
    ``A`` there (an excess beyond rounding is reported as not ok, and the caller's end-state
    check would catch any clamp that mattered).
    """
    a_phase, t1, t2, ok = min_kernel(D, v0, v1, tm, V)
    ok = ok & (np.abs(a_phase) <= A * (1.0 + 1e-10))
    clamped: Array = np.minimum(np.maximum(a_phase, -A), A)
    return clamped, t1, t2, ok


Kernel = Callable[[Array, Array, Array, Array, Array, Array], tuple[Array, Array, Array, Mask]]

KERNELS: dict[str, Kernel] = {"fixed_accel": fixed_kernel, "min_accel": least_accel}
"""The general kernel of each solve mode, ``(D, v0, v1, tm, A, V) -> (a_phase, t1, t2, ok)``."""


def bounds_kernel(D: Array, v0: Array, v1: Array, A: Array, V: Array) -> tuple[Array, Array, Array]:
    """Time-optimal duration and the blocked interval (NaN if none) under ``|a| <= A, |v| <= V``.

    The boundaries of the set of feasible durations are the bang-bang profiles: accelerate with
    ``+A`` to a peak ``vp`` then ``-A`` (or the mirror), with ``vp^2 = A D + (v0^2 + v1^2)/2``
    and ``vp >= max(v0, v1)``; a peak above ``V`` becomes a cruise at ``V``. Both roots
    ``+-sqrt(.)`` can be valid. The smallest duration is the optimum; when three are valid, the
    open interval between the two larger ones is blocked (every profile would overshoot).

    Returns ``(t_min, blocked_from, blocked_until)`` [s].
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
    blocked = finite & (hi_f - np.where(finite, lo, 0.0) > EPS * hi_f)
    return t_min, np.where(blocked, lo, np.nan), np.where(blocked, hi, np.nan)


# --------------------------------------------------------------------------- rest to rest


def rest_t_min(d_abs: Array, A: Array, V: Array) -> Array:
    """Rest-to-rest time-optimal duration [s]: ``2 sqrt(|D|/A)``, or bang-cruise-bang."""
    return np.where(d_abs * A <= V * V, 2.0 * np.sqrt(d_abs / A), d_abs / V + V / A)


def rest_fixed(D: Array, d_abs: Array, tm: float, A: Array, V: Array) -> tuple[Array, Array]:
    """Rest to rest, ``|a_phase| = A``, ``tm > 0``: ``(a_phase, t1)`` with ``t2 = tm - t1``.

    ``|D| = A t1 (tm - t1)``, so ``t1 = (tm - sqrt(tm^2 - 4|D|/A)) / 2``, written without
    cancellation as ``2|D| / (A (tm + sqrt(.)))``; ``A t1 <= V`` for every ``tm >= t_min``.
    """
    root = np.sqrt(np.maximum(tm * tm - 4.0 * d_abs / A, 0.0))
    t1 = np.minimum(2.0 * d_abs / (A * (tm + root)), V / A)
    return np.copysign(A, D) * (d_abs > 0.0), t1  # a_phase = 0 for a joint that stays put


def rest_min(D: Array, d_abs: Array, tm: float, A: Array, V: Array) -> tuple[Array, Array]:
    """Rest to rest, least ``|a_phase|``, ``tm > 0``: ``(a_phase, t1)`` with ``t2 = tm - t1``.

    The triangle ``a_phase = 4 D / tm^2``, ``t1 = tm / 2``; where its peak ``2|D|/tm`` exceeds
    ``V`` the cruise is pinned at ``V``: ``|a_phase| = V^2 / (V tm - |D|)``,
    ``t1 = tm - |D|/V``. For ``tm >= t_min`` this never exceeds ``A``; the clamp to ``+-A``
    only removes rounding at the limiting joint (the caller checks the end position, which a
    real excess would miss).
    """
    a_phase = D * (4.0 / (tm * tm))
    t1 = np.where(d_abs > 0.0, 0.5 * tm, 0.0)  # a joint that stays put: a_phase = 0, t2 = tm
    cap = d_abs > (0.5 * tm) * V
    if cap.any():
        a_phase = np.where(cap, np.copysign(V * V, D) / np.where(cap, V * tm - d_abs, 1.0), a_phase)
        t1 = np.where(cap, tm - d_abs / V, t1)
    clamped: Array = np.minimum(np.maximum(a_phase, -A), A)
    return clamped, t1


RestKernel = Callable[[Array, Array, float, Array, Array], tuple[Array, Array]]

REST_KERNELS: dict[str, RestKernel] = {"fixed_accel": rest_fixed, "min_accel": rest_min}
"""The rest-to-rest kernel of each solve mode, ``(D, |D|, tm, A, V) -> (a_phase, t1)``."""
