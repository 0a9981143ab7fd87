"""Simulation benchmark: one closed-loop control step against the work it must do.

A probe :class:`~dualarm.sim.loop.Hook` timestamps every control step of a run (wall clock
and CPU time), so the time of one step is the time between consecutive ``on_step`` calls:
sensing, the controller, ``n_substeps`` physics steps, the task's channels, the safety checks,
the recorder and the hooks. It is compared with what it cannot avoid, measured in the same
run: the physics of the same control period alone (the run's recorded torques replayed with
``n_substeps`` bare ``mujoco.mj_step`` calls each on a copy of the plant, from its state at
the first recorded step: :meth:`StepProbe.replay`) plus the controller's own compute time
(``SimResult.compute_time_s``). The ratio is the loop's overhead factor; target <= 1.5.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from dualarm.bench.controllers import ADAPTED, CONTROLLER_CASES
from dualarm.bench.timing import check_count, stats_us, timed_cpu_us
from dualarm.errors import ConfigError
from dualarm.run import simulate
from dualarm.scenario import Scenario, load_scenario
from dualarm.sim.disturbance import Vibration
from dualarm.sim.loop import Episode, Hook, Step
from dualarm.tasks.handling import HandlingSection
from dualarm.tasks.registry import build_task

__all__ = [
    "OVERHEAD_CASES",
    "SIMULATION_CASES",
    "StepProbe",
    "bench_simulation",
    "short_run_overrides",
    "tiny_run_overrides",
]

SIMULATION_CASES = tuple(case for case in CONTROLLER_CASES if case[1] != ADAPTED)
"""(controller, model) pairs whose closed loop :func:`bench_simulation` times."""

OVERHEAD_CASES = (("pid", "nominal"), ("composite", "nominal"))
"""The cases whose step / (physics + control) ratio has a target."""


def _load(scenario: Scenario | str | Path) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def _handling(scn: Scenario) -> HandlingSection:
    """The scenario's ``[task]`` table, which must be a handling task (box waypoints)."""
    if not isinstance(scn.task, HandlingSection):
        raise ConfigError(
            f"scenario {scn.name!r} has a {scn.task.kind!r} task: the shortened runs of the "
            "simulation benchmark need a handling task (box waypoints)"
        )
    return scn.task


def short_run_overrides(
    scenario: Scenario | str | Path,
    n_segments: int = 1,
    settle_s: float | None = None,
    first_dwell_s: float | None = None,
) -> dict[str, Any]:
    """Scenario overrides that keep only the start of the task: its first ``n_segments`` moves.

    The waypoints, segment durations and dwells up to the end of segment ``n_segments`` are
    kept unchanged (no rest after it), so the shortened run is the first
    ``dwell_0 + T_1 + ... + T_n`` seconds of the full one; for paper-nominal with one segment,
    the first 5 s (1 s rest, the 4 s lift).

    Args:
        scenario: the scenario (its own waypoints and timing are read).
        n_segments: moves to keep, 1 .. len(waypoints) - 1.
        settle_s: also override ``timing.settle_s`` [s] (None: keep it).
        first_dwell_s: also shorten the rest before the first move [s] (None: keep it).

    Raises:
        ConfigError: not a handling task, ``n_segments`` out of range, or the scenario's
            segments have no fixed durations (then the run length is only known after
            planning).
    """
    scn = _load(scenario)
    task = _handling(scn)
    k = len(task.waypoints)
    n = check_count("n_segments", n_segments)
    if n > k - 1:
        raise ConfigError(f"n_segments = {n}: the scenario {scn.name!r} has {k - 1} segments")
    if task.segment_duration_s is None:
        raise ConfigError(
            f"scenario {scn.name!r} has no task.segment_duration_s: a shortened run needs fixed "
            "segment durations"
        )
    dwell = list(task.dwell_per_waypoint_s[: n + 1])
    dwell[-1] = 0.0
    if first_dwell_s is not None:
        dwell[0] = float(first_dwell_s)
    out: dict[str, Any] = {
        "task.waypoints": [list(w) for w in task.waypoints[: n + 1]],
        "task.segment_duration_s": list(task.segment_duration_s[:n]),
        "task.dwell_s": dwell,
    }
    if settle_s is not None:
        out["timing.settle_s"] = float(settle_s)
    return out


def tiny_run_overrides(scenario: Scenario | str | Path, duration_s: float = 0.3) -> dict[str, Any]:
    """Overrides for a smoke-test run: the box lifted 1 cm from the pick pose in ``duration_s``.

    No settle phase and no rests: the quick benchmark suite uses it, so that its numbers
    exercise every code path in seconds (they are only indicative).
    """
    start = list(_handling(_load(scenario)).waypoints[0])
    lifted = [*start[:2], start[2] + 0.01, *start[3:]]
    return {
        "task.waypoints": [start, lifted],
        "task.segment_duration_s": [float(duration_s)],
        "task.dwell_s": [0.0, 0.0],
        "timing.settle_s": 0.0,
    }


class StepProbe(Hook):
    """Timestamps every recorded control step; copies the plant as the record starts.

    Attributes:
        wall_ns: ``perf_counter_ns`` at each recorded step's ``on_step``.
        cpu_s: ``process_time`` at each recorded step's ``on_step``.
        model: a copy of the plant's MuJoCo model (taken at the first recorded step).
        data: a ``MjData`` of ``model`` holding the plant's state at that step (kept as it
            is: :meth:`replay` and :meth:`bare_steps` each start from their own copy).
        actuators: where the joint torques go in ``data.ctrl`` (``Plant.actuators``).
        gravity0: the plant's gravity without vibration (``Plant.gravity0``).
        vibration: the plant's base vibration (``Plant.vibration``).
    """

    def __init__(self) -> None:
        self.wall_ns: list[int] = []
        self.cpu_s: list[float] = []
        self.model: Any = None
        self.data: Any = None
        self.actuators: Any = None
        self.gravity0: NDArray[np.float64] = np.zeros(3)
        self.vibration: Vibration = Vibration.none()

    def on_step(self, episode: Episode, step: Step) -> None:
        """Timestamp a recorded step; at the first, copy the model and its state."""
        if step.phase != "run":
            return
        self.wall_ns.append(time.perf_counter_ns())
        self.cpu_s.append(time.process_time())
        if self.model is None:
            plant = episode.plant
            self.actuators = plant.actuators
            self.gravity0 = np.array(plant.gravity0)
            self.vibration = plant.vibration
            self.model = copy.deepcopy(plant.model)
            self.data = mujoco.MjData(self.model)
            mujoco.mj_copyData(self.data, self.model, plant.data)

    def step_times(self) -> tuple[NDArray[np.float64], float]:
        """Wall time of each step after the first two [us], and their mean CPU time [us].

        The interval holding the model copy (after the first recorded step) is left out.
        """
        wall = np.diff(np.asarray(self.wall_ns[1:], dtype=np.float64)) / 1e3
        if wall.size == 0:
            raise ConfigError("the run is too short to time: it needs at least 3 control steps")
        cpu_us = 1e6 * (self.cpu_s[-1] - self.cpu_s[1]) / wall.size
        return wall, cpu_us

    def _start(self) -> Any:
        """A fresh ``MjData`` holding the state copied at the first recorded step."""
        data = mujoco.MjData(self.model)
        mujoco.mj_copyData(data, self.model, self.data)
        return data

    def replay(
        self, tau: NDArray[np.float64], n_sub: int
    ) -> tuple[NDArray[np.float64], float, Any]:
        """The physics alone of the steps after the first recorded one, on their own motion.

        From the state copied at the first recorded step, each row of ``tau`` (the recorded
        torques of the later steps) is held for ``n_sub`` bare ``mj_step`` calls, with the
        vibration's gravity update as the plant does it: the same states as the run, so the
        same constraint-solver work, without the loop around it.

        Returns:
            Wall time of each control period's physics [us], their mean CPU time [us], and the
            ``MjData`` at the end of the replay.
        """
        model, data = self.model, self._start()
        gravity0, vibration = self.gravity0, self.vibration
        shaking = vibration.amplitude_mps2 > 0.0
        times = np.empty(len(tau))
        cpu0 = time.process_time()
        for k, row in enumerate(tau):
            t0 = time.perf_counter_ns()
            data.ctrl[self.actuators] = row
            for _ in range(n_sub):
                if shaking:
                    model.opt.gravity[:] = gravity0 - vibration.base_acceleration(data.time)
                mujoco.mj_step(model, data)
            times[k] = time.perf_counter_ns() - t0
        cpu_us = 1e6 * (time.process_time() - cpu0) / max(len(tau), 1)
        model.opt.gravity[:] = gravity0
        return times / 1e3, cpu_us, data

    def bare_steps(self, n_mj_steps: int) -> tuple[NDArray[np.float64], float]:
        """``n_mj_steps`` bare ``mj_step`` from the first recorded state, held (after 50 more).

        The torques stay those of the first recorded step and the gravity nominal: the robot
        at rest, cheaper than the moving run (fewer solver iterations).
        """
        model, data = self.model, self._start()
        model.opt.gravity[:] = self.gravity0
        for _ in range(50):
            mujoco.mj_step(model, data)
        return timed_cpu_us(lambda _k: mujoco.mj_step(model, data), n_mj_steps)


def _case(
    scn: Scenario, task: Any, controller: str, model: str, seed: int, n_mj_steps: int
) -> tuple[dict[str, Any], NDArray[np.float64], float]:
    """One case: the run with a probe, then the bare steps right after it."""
    timing = scn.timing
    n_sub = timing.substeps
    probe = StepProbe()
    t0 = time.perf_counter()
    res = simulate(scn, controller, seed=seed, task=task, model=model, hooks=[probe])
    wall_s = time.perf_counter() - t0
    steps, cpu_step_us = probe.step_times()
    physics, physics_cpu_us, _ = probe.replay(res.tau[1:], n_sub)
    physics_us = float(np.median(physics))
    mj, mj_cpu_us = probe.bare_steps(n_mj_steps)
    mj_med = float(np.median(mj))
    ctrl_us = float(1e6 * np.median(res.compute_time_s))
    step_us = float(np.median(steps))
    work_us = physics_us + ctrl_us
    simulated_s = float(timing.settle_s) + len(res.t) * timing.control_dt_s
    row = {
        "case": f"{controller} ({model})",
        "controller": controller,
        "model": model,
        "run_s": float(len(res.t) * timing.control_dt_s),
        "step_us": step_us,
        "step_mean_us": float(np.mean(steps)),
        "step_p99_us": float(np.percentile(steps, 99)),
        "controller_median_us": ctrl_us,
        "mj_step_adjacent_median_us": mj_med,
        "physics_replay_us": physics_us,
        "physics_replay_cpu_us": physics_cpu_us,
        "ratio_to_bare_physics_at_rest_and_control": step_us / (n_sub * mj_med + ctrl_us),
        "ratio_to_physics_and_control": step_us / work_us,
        "ratio_to_mj_step": step_us / physics_us,
        "cpu_step_us": cpu_step_us,
        "cpu_ratio_to_physics_and_control": cpu_step_us / (physics_cpu_us + ctrl_us),
        "rtf": timing.control_dt_s / (float(np.mean(steps)) / 1e6),
        "rtf_end_to_end": simulated_s / wall_s,
        "wall_s": wall_s,
        "completed": bool(res.info.get("completed", True)),
    }
    return row, mj, mj_cpu_us


def bench_simulation(
    scenario: Scenario | str | Path = "paper-nominal",
    cases: Sequence[tuple[str, str]] = SIMULATION_CASES,
    overrides: Mapping[str, Any] | None = None,
    n_mj_steps: int = 5000,
    seed: int = 0,
) -> dict[str, Any]:
    """One control step per controller against its physics (replayed) + its control.

    Each case is one :func:`dualarm.simulate` call (the task prebuilt once) on the scenario
    with ``overrides``, by default its first move (:func:`short_run_overrides`; for
    paper-nominal the first 5 s: a 1 s rest and the 4 s lift), with a :class:`StepProbe`:

    - ``step_us`` = median wall time of one recorded control step [us] (``step_mean_us``,
      ``step_p99_us`` beside it),
    - ``ratio_to_physics_and_control`` = step_us / (the physics of one control period alone +
      the median ``compute()`` time of the run's controller). The physics alone
      (``physics_replay_us``) is the run's own motion replayed: from a copy of the plant at
      the first recorded step, the recorded torques with ``substeps`` bare ``mj_step`` each,
      so the constraint solver does the same work as in the run; ``ratio_to_mj_step`` =
      step_us / physics_replay_us. ``ratio_to_bare_physics_at_rest_and_control`` compares
      with ``n_mj_steps`` bare ``mj_step`` from the first recorded state held still (cheaper
      than the moving run: fewer solver iterations), timed right after each case,
    - ``cpu_step_us``, ``cpu_ratio_to_physics_and_control``: the same from CPU time
      (``process_time``; the replay's mean CPU time per control period), which leaves out
      time lost to other processes,
    - ``rtf`` = control period / mean step time: the real-time factor of the loop alone,
    - ``rtf_end_to_end`` = (settle + run) simulated time / wall time of the whole
      ``simulate`` call (building the plant and controller, fitting a fuzzy model, the
      settle phase and the metrics included; the task's IK and planning excluded),
    - ``controller_median_us`` = the run's own record of ``compute()`` time.

    Args:
        scenario: a scenario or shipped name.
        cases: (controller, model) pairs; model "nominal" or "fuzzy".
        overrides: scenario overrides (None: ``short_run_overrides(scenario)``).
        n_mj_steps: timed bare ``mj_step`` calls after each case.
        seed: the runs' seed.
    """
    n_mj_steps = check_count("n_mj_steps", n_mj_steps, least=10)
    base = _load(scenario)
    overrides = dict(short_run_overrides(base) if overrides is None else overrides)
    scn = base.with_overrides(overrides)
    timing = scn.timing
    task = build_task(scn)
    rows, mj_blocks, mj_cpu = [], [], []
    for controller, model in cases:
        row, mj, mj_cpu_us = _case(scn, task, controller, model, seed, n_mj_steps)
        rows.append(row)
        mj_blocks.append(mj)
        mj_cpu.append(mj_cpu_us)
    if not mj_blocks:  # no cases: the baseline alone
        probe = StepProbe()
        simulate(scn, "pid", seed=seed, task=task, hooks=[probe])
        mj, mj_cpu_us = probe.bare_steps(n_mj_steps)
        mj_blocks.append(mj)
        mj_cpu.append(mj_cpu_us)
    mj_stats = stats_us(np.concatenate(mj_blocks), float(np.mean(mj_cpu)))
    return {
        "benchmark": "simulation",
        "scenario": base.name,
        "overrides": overrides,
        "control_dt_s": timing.control_dt_s,
        "physics_dt_s": timing.physics_dt_s,
        "substeps": timing.substeps,
        "settle_s": float(timing.settle_s),
        "mj_step": {**mj_stats, "calls": n_mj_steps},
        "rows": rows,
    }
