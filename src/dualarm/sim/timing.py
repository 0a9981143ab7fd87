"""The loop's timing: physics step, control period (a whole number of physics steps), settle."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dualarm.errors import ConfigError
from dualarm.sim.config import TimingSection

__all__ = ["Timing", "n_substeps"]


def n_substeps(control_dt_s: float, physics_dt_s: float) -> int:
    """Physics steps per control period; raises ConfigError when they do not divide."""
    if not (np.isfinite(control_dt_s) and control_dt_s > 0):
        raise ConfigError(f"control_dt_s must be > 0, got {control_dt_s!r}")
    if not (np.isfinite(physics_dt_s) and physics_dt_s > 0):
        raise ConfigError(f"physics_dt_s must be > 0, got {physics_dt_s!r}")
    ratio = control_dt_s / physics_dt_s
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ConfigError(
            f"control_dt_s = {control_dt_s} is not a whole multiple of physics_dt_s = "
            f"{physics_dt_s} (ratio {ratio:.6g})"
        )
    return n


@dataclass(frozen=True)
class Timing:
    """When the loop acts (built from ``[timing]`` by :meth:`from_section`).

    Attributes:
        physics_dt_s: MuJoCo time step [s].
        control_dt_s: control period [s], ``n_substeps`` physics steps.
        settle_s: before t = 0 the controller holds the reference's start this long [s],
            simulated but not recorded.
        n_substeps: physics steps per control period.
    """

    physics_dt_s: float
    control_dt_s: float
    settle_s: float
    n_substeps: int

    @classmethod
    def from_section(cls, section: TimingSection) -> Timing:
        """The timing a validated ``[timing]`` table describes."""
        return cls(
            physics_dt_s=float(section.physics_dt_s),
            control_dt_s=float(section.control_dt_s),
            settle_s=float(section.settle_s),
            n_substeps=section.substeps,
        )

    @property
    def settle_steps(self) -> int:
        """Control periods of the settle phase."""
        return int(round(self.settle_s / self.control_dt_s))
