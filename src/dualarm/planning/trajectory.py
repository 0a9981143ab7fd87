"""The synchronised three-phase trajectory: every joint's closed-form profile, one end time."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.planning.base import TrajectoryBase, TrajectorySample
from dualarm.planning.profile import ThreePhaseProfile
from dualarm.robot.limits import JointLimits

__all__ = ["Trajectory"]


@dataclass(frozen=True, eq=False)
class Trajectory(TrajectoryBase):
    """A synchronised multi-joint three-phase trajectory (paper Fig. 1, eq. 4-8).

    Every joint follows its own three-phase profile (acceleration ``+a_phase`` on ``[0, t1]``,
    cruise on ``[t1, t2]``, ``-a_phase`` on ``[t2, tm]``; ``phi`` in the paper) and all joints
    end at the same time ``tm = duration``. Build it with
    :func:`dualarm.planning.plan_synchronized`.

    Sampling convention: times before 0 give the start state (the same as ``t = 0``); times
    after ``duration`` continue with the goal velocity, ``q = q_goal + v_goal (t - tm)``,
    ``v = v_goal``, ``a = 0`` (for a rest-to-rest move: hold the goal). At a switch time the
    acceleration takes the value of the phase that starts there.

    Attributes:
        profile: the per-joint closed-form profiles, arrays of shape ``(nv,)``.
        names: joint names, length nv.
        mode: ``"min_accel"`` or ``"fixed_accel"``, how the profiles were solved.
        accel_scale: fraction of ``a_max`` the plan was allowed to use, in (0, 1].
        q_goal: requested goal position [rad or m], shape (nv,).
        v_goal: requested goal velocity [rad/s or m/s], shape (nv,).
        limits: the joint limits it was planned under (what an export checks against).
    """

    profile: ThreePhaseProfile
    names: tuple[str, ...]
    mode: str
    accel_scale: float
    q_goal: NDArray[np.float64]
    v_goal: NDArray[np.float64]
    limits: JointLimits | None = None

    @property
    def duration(self) -> float:
        """Common arrival time ``tm`` [s]."""
        tm = self.profile.tm
        return float(tm.flat[0]) if tm.size else 0.0

    @property
    def q_start(self) -> NDArray[np.float64]:
        """Start position [rad or m], shape (nv,)."""
        return self.profile.q_start

    @property
    def v_start(self) -> NDArray[np.float64]:
        """Start velocity [rad/s or m/s], shape (nv,)."""
        return self.profile.v_start

    @property
    def a_phase(self) -> NDArray[np.float64]:
        """Signed acceleration of phase 1 per joint [rad/s^2]; 0 for a pure cruise.

        ``phi`` in the paper; phase 3 uses ``-a_phase``.
        """
        return self.profile.a_phase

    @property
    def switch_times(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(t1, t2)`` [s], each of shape (nv,): end of phase 1 and start of phase 3."""
        return self.profile.t1, self.profile.t2

    @property
    def cruise_velocity(self) -> NDArray[np.float64]:
        """Velocity on ``[t1, t2]`` [rad/s], shape (nv,)."""
        return self.profile.cruise_velocity

    def position_extrema(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Exact lowest and highest position [rad] per joint over ``[0, duration]``."""
        return self.profile.position_extrema()

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Reference ``(q, v, a)`` at time(s) ``t`` [s].

        Args:
            t: a float, or an array of times of any shape (typically ``(T,)``).

        Returns:
            ``TrajectorySample`` with arrays of shape ``t.shape + (nv,)``.
        """
        return self.profile.sample(t)
