"""The three-phase profile type (paper Fig. 1, eq. 4-8): fields, end state, sampling, extrema.

A joint starts at position ``q_start`` [rad] (``phi_0`` in the paper) with velocity
``v_start`` [rad/s] (``delta_0``) and follows

- phase 1, ``0 <= t < t1``: acceleration ``+a_phase`` [rad/s^2] (eq. 4; ``phi`` in the paper),
- phase 2, ``t1 <= t < t2``: cruise at ``v_start + a_phase t1`` (eq. 5),
- phase 3, ``t2 <= t < tm``: acceleration ``-a_phase`` (eq. 6),

and arrives at ``q_end`` (eq. 7; ``phi_m``) with velocity
``v_end = a_phase (t1 + t2 - tm) + v_start`` (eq. 8; ``delta_m``). ``a_phase`` is signed: a
negative one is the paper's decelerate-cruise-accelerate.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.errors import ConfigError
from dualarm.planning.base import TrajectorySample
from dualarm.planning.checks import broadcast, finite_array, first_true

__all__ = ["FIELDS", "ThreePhaseProfile"]

Array = NDArray[np.float64]

FIELDS = ("q_start", "v_start", "a_phase", "t1", "t2", "tm")
"""The fields of :class:`ThreePhaseProfile`, in constructor order."""


def _coefficients(
    q_start: Array, v_start: Array, a_phase: Array, t1: Array, t2: Array, tm: Array
) -> tuple[Array, Array, Array]:
    """Per-phase coefficients of the position ``q = c0 + c1 t + c2 t^2``, read off eq. 4-6.

    Returns three arrays of shape ``shape + (4,)``: phase 1, cruise, phase 3, and after ``tm``
    (``q = q_end + v_end (t - tm)``, with ``q_end`` from eq. 7 and ``v_end`` from eq. 8).
    """
    half = 0.5 * a_phase
    vc = v_start + a_phase * t1  # eq. 5 velocity
    c1_3 = vc + a_phase * t2  # eq. 6: a t1 + v_start + a t2 (the -a t term sits in c2)
    c0_2 = q_start - half * t1 * t1  # eq. 5: q_start - a t1^2 / 2
    c0_3 = c0_2 - half * t2 * t2  # eq. 6: q_start - a (t1^2 + t2^2) / 2
    v_end = c1_3 - a_phase * tm  # eq. 8
    q_end = c0_3 + (c1_3 - half * tm) * tm  # eq. 7
    zero = np.zeros_like(half)
    c0 = np.stack((q_start + zero, c0_2, c0_3, q_end - v_end * tm), axis=-1)
    c1 = np.stack((v_start + zero, vc, c1_3, v_end), axis=-1)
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
    q_start: Array, v_start: Array, a_phase: Array, t1: Array, t2: Array, tm: Array
) -> tuple[Array, Array]:
    """Exact min and max position over ``[0, tm]``.

    Candidates: both ends, and where the velocity crosses zero inside a ramp. In phase 1 that
    happens iff ``v_start`` and the cruise velocity ``vc`` differ in sign, at
    ``q = q_start - v_start^2 / (2 a_phase)``; in phase 3 iff ``vc`` and ``v_end`` differ in
    sign, at ``q = q_end + v_end^2 / (2 a_phase)`` (from ``v^2 - v_0^2 = 2 a dq`` on a ramp).
    """
    nz = a_phase != 0.0
    a_safe = np.where(nz, a_phase, 1.0)
    vc = v_start + a_phase * t1
    v_end = vc - a_phase * (tm - t2)
    q_end = (
        q_start
        - 0.5 * a_phase * (t1 * t1 + t2 * t2 + tm * tm)
        + v_start * tm
        + a_phase * (t1 + t2) * tm
    )
    q1 = np.where(nz & (v_start * vc <= 0.0), q_start - 0.5 * v_start * v_start / a_safe, q_start)
    q3 = np.where(nz & (vc * v_end <= 0.0), q_end + 0.5 * v_end * v_end / a_safe, q_end)
    lo = np.minimum(np.minimum(q_start, q_end), np.minimum(q1, q3))
    hi = np.maximum(np.maximum(q_start, q_end), np.maximum(q1, q3))
    return lo, hi


def _check_switch_order(t1: Array, t2: Array, tm: Array) -> None:
    """ConfigError unless ``0 <= t1 <= t2 <= tm`` everywhere, naming the first violation."""
    order = (("start", np.zeros_like(t1), "t1", t1), ("t1", t1, "t2", t2), ("t2", t2, "tm", tm))
    for lo_name, lo, hi_name, hi in order:
        i = first_true(lo > hi)
        if i is not None:
            raise ConfigError(
                f"switch times must satisfy 0 <= t1 <= t2 <= tm; {lo_name}={lo.flat[i]:g} s "
                f"exceeds {hi_name}={hi.flat[i]:g} s"
            )


@dataclass(frozen=True, eq=False)
class ThreePhaseProfile:
    """Closed-form three-phase profile(s) of one joint or of many joints at once.

    All fields are arrays of one common shape (``()`` for one joint, ``(nv,)`` for one profile
    per joint); :meth:`sample` returns arrays of shape ``t.shape + shape``.

    Sampling convention: ``t < 0`` gives the state at ``t = 0``; ``t >= tm`` continues with the
    end velocity, ``q = q_end + v_end (t - tm)``, ``v = v_end``, ``a = 0`` (profiles made
    by the planners continue from the requested goal state itself, which eq. 7-8 meet to
    rounding, so a held goal never drifts). At a switch time the acceleration is that of the
    phase starting there (right-continuous).

    Attributes:
        q_start: start position [rad or m] (``phi_0`` in the paper).
        v_start: start velocity [rad/s or m/s] (``delta_0``).
        a_phase: signed acceleration of phase 1 [rad/s^2 or m/s^2] (``phi``); phase 3 uses
            ``-a_phase``.
        t1: end of phase 1 [s], ``0 <= t1``.
        t2: start of phase 3 [s], ``t1 <= t2``.
        tm: end of the motion [s], ``t2 <= tm``.
    """

    q_start: Array
    v_start: Array
    a_phase: Array
    t1: Array
    t2: Array
    tm: Array

    def __post_init__(self) -> None:
        named = {key: finite_array(getattr(self, key), key) for key in FIELDS}
        arrays = [np.array(a) for a in broadcast(named, "profile fields")]
        _check_switch_order(*arrays[3:])
        for key, arr in zip(FIELDS, arrays):
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)

    @classmethod
    def _unchecked(
        cls,
        fields: tuple[Array, Array, Array, Array, Array, Array],
        goal: tuple[Array, Array] | None = None,
    ) -> ThreePhaseProfile:
        """Build from arrays of one shape that the solvers already made consistent (no checks).

        Args:
            fields: ``(q_start, v_start, a_phase, t1, t2, tm)``, as in :data:`FIELDS`.
            goal: ``(q_goal, v_goal)``, when given, the requested goal state; sampling after
                ``tm`` then continues from it exactly instead of from eq. 7-8 (which agree
                with it up to rounding, checked by the planners), so a held goal does not drift.
        """
        self = object.__new__(cls)
        for key, arr in zip(FIELDS, fields):
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        object.__setattr__(self, "_goal", goal)
        return self

    @property
    def shape(self) -> tuple[int, ...]:
        """Common shape of the fields (``()`` or ``(nv,)``)."""
        return tuple(self.a_phase.shape)

    @property
    def cruise_velocity(self) -> Array:
        """Velocity on ``[t1, t2]``, ``v_start + a_phase t1`` [rad/s] (eq. 5)."""
        return self.v_start + self.a_phase * self.t1

    @cached_property
    def v_end(self) -> Array:
        """End velocity ``a t1 - a tm + a t2 + v_start`` [rad/s], ``a = a_phase`` (eq. 8)."""
        a = self.a_phase
        return a * self.t1 - a * self.tm + a * self.t2 + self.v_start

    @cached_property
    def q_end(self) -> Array:
        """End position [rad] (eq. 7)."""
        a, t1, t2, tm = self.a_phase, self.t1, self.t2, self.tm
        return (
            self.q_start
            - 0.5 * a * (t1 * t1 + t2 * t2 + tm * tm)
            + self.v_start * tm
            + a * t1 * tm
            + a * t2 * tm
        )

    @property
    def peak_velocity(self) -> Array:
        """Largest ``|v|`` over ``[0, tm]`` [rad/s] (v is piecewise linear: ends and cruise)."""
        return np.maximum(
            np.maximum(np.abs(self.v_start), np.abs(self.cruise_velocity)), np.abs(self.v_end)
        )

    @property
    def peak_acceleration(self) -> Array:
        """Largest ``|a|`` over ``[0, tm]`` [rad/s^2] (0 when both ramps are empty)."""
        ramps = (self.t1 > 0.0) | (self.t2 < self.tm)
        return np.where(ramps, np.abs(self.a_phase), 0.0)

    def position_extrema(self) -> tuple[Array, Array]:
        """Exact lowest and highest position [rad] over ``[0, tm]``.

        The candidates are both ends and the instants where the velocity crosses zero inside
        phase 1 or phase 3 (overshoot caused by a boundary velocity pointing away), evaluated
        in closed form.
        """
        return _position_extrema(*(getattr(self, key) for key in FIELDS))

    @cached_property
    def _table(self) -> tuple[Array, Array, Array, Array, Array, Array]:
        """Flat switch times ``(t1, t2, tm)`` and flat coefficient tables ``(c0, c1, c2)``."""
        q_start, v_start, a_phase, t1, t2, tm = (np.ravel(getattr(self, key)) for key in FIELDS)
        c0, c1, c2 = _coefficients(q_start, v_start, a_phase, t1, t2, tm)
        goal = getattr(self, "_goal", None)
        if goal is not None:  # continue after tm from the exact requested goal state
            q_goal, v_goal = (np.ravel(x) for x in goal)
            c0[..., 3] = q_goal - v_goal * tm
            c1[..., 3] = v_goal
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
