"""``simulate``: scenario -> plant and controller -> closed loop -> SimResult with metrics."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dualarm.control.base import Controller
from dualarm.control.registry import make_controller
from dualarm.errors import ConfigError
from dualarm.metrics import compute_all
from dualarm.sim.loop import SafetyLimits, n_substeps, run_closed_loop
from dualarm.sim.plant import Plant, Vibration
from dualarm.sim.result import SimResult
from dualarm.sim.sensing import Sensor

if TYPE_CHECKING:
    from dualarm.tasks.handling import HandlingTask
    from dualarm.tasks.scenario import Scenario

__all__ = ["RunSetup", "build_plant", "prepare_run", "simulate"]


def _scenario(scenario: Scenario | str | Path) -> Scenario:
    from dualarm.tasks.scenario import Scenario, load_scenario

    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def build_plant(scenario: Scenario, task: HandlingTask, rng: np.random.Generator) -> Plant:
    """The MuJoCo plant a scenario describes (mass factors drawn from ``rng``)."""
    vib = scenario.disturbance.vibration
    mismatch = scenario.mismatch
    return Plant(
        task.robot,
        task.box,
        task.grasp_left,
        task.grasp_right,
        task.q0,
        physics_dt_s=scenario.timing.physics_dt_s,
        viscous_damping_nms=mismatch.viscous_damping_nms,
        coulomb_friction_nm=mismatch.coulomb_friction_nm,
        mass_scale_range=(float(mismatch.mass_scale_range[0]), float(mismatch.mass_scale_range[1])),
        seed=rng,
        vibration=Vibration(
            vib.amplitude_mps2,
            vib.frequency_hz,
            tuple(float(x) for x in vib.direction)[:3],  # type: ignore[arg-type]
        ),
    )


@dataclass(frozen=True, eq=False)
class RunSetup:
    """Everything one run needs, built from a scenario: ready for :func:`run_closed_loop`."""

    scenario: Scenario
    task: HandlingTask
    plant: Plant
    controller: Controller
    sensor: Sensor
    safety: SafetyLimits

    def settle_s(self) -> float:
        """How long the controller holds the start pose before t = 0 [s]."""
        return float(self.scenario.timing.settle_s)


def prepare_run(
    scenario: Scenario | str | Path,
    controller: str = "composite",
    seed: int = 0,
    controller_params: Mapping[str, Any] | None = None,
    task: HandlingTask | None = None,
    stop_on_safety: bool = False,
    model: str = "nominal",
) -> RunSetup:
    """Build the plant, controller, sensor and safety rules of one run (see :func:`simulate`)."""
    from dualarm.tasks.handling import build_handling_task, controller_model

    scn = _scenario(scenario)
    task = task or build_handling_task(scn)
    timing = scn.timing
    n_substeps(timing.control_dt_s, timing.physics_dt_s)
    plant_seq, noise_seq = np.random.SeedSequence(int(seed)).spawn(2)
    plant = build_plant(scn, task, np.random.default_rng(plant_seq))
    params = dict(scn.controller_params(controller))
    params.update(controller_params or {})
    belief = controller_model(task, scn.mismatch.payload_known)
    if model == "fuzzy":
        from dualarm.control.registry import fit_fuzzy_model

        span = task.trajectory.sample(np.linspace(0.0, task.trajectory.duration, 400)).q
        belief = fit_fuzzy_model(task.robot, belief, span.min(axis=0) - 0.2, span.max(axis=0) + 0.2)
    elif model != "nominal":
        raise ConfigError(f"unknown model {model!r}; valid: nominal, fuzzy")
    ctrl = make_controller(controller, task.robot, timing.control_dt_s, model=belief, **params)
    sensing = scn.sensing
    sensor = Sensor(
        task.robot.nv,
        timing.control_dt_s,
        sensing.encoder_noise_rad,
        sensing.velocity_filter_hz,
        sensing.delay_steps,
        np.random.default_rng(noise_seq),
    )
    sf = scn.safety
    safety = SafetyLimits(sf.accel_stop_ratio, sf.torque_saturation_stop_s,
                          sf.grip_force_limit_n, stop=stop_on_safety)  # fmt: skip
    return RunSetup(scn, task, plant, ctrl, sensor, safety)


def simulate(
    scenario: Scenario | str | Path,
    controller: str = "composite",
    seed: int = 0,
    controller_params: Mapping[str, Any] | None = None,
    task: HandlingTask | None = None,
    stop_on_safety: bool = False,
    progress: Callable[[int, int], None] | None = None,
    model: str = "nominal",
) -> SimResult:
    """Run one scenario with one controller and return the result with its metrics.

    Args:
        scenario: a :class:`Scenario`, a shipped scenario name or a TOML path.
        controller: a registered controller name.
        seed: seeds the plant's mass factors and the encoder noise.
        controller_params: parameters on top of the scenario's ``[controllers.NAME]`` table.
        task: a prebuilt :class:`HandlingTask` for this scenario (skips IK and planning).
        stop_on_safety: end the run at the first safety-stop condition.
        progress: called as progress(step, n_steps).
        model: the controller's dynamics: "nominal" (Pinocchio) or "fuzzy" (a
            FuzzyDynamics fitted to it over the task's joint range +- 0.2 rad).
    """
    run = prepare_run(scenario, controller, seed, controller_params, task, stop_on_safety, model)
    timing = run.scenario.timing
    res = run_closed_loop(
        run.plant,
        run.controller,
        run.task.trajectory,
        run.sensor,
        timing.control_dt_s,
        timing.physics_dt_s,
        safety=run.safety,
        box_target=run.task.box_target,
        scenario=run.scenario.to_dict(),
        seed=seed,
        progress=progress,
        settle_s=run.settle_s(),
    )
    return res.with_metrics(compute_all(res))
