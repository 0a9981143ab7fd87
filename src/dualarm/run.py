"""``prepare_run`` and ``simulate``: scenario -> task + plant + controller + sensor -> Episode.

The one place that composes the layers: :mod:`dualarm.sim` knows no task, :mod:`dualarm.tasks`
builds no controller, :mod:`dualarm.control` sees no plant. Here a scenario becomes a task (its
reference and its parts of the world), a plant built with those parts, the controller with the
model the scenario says it believes in, the sensor and the safety rules, joined in one
:class:`~dualarm.sim.loop.Episode`; :func:`simulate` runs it and adds the metrics.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dualarm.control.base import Controller
from dualarm.control.internal_force import (
    GraspFrames,
    InternalForceLayer,
    InternalForceParams,
    SiteWrenches,
    WrenchSource,
    resolve_internal_force,
)
from dualarm.control.registry import fit_fuzzy_model, make_controller
from dualarm.control.rigid_grasp import RigidGraspLayer
from dualarm.control.wrench_observer import MomentumObserver
from dualarm.dynamics import Dynamics, DynamicsModel
from dualarm.errors import ConfigError
from dualarm.metrics import compute_all
from dualarm.scenario import Scenario, load_scenario, read_gains
from dualarm.sim.disturbance import Disturbance
from dualarm.sim.loop import Episode, Hook, run
from dualarm.sim.plant import Plant
from dualarm.sim.result import SimResult
from dualarm.sim.safety import SafetyLimits
from dualarm.sim.sensing import ForceTorqueSensor, IdealSensor, Sensor
from dualarm.sim.timing import Timing
from dualarm.tasks.base import HeldObject, Task
from dualarm.tasks.grasp import FrictionGrasp, pad_sensor
from dualarm.tasks.registry import build_task

__all__ = ["MODELS", "RunSetup", "build_plant", "prepare_run", "simulate"]

MODELS = ("nominal", "fuzzy")
"""What the controller's dynamics may be: Pinocchio on the description, or fitted fuzzy."""

FUZZY_MARGIN_RAD = 0.2  # the fuzzy model is fitted over the task's joint range +- this
OBSERVER_BANDWIDTH_RAD_S = 50.0  # the sensorless wrench observer's gain
FT_SEED_OFFSET = 7919  # the F/T noise stream: seed + this (independent of the encoders')


def _scenario(scenario: Scenario | str | Path) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def build_plant(scenario: Scenario, task: Task) -> Plant:
    """The MuJoCo plant a scenario describes, with the task's parts in its world."""
    return Plant(
        task.robot,
        scenario.timing.physics_dt_s,
        scenario.mismatch,
        disturbance=Disturbance.from_section(scenario.disturbance),
        world=task,
    )


@dataclass(frozen=True, eq=False)
class RunSetup:
    """Everything one run needs, built from a scenario: its :class:`Episode`, ready to run.

    Attributes:
        scenario: the resolved scenario.
        task: the task (reference, world parts, channels, metrics).
        episode: the plant, controller, sensor, timing and safety rules, joined.
        seed: the run's seed (:meth:`Episode.reset`).
    """

    scenario: Scenario
    task: Task
    episode: Episode
    seed: int

    @property
    def plant(self) -> Plant:
        """The MuJoCo plant."""
        return self.episode.plant

    @property
    def controller(self) -> Controller:
        """The controller."""
        return self.episode.controller

    @property
    def sensor(self) -> Sensor | IdealSensor:
        """The measurement model."""
        return self.episode.sensor

    @property
    def safety(self) -> SafetyLimits:
        """The safety-stop rules."""
        return self.episode.safety

    def settle_s(self) -> float:
        """How long the controller holds the start pose before t = 0 [s]."""
        return self.episode.timing.settle_s


def _controller_model(scn: Scenario, task: Task, model: str) -> DynamicsModel:
    """The dynamics the controller believes in (``model`` is "nominal" or "fuzzy")."""
    if model not in MODELS:
        raise ConfigError(f"unknown model {model!r}; valid: {', '.join(MODELS)}")
    belief: DynamicsModel = task.controller_model(scn.mismatch.payload_known)
    if model == "fuzzy":
        ref = task.reference
        span = ref.sample(np.linspace(0.0, ref.duration, 400)).q
        belief = fit_fuzzy_model(
            task.robot,
            belief,
            span.min(axis=0) - FUZZY_MARGIN_RAD,
            span.max(axis=0) + FUZZY_MARGIN_RAD,
        )
    return belief


def _task_gains(task: Task, controller: str) -> dict[str, Any]:
    """Gains the task derives for its robot (:meth:`Task.controller_gains`), or {}.

    The task names its robot's gains file (:attr:`Task.gains_path`, or None); read here with
    its controller tables checked, its ``controller_gains(controller, gains_file)`` picks the
    table or falls back to the controller's defaults. The scenario's ``[controllers.NAME]``
    keys and the call's ``controller_params`` go over them, key by key.
    """
    path = task.gains_path
    return dict(task.controller_gains(controller, read_gains(path) if path is not None else None))


def prepare_run(  # noqa: PLR0913 - the documented keywords of one run
    scenario: Scenario | str | Path,
    controller: str = "composite",
    seed: int = 0,
    controller_params: Mapping[str, Any] | None = None,
    task: Task | None = None,
    stop_on_safety: bool = False,
    model: str = "nominal",
) -> RunSetup:
    """Build the task, plant, controller, sensor and safety rules of one run, as an Episode.

    See :func:`simulate` for the arguments.

    Raises:
        ConfigError: a seed that is not a whole number >= 0, controller parameters that are
            not a mapping, and every error of the scenario, controller and task.
    """
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed must be a whole number >= 0, got {seed!r}")
    if controller_params is not None and not isinstance(controller_params, Mapping):
        raise ConfigError(
            f"controller_params must be a mapping of parameter names to values, got "
            f"{controller_params!r}"
        )
    scn = _scenario(scenario)
    timing = Timing.from_section(scn.timing)
    task = task or build_task(scn)
    params = _task_gains(task, controller)
    params.update(scn.controller_params(controller))
    params.update(controller_params or {})
    held = task.held_object()
    friction = held.friction if held is not None else None
    regulate = resolve_internal_force(params.pop("internal_force", "auto"), friction is not None)
    belief = _controller_model(scn, task, model)
    ctrl = make_controller(controller, task.robot, timing.control_dt_s, model=belief, **params)
    sensor = Sensor.from_section(
        scn.sensing, task.robot.nv, timing.control_dt_s, np.random.default_rng(int(seed))
    )
    plant = build_plant(scn, task)
    if regulate and held is not None and held.friction is not None:
        ctrl = _with_internal_force(ctrl, task, held, held.friction, plant, timing, int(seed))
    if held is not None and held.velocity_projection_from_s is not None:
        ctrl = RigidGraspLayer(ctrl, Dynamics(task.robot), held.velocity_projection_from_s)
    episode = Episode(
        plant,
        ctrl,
        task,
        sensor,
        timing,
        SafetyLimits.from_section(scn.safety, stop=stop_on_safety),
    )
    return RunSetup(scn, task, episode, int(seed))


def _with_internal_force(  # noqa: PLR0913 - what the layer is composed from
    ctrl: Controller,
    task: Task,
    held: HeldObject,
    friction: FrictionGrasp,
    plant: Plant,
    timing: Timing,
    seed: int,
) -> InternalForceLayer:
    """The controller wrapped in the internal-force layer, with the grasp's sensing.

    ``task.grasp.sensing = "ft"``: the plant's wrist F/T sensors with the grasp's noise and
    filter, the whole internal wrench regulated; ``"sensorless"``: a momentum observer on the
    robot's Pinocchio model, the squeeze alone regulated (the estimate's other internal
    components carry the model's errors: regulating them dropped the box).
    """
    dyn = Dynamics(task.robot)
    section = friction.section
    source: WrenchSource
    if section.sensing == "ft":
        ft = ForceTorqueSensor(
            plant.model,
            plant.data,
            tuple((pad_sensor(s, "force"), pad_sensor(s, "torque")) for s in ("left", "right")),
            section.ft_noise_n,
            section.ft_noise_nm,
            section.ft_filter_hz,
            timing.control_dt_s,
            seed=seed + FT_SEED_OFFSET,
        )
        source = SiteWrenches(ft.measure, ft.reset, dyn)
    else:
        source = MomentumObserver(dyn, timing.control_dt_s, OBSERVER_BANDWIDTH_RAD_S)
    frames = GraspFrames(
        grasp_left=np.asarray(held.grasp["left"], dtype=float),
        com_object_m=np.asarray(held.box.com_offset_m, dtype=float),
        share_left=float(friction.share["left"]),
        squeeze_n=float(friction.squeeze_n),
        stiffness_n_per_m=(
            float(friction.stiffness_n_per_m["left"]),
            float(friction.stiffness_n_per_m["right"]),
        ),
    )
    # the sensorless estimate's shear and twists carry the model's errors: squeeze only
    params = InternalForceParams(full_internal=section.sensing == "ft")
    return InternalForceLayer(ctrl, frames, source, dyn, params)


def simulate(  # noqa: PLR0913 - the documented keywords of one run
    scenario: Scenario | str | Path,
    controller: str = "composite",
    seed: int = 0,
    controller_params: Mapping[str, Any] | None = None,
    task: Task | None = None,
    stop_on_safety: bool = False,
    model: str = "nominal",
    hooks: Iterable[Hook] = (),
) -> SimResult:
    """Run one scenario with one controller and return the result with its metrics.

    Args:
        scenario: a :class:`Scenario`, a shipped scenario name or a TOML path.
        controller: a registered controller name.
        seed: seeds the plant's mass factors, the encoder noise and the task's randomness.
        controller_params: parameters on top of the scenario's ``[controllers.NAME]`` table.
        task: a prebuilt task for this scenario (skips IK and planning).
        stop_on_safety: end the run at the first safety-stop condition.
        model: the controller's dynamics: "nominal" (Pinocchio) or "fuzzy" (a
            FuzzyDynamics fitted to it over the task's joint range +- 0.2 rad).
        hooks: loop hooks (:class:`~dualarm.sim.loop.Hook`), e.g. a
            :class:`~dualarm.sim.loop.ProgressHook`, a video recorder or a probe.

    Returns:
        The :class:`SimResult`, its metrics the joint metrics plus the task's own.
    """
    setup = prepare_run(scenario, controller, seed, controller_params, task, stop_on_safety, model)
    res = run(setup.episode, hooks, seed=setup.seed, scenario=setup.scenario.to_dict())
    return res.with_metrics({**compute_all(res), **setup.task.metrics(res)})
