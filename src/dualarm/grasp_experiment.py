"""One friction-grasp run, for experiments: metrics and the squeeze and slip traces.

:func:`run_friction_grasp` runs a scenario with ``task.grasp.mode = "friction"`` and one
controller, with the internal-force layer "auto" (on), forced on or off, and returns what a
comparison of the grasp needs (docs/grasp.md's tables come from it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm.run import simulate
from dualarm.sim.result import SimResult
from dualarm.tasks.handling_metrics import internal_force_series_n, slip_series_mm
from dualarm.tasks.scenario import Scenario, load_scenario

__all__ = ["GraspRun", "run_friction_grasp"]


@dataclass(frozen=True, eq=False)
class GraspRun:
    """A friction-grasp run's figures.

    Attributes:
        metrics: every metric of the run (the joint metrics and the handling task's, with
            ``slip_max_mm``, ``box_dropped``, ``internal_force_error_rms_n``,
            ``squeeze_setpoint_n``, ``friction_margin_min``).
        t_s: record times [s], (T,).
        squeeze_n: the squeeze through the box at each step [N], (T,).
        setpoint_n: the squeeze set-point [N].
        slip_mm: each pad's slip over the box at each step [mm], (T, 2).
        safety_stop: the first safety event (reason, time, where, value) or None.
        result: the full :class:`SimResult`.
    """

    metrics: dict[str, float]
    t_s: NDArray[np.float64]
    squeeze_n: NDArray[np.float64]
    setpoint_n: float
    slip_mm: NDArray[np.float64]
    safety_stop: dict[str, Any] | None
    result: SimResult


def run_friction_grasp(  # noqa: PLR0913 - the documented keywords of one run
    scenario: Scenario | str | Path,
    controller: str = "composite",
    internal_force: bool | str = "auto",
    seed: int = 0,
    overrides: Mapping[str, Any] | None = None,
    controller_params: Mapping[str, Any] | None = None,
) -> GraspRun:
    """Run ``scenario`` with the friction grasp and ``controller``; return its figures.

    Args:
        scenario: a Scenario, a shipped name or a TOML path.
        controller: a registered controller name.
        internal_force: the layer: "auto" (on, the grasp being friction), True or False.
        seed: the run's seed.
        overrides: more dotted-key overrides (``task.grasp.mode`` is set to "friction").
        controller_params: parameters on top of the scenario's.
    """
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    scn = scn.with_overrides({"task.grasp.mode": "friction", **(overrides or {})})
    params = {**(controller_params or {}), "internal_force": internal_force}
    res = simulate(scn, controller=controller, seed=seed, controller_params=params)
    return GraspRun(
        metrics=dict(res.metrics),
        t_s=np.asarray(res.t),
        squeeze_n=internal_force_series_n(res),
        setpoint_n=float(res.metrics["squeeze_setpoint_n"]),
        slip_mm=slip_series_mm(res),
        safety_stop=res.info.get("safety_stop"),
        result=res,
    )
