"""Simulation benchmark: the closed loop's control step against the bare physics it holds."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from dualarm.bench.controllers import CONTROLLER_CASES
from dualarm.bench.timing import check_count, stats_us, timed_cpu_us
from dualarm.errors import ConfigError
from dualarm.run import build_plant, simulate
from dualarm.tasks.handling import build_handling_task, controller_model
from dualarm.tasks.scenario import Scenario, load_scenario

__all__ = ["SIMULATION_CASES", "bench_simulation", "short_run_overrides", "tiny_run_overrides"]

SIMULATION_CASES = CONTROLLER_CASES
"""(controller, model) pairs whose closed loop :func:`bench_simulation` times."""


def _load(scenario: Scenario | str | Path) -> Scenario:

    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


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
        ConfigError: ``n_segments`` out of range, or the scenario's segments have no fixed
            durations (then the run length is only known after planning).
    """
    scn = _load(scenario)
    task = scn.task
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
    scn = _load(scenario)
    start = list(scn.task.waypoints[0])
    lifted = [*start[:2], start[2] + 0.01, *start[3:]]
    return {
        "task.waypoints": [start, lifted],
        "task.segment_duration_s": [float(duration_s)],
        "task.dwell_s": [0.0, 0.0],
        "timing.settle_s": 0.0,
    }


def _bare_plant(scn: Scenario, seed: int) -> tuple[Any, Any]:
    """``(model, data)`` of the plant of ``scn``, holding still, for timing bare ``mj_step``.

    The robot at the pick pose holding the welded box, its motors at the gravity torques of
    the robot with the box: the state the run starts in.
    """
    task = build_handling_task(scn)
    plant_seq, _ = np.random.SeedSequence(int(seed)).spawn(2)
    plant = build_plant(scn, task, np.random.default_rng(plant_seq))
    belief = controller_model(task, payload_known=True)
    model, data = plant.model, plant.data
    act = [model.actuator(f"motor_{n}").id for n in task.robot.joint_names]
    data.ctrl[act] = belief.gravity(task.q0)
    for _ in range(200):  # warm up, and let the welds settle
        mujoco.mj_step(model, data)
    return model, data


def bench_simulation(
    scenario: Scenario | str | Path = "paper-nominal",
    cases: Sequence[tuple[str, str]] = SIMULATION_CASES,
    overrides: Mapping[str, Any] | None = None,
    n_mj_steps: int = 5000,
    seed: int = 0,
) -> dict[str, Any]:
    """Real-time factor of a shortened scenario run per controller, against a bare ``mj_step``.

    Each case is one :func:`dualarm.simulate` call (the task prebuilt once) on the scenario
    with ``overrides``, by default its first move (:func:`short_run_overrides`; for
    paper-nominal the first 5 s: a 1 s rest and the 4 s lift). Its progress callback
    (every 100 control steps) timestamps the control loop, so that

    - ``rtf`` = recorded simulated time / wall time of the recorded loop (after the settle),
    - ``step_us`` = wall time per control step [us] (sense, control, substeps, record),
    - ``ratio_to_mj_step`` = step_us / (substeps x median bare ``mj_step``), the bare steps
      (``n_mj_steps`` of them on the same plant model) timed right before each case,
    - ``cpu_step_us``, ``cpu_ratio_to_mj_step``: the same from CPU time (``process_time``,
      against the bare steps' mean CPU time), which leaves out time lost to other processes,
    - ``rtf_end_to_end`` = (settle + run) simulated time / wall time of the whole
      ``simulate`` call (building the plant and controller, fitting a fuzzy model, the
      metrics included; the task's IK and planning excluded),
    - ``controller_median_us`` = the loop's own record of ``compute()`` time.

    Args:
        scenario: a scenario or shipped name.
        cases: (controller, model) pairs; model "nominal" or "fuzzy".
        overrides: scenario overrides (None: ``short_run_overrides(scenario)``).
        n_mj_steps: timed bare ``mj_step`` calls of the baseline.
        seed: the runs' seed.
    """
    n_mj_steps = check_count("n_mj_steps", n_mj_steps, least=10)
    base = _load(scenario)
    overrides = dict(short_run_overrides(base) if overrides is None else overrides)
    scn = base.with_overrides(overrides)
    timing = scn.timing
    n_sub = timing.substeps

    task = build_handling_task(scn)
    mj_model, mj_data = _bare_plant(scn, seed)
    mj_blocks: list[NDArray[np.float64]] = []
    mj_cpu: list[float] = []

    def mj_block() -> tuple[float, float]:
        """Time n_mj_steps bare steps now: (median wall, mean CPU) [us]."""
        samples, cpu_us = timed_cpu_us(lambda _k: mujoco.mj_step(mj_model, mj_data), n_mj_steps)
        mj_blocks.append(samples)
        mj_cpu.append(cpu_us)
        return float(np.median(samples)), cpu_us

    rows = []
    for controller, model in cases:
        mj_med, mj_cpu_us = mj_block()  # the baseline right before the case
        marks: list[tuple[int, float, float]] = []

        def mark(k: int, n: int, marks: list[tuple[int, float, float]] = marks) -> None:
            marks.append((k, time.perf_counter(), time.process_time()))

        t0 = time.perf_counter()
        res = simulate(scn, controller, seed=seed, task=task, progress=mark, model=model)
        wall_s = time.perf_counter() - t0
        (k0, t_first, cpu_first), (k1, t_last, cpu_last) = marks[0], marks[-1]
        n_loop = max(k1 - k0 - 1, 1)  # steps between the first mark (after step k0) and the end
        loop_s = t_last - t_first
        step_us = 1e6 * loop_s / n_loop
        cpu_step_us = 1e6 * (cpu_last - cpu_first) / n_loop
        simulated_s = float(res.info.get("settle_s", 0.0)) + len(res.t) * timing.control_dt_s
        rows.append(
            {
                "case": f"{controller} ({model})",
                "controller": controller,
                "model": model,
                "run_s": float(len(res.t) * timing.control_dt_s),
                "rtf": timing.control_dt_s * n_loop / loop_s,
                "step_us": step_us,
                "ratio_to_mj_step": step_us / (n_sub * mj_med),
                "cpu_step_us": cpu_step_us,
                "cpu_ratio_to_mj_step": cpu_step_us / (n_sub * mj_cpu_us),
                "mj_step_adjacent_median_us": mj_med,
                "rtf_end_to_end": simulated_s / wall_s,
                "wall_s": wall_s,
                "controller_median_us": float(1e6 * np.median(res.compute_time_s)),
                "completed": bool(res.info.get("completed", True)),
            }
        )
    if not mj_blocks:
        mj_block()
    mj = stats_us(np.concatenate(mj_blocks), float(np.mean(mj_cpu)))
    return {
        "benchmark": "simulation",
        "scenario": base.name,
        "overrides": overrides,
        "control_dt_s": timing.control_dt_s,
        "physics_dt_s": timing.physics_dt_s,
        "substeps": n_sub,
        "settle_s": float(getattr(timing, "settle_s", 0.0)),
        "mj_step": {**mj, "calls": n_mj_steps},
        "rows": rows,
    }
