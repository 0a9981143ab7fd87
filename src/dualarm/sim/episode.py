"""The :class:`Episode`: one run of a task with a controller on a plant, one step at a time.

What the loop needs of a task is :class:`LoopTask`; :func:`dualarm.sim.loop.run` drives an
episode to its end with its hooks (the module's docstring describes one control step).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import mujoco
import numpy as np
from numpy.typing import NDArray

from dualarm.control.base import Controller
from dualarm.errors import ConfigError
from dualarm.planning.base import TrajectoryBase, TrajectorySample
from dualarm.sim.config import SafetySection
from dualarm.sim.plant import Plant
from dualarm.sim.safety import SafetyLimits, SafetyMonitor
from dualarm.sim.sensing import IdealSensor, Sensor
from dualarm.sim.step import RUN, SETTLE, Step
from dualarm.sim.stop import Stop, as_stop
from dualarm.sim.timing import Timing

__all__ = ["Episode", "LoopTask"]


@runtime_checkable
class LoopTask(Protocol):
    """What the loop needs of a task (the full protocol is :class:`dualarm.tasks.Task`).

    Attributes:
        reference: the joint reference trajectory the controller tracks.
        q0: the joint configuration the run starts from [rad or m], shape (nv,).
        channels: the channels ``after_step`` returns, name -> column names.
    """

    channels: Mapping[str, tuple[str, ...]]

    @property
    def reference(self) -> TrajectoryBase:
        """The joint reference trajectory the controller tracks."""
        ...

    @property
    def q0(self) -> NDArray[np.float64]:
        """The joint configuration the run starts from [rad or m], shape (nv,)."""
        ...

    def build(self, spec: mujoco.MjSpec) -> None:
        """Add the task's parts to the plant's MuJoCo spec, before it is compiled."""
        ...

    def initialize(self, plant: Plant, rng: np.random.Generator) -> None:
        """Put the task's parts in their initial state (the robot is already at q0)."""
        ...

    def after_step(self, plant: Plant, t_s: float) -> Mapping[str, NDArray[np.float64]]:
        """The task's channels after a control step, name -> array of its columns.

        ``t_s`` is the time at the end of the step, the time the record gives this row.
        """
        ...

    def should_stop(self, plant: Plant, t_s: float) -> Stop | str | None:
        """A named reason to stop after this step (a :class:`Stop` or its name), or None."""
        ...

    def info(self) -> dict[str, Any]:
        """The task's constants for the result (JSON data), e.g. a target pose."""
        ...


class Episode:
    """One run of a task with a controller on a plant: reset, then step until done.

    Args:
        plant: the MuJoCo plant, built with the task's parts.
        controller: the controller.
        task: the task (its reference, channels and stop conditions).
        sensor: the measurement model.
        timing: physics step, control period and settle time.
        safety: safety-stop rules (None: record the events only).
        duration_s: how long to record [s]; default the reference's duration.

    Raises:
        ConfigError: the plant's timestep is not the timing's physics step, or the duration
            is not > 0.
    """

    def __init__(  # noqa: PLR0913 - the parts one episode is made of
        self,
        plant: Plant,
        controller: Controller,
        task: LoopTask,
        sensor: Sensor | IdealSensor,
        timing: Timing,
        safety: SafetyLimits | None = None,
        duration_s: float | None = None,
    ) -> None:
        if abs(plant.model.opt.timestep - timing.physics_dt_s) > 1e-12:
            raise ConfigError(
                f"timing.physics_dt_s = {timing.physics_dt_s} differs from the plant's "
                f"timestep {plant.model.opt.timestep}"
            )
        self.plant = plant
        self.controller = controller
        self.task = task
        self.sensor = sensor
        self.timing = timing
        self.safety = safety or SafetyLimits.from_section(SafetySection())
        reference = task.reference
        duration = reference.duration if duration_s is None else float(duration_s)
        if not (np.isfinite(duration) and duration > 0):
            raise ConfigError(f"duration_s must be > 0 [s], got {duration_s!r}")
        # the record covers (0, duration]: row k is the end of control period k
        self.n_steps = max(int(round(duration / timing.control_dt_s)), 1)
        # one sampling of the reference at every period boundary: step k starts at boundary k
        # (the controller's reference) and is recorded at boundary k + 1 (the record's)
        t_all = np.arange(self.n_steps + 1, dtype=np.float64) * np.float64(timing.control_dt_s)
        ref_all = reference.sample(t_all)
        self.t_grid, self.t_record = t_all[:-1], t_all[1:]
        self.ref = TrajectorySample(*(x[:-1] for x in ref_all))
        self.ref_record = TrajectorySample(*(x[1:] for x in ref_all))
        self._monitor = SafetyMonitor(
            self.safety, plant.robot.limits.a_max, timing.control_dt_s, plant.robot.joint_names
        )
        self.k = 0
        self.seed = 0
        self.safety_event: dict[str, Any] | None = None
        self._stopped = False
        self._is_reset = False

    @property
    def control_dt_s(self) -> float:
        """Control period [s]."""
        return self.timing.control_dt_s

    @property
    def n_substeps(self) -> int:
        """Physics steps per control period."""
        return self.timing.n_substeps

    @property
    def done(self) -> bool:
        """Whether the episode has ended (every step taken, or stopped)."""
        return self._stopped or self.k >= self.n_steps

    @property
    def last_t_s(self) -> float:
        """Time at the end of the last recorded step taken [s] (0 before the first)."""
        if self.k <= 0:
            return 0.0
        return float(self.t_record[min(self.k - 1, self.n_steps - 1)])

    @property
    def completed(self) -> bool:
        """Whether every step of the record was taken (no stop)."""
        return self.k >= self.n_steps and not self._stopped

    def reset(self, seed: int = 0) -> None:
        """Back to the start: new plant mass factors, noise and task state from ``seed``.

        The seed is split into three independent streams (plant, sensor noise, task), so the
        same seed always gives the same episode. The settle phase is not run here: the first
        :meth:`step` calls run it (``k < 0``).

        The plant's clock starts at ``-settle_steps * control_dt_s``: it is the record time,
        the controller's ``t`` of each step, so t = 0 is the start of the recording for the
        disturbances too (a shock or payload step ``at_s`` is a record time).
        """
        self.seed = int(seed)
        plant_seq, noise_seq, task_seq = np.random.SeedSequence(self.seed).spawn(3)
        plant, task = self.plant, self.task
        timing = self.timing
        plant.reset(
            task.q0,
            np.random.default_rng(plant_seq),
            time_s=-timing.settle_steps * timing.control_dt_s,
        )
        task.initialize(plant, np.random.default_rng(task_seq))
        self.controller.reset()
        self.sensor.reset(plant.q, plant.v, rng=np.random.default_rng(noise_seq))
        self._monitor.reset()
        self.k = -self.timing.settle_steps
        self.safety_event = None
        self._stopped = False
        self._is_reset = True

    def request_stop(self, stop: Stop) -> None:
        """Record a safety or task event (the first is kept in ``safety_event``).

        The episode ends there when its safety rules stop on events (``safety.stop``, as
        ``simulate(..., stop_on_safety=True)``); otherwise the run goes on.
        """
        if self.safety_event is None:
            self.safety_event = {
                "reason": stop.reason,
                "t": self.last_t_s,
                "joint": stop.where,
                "value": float(stop.value),
            }
        if self.safety.stop:
            self._stopped = True

    def step(self) -> Step:
        """One control period: measure, control, physics, the task's channels, the checks.

        Raises:
            ConfigError: the episode was not reset, is done, or the task's ``should_stop``
                returned something that is not a reason.
            SimulationDiverged: NaN or a joint beyond 10 v_max (from the plant).
        """
        if not self._is_reset:
            raise ConfigError("call Episode.reset(seed) before Episode.step()")
        if self.done:
            raise ConfigError(f"the episode is done ({self.k} of {self.n_steps} steps)")
        k = self.k
        ref = self.ref
        plant = self.plant
        if k < 0:
            i, t = 0, k * self.timing.control_dt_s
        else:
            i, t = k, float(self.t_grid[k])
        q_true, v_true, _ = plant.joint_views()
        q_m, v_m = self.sensor.measure(q_true, v_true)
        t0 = time.perf_counter()
        tau = self.controller.compute(t, q_m, v_m, ref.q[i], ref.v[i], ref.a[i])
        compute_s = time.perf_counter() - t0
        plant.step(tau, self.timing.n_substeps)
        self.k = k + 1
        if k < 0:
            return Step(k, t, SETTLE, q_m, v_m, tau, compute_s, {}, None)
        t_end = float(self.t_record[k])  # the task reads the state at the period's end
        channels = self.task.after_step(plant, t_end)
        stop = None
        if self.safety_event is None:
            stop = self._monitor.check(
                plant.joint_views()[2], self.controller.info.saturated
            ) or as_stop(self.task.should_stop(plant, t_end), "the task's should_stop")
            if stop is not None:
                self.request_stop(stop)
        return Step(k, t, RUN, q_m, v_m, tau, compute_s, channels, stop)
