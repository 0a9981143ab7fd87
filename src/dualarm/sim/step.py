"""The :class:`Step` the hooks see after each control step, and its two phases."""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from dualarm.sim.stop import Stop

__all__ = ["RUN", "SETTLE", "Step"]

SETTLE = "settle"
"""``Step.phase`` before t = 0: simulated, not recorded."""
RUN = "run"
"""``Step.phase`` of the recorded steps."""


class Step(NamedTuple):
    """One control step, as the hooks see it.

    Attributes:
        k: index of the step in the record (negative during the settle phase).
        t_s: time of the step [s] (the reference's time; negative while settling).
        phase: "settle" (not recorded) or "run".
        q_meas, v_meas: what the controller saw [rad, rad/s].
        tau: the commanded torques [N m].
        compute_s: wall time of the controller call [s].
        channels: the task's channels after the step (empty while settling).
        stop: the stop condition this step raised, or None.
    """

    k: int
    t_s: float
    phase: str
    q_meas: NDArray[np.float64]
    v_meas: NDArray[np.float64]
    tau: NDArray[np.float64]
    compute_s: float
    channels: Mapping[str, NDArray[np.float64]]
    stop: Stop | None
