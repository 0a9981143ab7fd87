"""The generic safety stops: executed acceleration far beyond a_max, and long torque saturation.

A task adds its own (a grip that would slip, a dropped object) through ``should_stop``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dualarm.sim.config import SafetySection
from dualarm.sim.stop import Stop

__all__ = ["SafetyLimits", "SafetyMonitor"]


@dataclass(frozen=True)
class SafetyLimits:
    """When a run counts as a safety stop (built from ``[safety]`` by :meth:`from_section`).

    Attributes:
        accel_stop_ratio: an executed |a| above this times a_max [-].
        torque_saturation_stop_s: a joint's torque saturated for longer than this [s].
        stop: end the run at the first safety event (else only record it).
    """

    accel_stop_ratio: float
    torque_saturation_stop_s: float
    stop: bool = False

    @classmethod
    def from_section(cls, section: SafetySection, stop: bool = False) -> SafetyLimits:
        """The limits of a validated ``[safety]`` table; ``stop`` ends a run at the first."""
        return cls(
            accel_stop_ratio=float(section.accel_stop_ratio),
            torque_saturation_stop_s=float(section.torque_saturation_stop_s),
            stop=bool(stop),
        )


class SafetyMonitor:
    """Checks one control step's executed accelerations and saturation against the limits.

    Args:
        limits: the safety limits.
        a_max: per-joint acceleration limit [rad/s^2], shape (nv,).
        control_dt_s: control period [s] (saturation is counted in periods).
        joint_names: names for the events.
    """

    def __init__(
        self,
        limits: SafetyLimits,
        a_max: NDArray[np.float64],
        control_dt_s: float,
        joint_names: tuple[str, ...],
    ) -> None:
        self.limits = limits
        self._a_stop = limits.accel_stop_ratio * np.asarray(a_max, dtype=float)
        self._sat_steps = int(np.ceil(limits.torque_saturation_stop_s / control_dt_s))
        self._names = joint_names
        self._sat_run = np.zeros(len(joint_names), dtype=int)
        self._counting = False

    def reset(self) -> None:
        """Forget the saturation run lengths."""
        self._sat_run[:] = 0
        self._counting = False

    def check(self, a: NDArray[np.float64], saturated: NDArray[np.bool_]) -> Stop | None:
        """The first safety event of this step (acceleration, then saturation), or None.

        Args:
            a: executed joint accelerations of the step [rad/s^2] (true, from the plant).
            saturated: which joints' commanded torque was clipped at tau_max.
        """
        over = np.abs(a) > self._a_stop
        if over.any():
            i = int(np.flatnonzero(over)[0])
            return Stop("acceleration", self._names[i], float(a[i]))
        run = self._sat_run
        if not saturated.any():
            if self._counting:
                run[:] = 0
                self._counting = False
            return None
        self._counting = True
        run[:] = np.where(saturated, run + 1, 0)
        long = run > self._sat_steps
        if long.any():
            i = int(np.flatnonzero(long)[0])
            return Stop("torque_saturation", self._names[i], 0.0)
        return None
