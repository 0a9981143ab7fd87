"""The benchmark suite of ``dualarm bench`` (DESIGN.md section 9), with in-run baselines.

Each section measures a hot path and, in the same run, the baseline it is compared with, since
these machines are noisy (other processes, frequency scaling): ratios travel across machines,
absolute times do not.

========== ======================================================== ===========================
section    measured                                                 baseline (same run)
========== ======================================================== ===========================
controller ``compute()`` per call [us] of each controller on the      one Pinocchio ``rnea``
           SDA10 (median, p99), along a reference with small errors
planner    ``plan_synchronized`` on 15 joints (median, p99 [us]);    Ruckig's ``calculate`` of
           ``Trajectory.sample`` of 20,000 times; ``plan_path``       the same move (if
                                                                    installed)
simulation real-time factor (simulated s / wall s) of a shortened    one bare ``mujoco.mj_step``
           paper-nominal run per controller; wall time per control   on the same plant model
           step [us]
sweep      trials per second of a sweep run with 1 and 2 workers     the 1-worker throughput
========== ======================================================== ===========================

The ratios reported: controller step / one RNEA; simulated control step / (substeps x bare
``mj_step``); ours / Ruckig; 2-worker / 1-worker throughput. :data:`TARGETS` are checked and
reported, never asserted (timings are never tests).

``benchmarks/bench_controllers.py``, ``bench_planning.py`` and ``bench_simulation.py`` are thin
command-line wrappers around :func:`bench_controllers`, :func:`bench_planner` and
:func:`bench_simulation`.
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError

if TYPE_CHECKING:
    from rich.console import Console

    from dualarm.robot.limits import JointLimits
    from dualarm.tasks.scenario import Scenario

__all__ = [
    "CONTROLLER_CASES",
    "PLANNER_JOINTS",
    "SIMULATION_CASES",
    "TARGETS",
    "bench_controllers",
    "bench_main",
    "bench_planner",
    "bench_simulation",
    "bench_sweep",
    "machine_info",
    "run_benchmarks",
    "short_run_overrides",
    "tiny_run_overrides",
]

CONTROLLER_CASES: tuple[tuple[str, str], ...] = (
    ("pid", "nominal"),
    ("computed_torque", "nominal"),
    ("smc", "nominal"),
    ("composite", "nominal"),
    ("composite", "fuzzy"),
    ("slotine_li", "nominal"),
)
"""(controller, model) pairs timed by :func:`bench_controllers`."""

SIMULATION_CASES = CONTROLLER_CASES
"""(controller, model) pairs whose closed loop :func:`bench_simulation` times."""

PLANNER_JOINTS = 15
"""Joints of the planner benchmark's move (the SDA10's count)."""

TARGETS: tuple[tuple[str, str, str, float], ...] = (
    ("composite (nominal) median", "us", "<=", 60.0),
    ("composite (nominal) p99", "us", "<=", 200.0),
    ("composite (fuzzy) median", "us", "<=", 300.0),
    ("plan_synchronized median", "us", "<=", 100.0),
    ("sweep 2-worker / 1-worker throughput", "x", ">=", 1.7),
)
"""(what, unit, comparison, limit): the performance targets the report checks."""


# ------------------------------------------------------------------------------ timing


def _timed_us(fn: Callable[[int], object], n: int) -> NDArray[np.float64]:
    """Wall time of ``fn(k)`` for k = 0 .. n-1, one sample per call [us]."""
    return _timed_cpu_us(fn, n)[0]


def _timed_cpu_us(fn: Callable[[int], object], n: int) -> tuple[NDArray[np.float64], float]:
    """Wall time per call [us] (one sample each), and the mean CPU time per call [us].

    The CPU time (``time.process_time`` over the whole loop) leaves out the time this process
    waited while other processes ran: on a shared, loaded machine it is the steadier number.
    """
    out = np.empty(n)
    clock = time.perf_counter_ns
    cpu0 = time.process_time()
    for k in range(n):
        t0 = clock()
        fn(k)
        out[k] = clock() - t0
    cpu_us = 1e6 * (time.process_time() - cpu0) / n
    return out / 1e3, cpu_us


PAIR_BLOCK = 100
"""Calls per block when a case and its baseline are timed in alternating blocks."""


def _timed_pair_us(
    fn: Callable[[int], object], base: Callable[[int], object], n: int, block: int = PAIR_BLOCK
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, float]:
    """``fn(k)`` and ``base(k)`` for k = 0 .. n-1, timed in alternating blocks of ``block``.

    Blocks of ~10 ms keep each function's caches warm within a block (as a tight loop has
    them), while both share every phase of the machine's load, which on a shared machine
    changes over seconds.

    Returns:
        Wall time per call of each [us] (one sample per call), and the mean CPU time
        (``process_time``) per call of each [us].
    """
    out, ref = np.empty(n), np.empty(n)
    cpu = [0.0, 0.0]
    clock = time.perf_counter_ns
    for start in range(0, n, block):
        ks = range(start, min(start + block, n))
        for which, f, dest in ((1, base, ref), (0, fn, out)):
            c0 = time.process_time()
            for k in ks:
                t0 = clock()
                f(k)
                dest[k] = clock() - t0
            cpu[which] += time.process_time() - c0
    return out / 1e3, ref / 1e3, 1e6 * cpu[0] / n, 1e6 * cpu[1] / n


def _stats_us(samples: NDArray[np.float64], cpu_mean_us: float | None = None) -> dict[str, float]:
    out = {"median_us": float(np.median(samples)), "p99_us": float(np.percentile(samples, 99))}
    if cpu_mean_us is not None:
        out["cpu_mean_us"] = float(cpu_mean_us)
    return out


def _time_us(fn: Callable[[], object], n_repeats: int) -> dict[str, float]:
    """Median and p99 of ``fn()`` [us] after a short warm-up."""
    for _ in range(min(50, n_repeats)):
        fn()
    return _stats_us(_timed_us(lambda _k: fn(), n_repeats))


def _check_count(name: str, value: int, least: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise ConfigError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


# ------------------------------------------------------------------------------ machine


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _version(module: str) -> str | None:
    try:
        mod = __import__(module)
    except ImportError:
        return None
    return str(getattr(mod, "__version__", "unknown"))


def machine_info() -> dict[str, Any]:
    """The machine and library versions a benchmark ran on, and its load when it started."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        usable = os.cpu_count() or 1
    from dualarm import __version__

    return {
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "cpus_usable": usable,
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "mujoco": _version("mujoco"),
        "pinocchio": _version("pinocchio"),
        "ruckig": _version("ruckig"),
        "dualarm": __version__,
        "load_average_1_5_15min": [float(x) for x in load],
    }


# ------------------------------------------------------------------------------ controllers


def bench_controllers(
    n_calls: int = 5000, seed: int = 0, cases: Sequence[tuple[str, str]] = CONTROLLER_CASES
) -> dict[str, Any]:
    """``compute()`` per call of every controller on the SDA10, against one Pinocchio RNEA call.

    Inputs are states along a synchronised move from the ready pose with small errors
    (2 mrad, 20 mrad/s), so every call does real work (changing errors, adaptation). Each
    case is timed in blocks of :data:`PAIR_BLOCK` calls alternating with blocks of RNEA calls
    on the same states, and its ratio is to the median of those RNEA calls: both see the same
    phases of the machine's load (a baseline timed seconds earlier can be 1.5x off on a
    shared machine). The RNEA row pools every case's RNEA calls. ``cpu_mean_us`` is the mean
    CPU time (``process_time``) per call.

    Args:
        n_calls: timed calls per case (after 50 warm-up calls).
        seed: seeds the move and the errors.
        cases: (controller, model) pairs, model "nominal" (Pinocchio) or "fuzzy" (a
            FuzzyDynamics fitted over the ready pose +- 0.6 rad, once; it takes seconds).

    Returns:
        ``{"benchmark": "controllers", "robot", "nv", "calls", "rows": [{"case",
        "median_us", "p99_us", "cpu_mean_us", "ratio_to_rnea", "rnea_paired_median_us"},
        ...]}``, RNEA first.
    """
    import pinocchio as pin

    from dualarm.control import make_controller
    from dualarm.dynamics import Dynamics
    from dualarm.planning import plan_synchronized
    from dualarm.robot import load_robot

    n_calls = _check_count("n_calls", n_calls, least=50)
    robot = load_robot("sda10")
    dyn = Dynamics(robot)
    rng = np.random.default_rng(seed)
    lim = robot.limits
    ready = robot.pose("ready")
    traj = plan_synchronized(ready, ready + rng.uniform(-0.4, 0.4, robot.nv), lim)
    t = np.linspace(0.0, traj.duration, n_calls)
    ref = traj.sample(t)
    q = ref.q + rng.normal(0.0, 2e-3, ref.q.shape)
    v = ref.v + rng.normal(0.0, 2e-2, ref.v.shape)

    def rnea(k: int) -> object:
        return pin.rnea(dyn.model, dyn.data, q[k], v[k], ref.a[k])

    rnea_all: list[NDArray[np.float64]] = []
    rnea_cpu: list[float] = []
    rows: list[dict[str, Any]] = []
    fuzzy = None
    for name, model in cases:
        ctrl_model: Any = dyn
        if model == "fuzzy":
            if fuzzy is None:
                from dualarm.fuzzy import FuzzyDynamics

                fuzzy = FuzzyDynamics.fit(dyn, ready - 0.6, ready + 0.6, lim.v_max, seed=0)
            ctrl_model = fuzzy
        ctrl = make_controller(name, robot, 1e-3, model=ctrl_model)
        for k in range(50):  # warm up
            ctrl.compute(t[k], q[k], v[k], ref.q[k], ref.v[k], ref.a[k])
        ctrl.reset()
        step = ctrl.compute

        def call(k: int, f: Callable[..., object] = step) -> object:
            return f(t[k], q[k], v[k], ref.q[k], ref.v[k], ref.a[k])

        # the baseline in blocks alternating with the case's: both see the same load
        times, base, cpu_us, base_cpu_us = _timed_pair_us(call, rnea, n_calls)
        rnea_all.append(base)
        rnea_cpu.append(base_cpu_us)
        stats = _stats_us(times, cpu_us)
        rnea_med = float(np.median(base))
        rows.append(
            {
                "case": f"{name} ({model})",
                **stats,
                "ratio_to_rnea": stats["median_us"] / rnea_med,
                "rnea_paired_median_us": rnea_med,
            }
        )
    if not rnea_all:  # no cases: the baseline alone
        samples, cpu_us = _timed_cpu_us(rnea, n_calls)
        rnea_all.append(samples)
        rnea_cpu.append(cpu_us)
    pooled = _stats_us(np.concatenate(rnea_all), float(np.mean(rnea_cpu)))
    rows.insert(0, {"case": "pinocchio.rnea", **pooled, "ratio_to_rnea": 1.0})
    return {
        "benchmark": "controllers",
        "robot": "sda10",
        "nv": robot.nv,
        "calls": n_calls,
        "rows": rows,
    }


# ------------------------------------------------------------------------------ planner


def _planner_limits(rng: np.random.Generator) -> JointLimits:
    from dualarm.robot.limits import JointLimits

    n = PLANNER_JOINTS
    return JointLimits(
        np.full(n, -np.pi),
        np.full(n, np.pi),
        rng.uniform(2.3, 7.0, n),
        rng.uniform(1.5, 8.0, n),
        np.full(n, 100.0),
    )


def _ruckig_call(
    q0: NDArray[np.float64], q1: NDArray[np.float64], limits: JointLimits
) -> Callable[[], object] | None:
    """Ruckig's ``calculate`` of the same rest-to-rest move (infinite jerk), or None."""
    try:
        import ruckig
    except ImportError:  # optional: the results then have no Ruckig row
        return None
    n = PLANNER_JOINTS
    inp = ruckig.InputParameter(n)
    inp.current_position = q0.tolist()
    inp.current_velocity = [0.0] * n
    inp.current_acceleration = [0.0] * n
    inp.target_position = q1.tolist()
    inp.target_velocity = [0.0] * n
    inp.target_acceleration = [0.0] * n
    inp.max_velocity = limits.v_max.tolist()
    inp.max_acceleration = limits.a_max.tolist()
    inp.max_jerk = [math.inf] * n
    inp.synchronization = ruckig.Synchronization.Time
    otg = ruckig.Ruckig(n)
    traj = ruckig.Trajectory(n)
    return lambda: otg.calculate(inp, traj)


PLAN_CASE = "plan_synchronized min_accel (15 joints, rest to rest)"
RUCKIG_CASE = "ruckig calculate (15 joints, same move)"
RUCKIG_RATIO = "ratio ours/ruckig (median)"


def bench_planner(n_repeats: int = 2000, seed: int = 0) -> dict[str, dict[str, float]]:
    """Planner timings: ``plan_synchronized`` on 15 joints against Ruckig, sampling, paths.

    The ratio against Ruckig's own ``calculate`` of the same move (same limits, infinite jerk,
    time synchronisation; the Ruckig limits are our 0.8 a_max, the acceleration our planner
    uses) is the number to compare across machines. Without ruckig installed those two rows
    are missing.

    Args:
        n_repeats: timed calls of each planning case (sampling cases use fewer).
        seed: seeds the limits and the moves.

    Returns:
        ``{case: {"median_us", "p99_us"}}``, and ``{"ratio ours/ruckig (median)":
        {"ratio": ...}}`` when Ruckig ran.
    """
    from dualarm.planning import plan_path, plan_synchronized

    n_repeats = _check_count("n_repeats", n_repeats)
    rng = np.random.default_rng(seed)
    limits = _planner_limits(rng)
    q0 = rng.uniform(-3.0, 3.0, PLANNER_JOINTS)
    q1 = rng.uniform(-3.0, 3.0, PLANNER_JOINTS)
    v0 = rng.uniform(-0.1, 0.1, PLANNER_JOINTS) * limits.v_max
    results: dict[str, dict[str, float]] = {}
    results[PLAN_CASE] = _time_us(lambda: plan_synchronized(q0, q1, limits), n_repeats)
    results["plan_synchronized fixed_accel (15 joints, rest to rest)"] = _time_us(
        lambda: plan_synchronized(q0, q1, limits, mode="fixed_accel"), n_repeats
    )
    results["plan_synchronized min_accel (15 joints, v_start != 0)"] = _time_us(
        lambda: plan_synchronized(q0, q1, limits, v_start=v0), n_repeats
    )
    call = _ruckig_call(q0, q1, limits.replace(a_max=0.8 * limits.a_max))
    if call is not None:
        ruck = _time_us(call, n_repeats)
        results[RUCKIG_CASE] = ruck
        results[RUCKIG_RATIO] = {"ratio": results[PLAN_CASE]["median_us"] / ruck["median_us"]}
    traj = plan_synchronized(q0, q1, limits)
    t = np.linspace(0.0, traj.duration, 20_000)
    results["Trajectory.sample (20000 times x 15 joints)"] = _time_us(
        lambda: traj.sample(t), max(20, n_repeats // 40)
    )
    results["Trajectory.sample (one time)"] = _time_us(lambda: traj.sample(0.5), n_repeats)
    waypoints = rng.uniform(-3.0, 3.0, (6, PLANNER_JOINTS))
    path = plan_path(waypoints, limits)
    results["plan_path (6 waypoints x 15 joints)"] = _time_us(
        lambda: plan_path(waypoints, limits), max(20, n_repeats // 10)
    )
    tp = np.linspace(0.0, path.duration, 20_000)
    results["PathTrajectory.sample (20000 times x 15 joints)"] = _time_us(
        lambda: path.sample(tp), max(20, n_repeats // 40)
    )
    return results


# ------------------------------------------------------------------------------ simulation


def _load(scenario: Scenario | str | Path) -> Scenario:
    from dualarm.tasks.scenario import Scenario, load_scenario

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
    n = _check_count("n_segments", n_segments)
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
    import mujoco

    from dualarm.run import build_plant
    from dualarm.tasks.handling import build_handling_task, controller_model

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
    from dualarm.run import simulate
    from dualarm.tasks.handling import build_handling_task

    n_mj_steps = _check_count("n_mj_steps", n_mj_steps, least=10)
    base = _load(scenario)
    overrides = dict(short_run_overrides(base) if overrides is None else overrides)
    scn = base.with_overrides(overrides)
    timing = scn.timing
    n_sub = timing.substeps
    import mujoco

    task = build_handling_task(scn)
    mj_model, mj_data = _bare_plant(scn, seed)
    mj_blocks: list[NDArray[np.float64]] = []
    mj_cpu: list[float] = []

    def mj_block() -> tuple[float, float]:
        """Time n_mj_steps bare steps now: (median wall, mean CPU) [us]."""
        samples, cpu_us = _timed_cpu_us(lambda _k: mujoco.mj_step(mj_model, mj_data), n_mj_steps)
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
    mj = _stats_us(np.concatenate(mj_blocks), float(np.mean(mj_cpu)))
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


# ------------------------------------------------------------------------------ sweep


def bench_sweep(
    workers: Sequence[int] = (1, 2),
    n_trials: int = 8,
    scenario: str = "paper-nominal",
    controller: str = "composite",
    overrides: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Sweep throughput (trials per second) with each worker count, on fresh output folders.

    One sweep of ``n_trials`` seeds of one controller (with ``overrides`` on the scenario) is
    run by :func:`dualarm.experiments.sweep.run_sweep` (backend "local": a spawned process
    pool) once per worker count, each into its own temporary folder so that nothing is
    skipped. Throughput is counted over the pool phase, from the sweep's first progress call
    (before the pool starts) to its last trial, so it includes starting the worker processes
    but not the summary table and plots written afterwards (``wall_s`` has everything).

    Returns:
        ``{"benchmark": "sweep", ..., "rows": [{"workers", "trials", "trials_per_s",
        "pool_s", "wall_s", "mean_trial_s", "ratio_to_1_worker"}, ...]}``; the ratio is
        against the first worker count's throughput.

    Raises:
        ConfigError: bad worker counts or trial count; a trial failed (its error is given).
    """
    from dualarm.experiments.store import TrialStore
    from dualarm.experiments.sweep import Sweep, run_sweep

    n_trials = _check_count("n_trials", n_trials)
    counts = [_check_count("workers", w) for w in workers]
    if not counts:
        raise ConfigError("workers must list at least one worker count, e.g. (1, 2)")
    sweep = Sweep.from_dict(
        {
            "name": "bench-sweep",
            "scenario": scenario,
            "controllers": [controller],
            "seeds": n_trials,
            "base": dict(overrides or {}),
        }
    )
    rows: list[dict[str, Any]] = []
    for n_workers in counts:
        marks: list[float] = []

        def mark(done: int, total: int, marks: list[float] = marks) -> None:
            marks.append(time.perf_counter())

        with tempfile.TemporaryDirectory(prefix="dualarm-bench-sweep-") as out:
            summary = run_sweep(sweep, out, backend="local", workers=n_workers, progress=mark)
            if summary.n_error:
                store = TrialStore(summary.out_dir)
                rec = store.record(summary.failed[0])
                raise ConfigError(
                    f"bench_sweep: {summary.n_error} of {n_trials} trials failed; first: "
                    f"{rec.error_type if rec else '?'}: {rec.error if rec else ''}"
                )
            store = TrialStore(summary.out_dir)
            trial_s = [store.record(t.trial_id).wall_time_s for t in sweep.trials()]  # type: ignore[union-attr]
        pool_s = marks[-1] - marks[0]
        rows.append(
            {
                "workers": n_workers,
                "trials": summary.n_run,
                "trials_per_s": summary.n_run / pool_s,
                "pool_s": pool_s,
                "wall_s": summary.wall_time_s,
                "mean_trial_s": float(np.mean(trial_s)),
            }
        )
    for row in rows:
        row["ratio_to_1_worker"] = row["trials_per_s"] / rows[0]["trials_per_s"]
    return {
        "benchmark": "sweep",
        "backend": "local",
        "scenario": scenario,
        "controller": controller,
        "overrides": dict(overrides or {}),
        "rows": rows,
    }


# ------------------------------------------------------------------------------ the suite


_NOMINAL_CASES = tuple(c for c in CONTROLLER_CASES if c[1] == "nominal")


@dataclass(frozen=True)
class _Suite:
    """Counts and run lengths of one benchmark suite."""

    n_calls: int
    n_repeats: int
    controller_cases: tuple[tuple[str, str], ...]
    sim_cases: tuple[tuple[str, str], ...]
    n_mj_steps: int
    tiny: bool  # simulation and sweep on tiny_run_overrides
    sweep_trials: int


# quick: no fuzzy cases (fitting a FuzzyDynamics to the SDA10 alone takes seconds), tiny runs
_QUICK = _Suite(
    300, 100, _NOMINAL_CASES, (("pid", "nominal"), ("composite", "nominal")), 500, True, 2
)
# full: simulation on the first 5 s of paper-nominal, sweeps of whole paper-nominal trials
_FULL = _Suite(5000, 2000, CONTROLLER_CASES, SIMULATION_CASES, 5000, False, 8)


def _row(rows: Sequence[Mapping[str, Any]], case: str) -> Mapping[str, Any] | None:
    return next((r for r in rows if r.get("case") == case), None)


def _targets(results: Mapping[str, Any]) -> list[dict[str, Any]]:
    ctrl = results["controllers"]["rows"]
    nominal, fuzzy = _row(ctrl, "composite (nominal)"), _row(ctrl, "composite (fuzzy)")
    sweep_rows = results["sweep"]["rows"]
    values = {
        "composite (nominal) median": nominal["median_us"] if nominal else None,
        "composite (nominal) p99": nominal["p99_us"] if nominal else None,
        "composite (fuzzy) median": fuzzy["median_us"] if fuzzy else None,
        "plan_synchronized median": results["planner"][PLAN_CASE]["median_us"],
        "sweep 2-worker / 1-worker throughput": next(
            (r["ratio_to_1_worker"] for r in sweep_rows if r["workers"] == 2), None
        ),
    }
    out = []
    for what, unit, op, limit in TARGETS:
        value = values[what]
        met = None if value is None else (value <= limit if op == "<=" else value >= limit)
        out.append(
            {"target": what, "unit": unit, "op": op, "limit": limit, "value": value, "met": met}
        )
    return out


def _ratios(results: Mapping[str, Any]) -> dict[str, float]:
    out: dict[str, float] = {}
    for row in results["controllers"]["rows"][1:]:
        out[f"controller {row['case']} / rnea"] = row["ratio_to_rnea"]
    for row in results["simulation"]["rows"]:
        out[f"control step {row['case']} / substeps x mj_step"] = row["ratio_to_mj_step"]
        out[f"control step {row['case']} / substeps x mj_step (cpu)"] = row["cpu_ratio_to_mj_step"]
    planner = results["planner"]
    if RUCKIG_RATIO in planner:
        out["plan_synchronized / ruckig"] = planner[RUCKIG_RATIO]["ratio"]
    for row in results["sweep"]["rows"][1:]:
        out[f"sweep {row['workers']}-worker / {results['sweep']['rows'][0]['workers']}-worker"] = (
            row["ratio_to_1_worker"]
        )
    return out


def run_benchmarks(
    quick: bool = False, progress: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """Every benchmark section, its in-run baselines and ratios, the targets, the machine.

    Args:
        quick: small counts and short runs (seconds; numbers only indicative), for tests
            and smoke checks. The full run takes a few minutes.
        progress: called with each section's name as it starts.

    Returns:
        ``{"quick", "machine", "controllers", "planner", "simulation", "sweep", "ratios",
        "targets", "total_wall_s"}``: the sections as their ``bench_*`` functions return them,
        ``ratios`` (name -> ratio to its baseline) and ``targets`` (value, limit, met).
    """
    suite = _QUICK if quick else _FULL
    note = progress or (lambda _name: None)
    t0 = time.perf_counter()
    results: dict[str, Any] = {"quick": bool(quick), "machine": machine_info()}
    note("controllers")
    results["controllers"] = bench_controllers(suite.n_calls, cases=suite.controller_cases)
    note("planner")
    results["planner"] = bench_planner(suite.n_repeats)
    note("simulation")
    tiny = tiny_run_overrides("paper-nominal") if suite.tiny else None
    results["simulation"] = bench_simulation(
        cases=suite.sim_cases, overrides=tiny, n_mj_steps=suite.n_mj_steps
    )
    note("sweep")
    sweep_overrides = tiny or {}
    results["sweep"] = bench_sweep((1, 2), suite.sweep_trials, overrides=sweep_overrides)
    results["ratios"] = _ratios(results)
    results["targets"] = _targets(results)
    results["machine"]["load_average_end_1_5_15min"] = (
        [float(x) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None
    )
    results["total_wall_s"] = time.perf_counter() - t0
    return results


# ------------------------------------------------------------------------------ report


def _fmt(value: Any, digits: str = ".1f") -> str:
    if value is None:
        return ""
    return format(value, digits)


def results_table(results: Mapping[str, Any]) -> Any:
    """The results as one ``rich.table.Table``.

    Columns: wall-clock median and p99 [us], mean CPU time [us] where measured, the ratio to
    the section's in-run baseline, and what the ratio is against (or a note).
    """
    from rich.markup import escape
    from rich.table import Table

    machine = results["machine"]
    title = (
        f"dualarm bench{' (quick)' if results.get('quick') else ''}: {machine['cpu']}, "
        f"{machine['cpus_usable']} CPUs, load {machine['load_average_1_5_15min'][0]:.1f}"
    )
    table = Table(title=title)
    for col in ("section", "case", "median [us]", "p99 [us]", "cpu [us]", "ratio", "vs / note"):
        table.add_column(
            escape(col), justify="left" if col in ("section", "case", "vs / note") else "right"
        )

    def add(section: str, case: str, row: Mapping[str, Any], ratio: Any, note: str) -> None:
        table.add_row(
            section,
            case,
            _fmt(row.get("median_us")),
            _fmt(row.get("p99_us")),
            _fmt(row.get("cpu_mean_us")),
            _fmt(ratio, ".2f"),
            note,
        )

    for row in results["controllers"]["rows"]:
        base = row["case"] == "pinocchio.rnea"
        add("controller", row["case"], row, row["ratio_to_rnea"], "baseline" if base else "x rnea")
    planner = results["planner"]
    for case, row in planner.items():
        if "ratio" in row:
            continue
        ratio, note = None, ""
        if case == PLAN_CASE and RUCKIG_RATIO in planner:
            ratio, note = planner[RUCKIG_RATIO]["ratio"], "x ruckig"
        elif case == RUCKIG_CASE:
            note = "baseline"
        add("planner", case, row, ratio, note)
    sim = results["simulation"]
    add("simulation", "bare mujoco.mj_step", sim["mj_step"], None, "baseline")
    for row in sim["rows"]:
        cells = {"median_us": row["step_us"], "cpu_mean_us": row["cpu_step_us"]}
        add(
            "simulation",
            f"{row['case']}: one control step (mean)",
            cells,
            row["ratio_to_mj_step"],
            f"x {sim['substeps']} mj_step (cpu x {row['cpu_ratio_to_mj_step']:.2f}); "
            f"real-time factor {row['rtf']:.2f}, end to end {row['rtf_end_to_end']:.2f}",
        )
    rows = results["sweep"]["rows"]
    for row in rows:
        note = "baseline" if row is rows[0] else f"x {rows[0]['workers']} worker"
        add(
            "sweep",
            f"{row['workers']} worker{'s' if row['workers'] > 1 else ''}, {row['trials']} trials",
            {},
            row["ratio_to_1_worker"],
            f"{note}; {row['trials_per_s']:.3f} trials/s, mean trial {row['mean_trial_s']:.2f} s",
        )
    for t in results["targets"]:
        verdict = "n/a" if t["met"] is None else ("met" if t["met"] else "MISSED")
        add(
            "target", f"{t['target']} {t['op']} {t['limit']:g} {t['unit']}", {}, t["value"], verdict
        )
    return table


def bench_main(
    quick: bool = False, json_path: str | Path | None = "bench.json", console: Console | None = None
) -> dict[str, Any]:
    """What ``dualarm bench`` runs: :func:`run_benchmarks`, one rich table, a JSON file.

    Args:
        quick: the quick suite (see :func:`run_benchmarks`).
        json_path: where to write the results as JSON (None: do not write).
        console: the rich console to print to (default: a new one on stdout).
    """
    from rich.console import Console

    console = console or Console()
    with console.status("benchmarking") as status:
        results = run_benchmarks(quick, progress=lambda name: status.update(f"benchmark: {name}"))
    console.print(results_table(results))
    if json_path is not None:
        path = Path(json_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
        console.print(f"wrote {path} (total {results['total_wall_s']:.0f} s)")
    return results
