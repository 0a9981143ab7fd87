"""The fixed-rate control loop: sense, control, hold the torque for n physics steps, record.

The loop owns the timing (as dm_control's environment does): a control period that is not a
whole number of physics steps is an error; the controller never steps the physics.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm.control.base import Controller
from dualarm.errors import ConfigError
from dualarm.planning.base import TrajectoryBase
from dualarm.sim.plant import Plant
from dualarm.sim.result import SimResult
from dualarm.sim.sensing import Sensor

__all__ = ["SafetyLimits", "n_substeps", "run_closed_loop"]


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
class SafetyLimits:
    """When a run counts as a safety stop (DESIGN.md section 7).

    Attributes:
        accel_stop_ratio: a measured |a| above this times a_max [-].
        torque_saturation_stop_s: a joint's torque saturated for longer than this [s].
        grip_force_limit_n: a weld force above this (the grip would slip) [N].
        stop: end the run at the first violation (else only record it).
    """

    accel_stop_ratio: float = 1.5
    torque_saturation_stop_s: float = 0.1
    grip_force_limit_n: float = 200.0
    stop: bool = False


def run_closed_loop(
    plant: Plant,
    controller: Controller,
    reference: TrajectoryBase,
    sensor: Sensor,
    control_dt_s: float,
    physics_dt_s: float,
    duration_s: float | None = None,
    safety: SafetyLimits | None = None,
    box_target: NDArray[np.float64] | None = None,
    scenario: dict[str, Any] | None = None,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    settle_s: float = 0.0,
) -> SimResult:
    """Simulate the closed loop and record a :class:`SimResult`.

    Args:
        plant: the MuJoCo plant, at its initial state.
        controller: the controller (reset here).
        reference: the joint reference trajectory.
        sensor: the measurement model.
        control_dt_s: control period [s], a whole multiple of the physics step.
        physics_dt_s: physics step [s].
        duration_s: how long to run [s]; default the reference's duration.
        safety: safety-stop rules (None: defaults, record only).
        box_target: target box pose (x, y, z, qw, qx, qy, qz) for the result.
        scenario: the resolved scenario (JSON-able), stored in the result.
        seed: the run's seed, stored in the result.
        progress: called as progress(step, n_steps) every 100 steps.
        settle_s: before t = 0 the controller holds the reference's start for this long [s],
            simulated but not recorded, so that the run starts from the static equilibrium of
            the robot holding the box (as the paper's task starts) rather than from the
            instant the box's weight appears.

    Raises:
        ConfigError: the control period is not a multiple of the physics step.
        SimulationDiverged: NaN or a joint beyond 10 v_max (from the plant).
    """
    n_sub = n_substeps(control_dt_s, physics_dt_s)
    if abs(plant.model.opt.timestep - physics_dt_s) > 1e-12:
        raise ConfigError(
            f"physics_dt_s = {physics_dt_s} differs from the plant's timestep "
            f"{plant.model.opt.timestep}"
        )
    safety = safety or SafetyLimits()
    robot = plant.robot
    nv = robot.nv
    duration = reference.duration if duration_s is None else float(duration_s)
    n_steps = int(round(duration / control_dt_s)) + 1
    t_grid = np.arange(n_steps, dtype=np.float64) * np.float64(control_dt_s)
    ref = reference.sample(t_grid)
    lim = robot.limits
    a_stop = safety.accel_stop_ratio * np.asarray(lim.a_max)
    sat_steps = int(np.ceil(safety.torque_saturation_stop_s / control_dt_s))

    rec = {name: np.zeros((n_steps, nv)) for name in ("q", "v", "a", "tau")}
    rec_sat = np.zeros((n_steps, nv), dtype=bool)
    box = np.zeros((n_steps, 7))
    tool_l, tool_r = np.zeros((n_steps, 3)), np.zeros((n_steps, 3))
    wr_l, wr_r = np.zeros((n_steps, 6)), np.zeros((n_steps, 6))
    compute_s = np.zeros(n_steps)

    controller.reset()
    sensor.reset(plant.q, plant.v)
    if settle_s < 0 or not np.isfinite(settle_s):
        raise ConfigError(f"settle_s must be >= 0, got {settle_s!r}")
    for k in range(int(round(settle_s / control_dt_s))):
        t = (k - round(settle_s / control_dt_s)) * control_dt_s
        q_m, v_m = sensor.measure(plant.q)
        tau = controller.compute(t, q_m, v_m, ref.q[0], ref.v[0], ref.a[0])
        plant.step(tau, n_sub)
    sat_run = np.zeros(nv, dtype=int)
    safety_event: dict[str, Any] | None = None
    last = n_steps
    state = plant.state()
    for k in range(n_steps):
        t = float(t_grid[k])
        q_m, v_m = sensor.measure(state.q)
        t0 = time.perf_counter()
        tau = controller.compute(t, q_m, v_m, ref.q[k], ref.v[k], ref.a[k])
        compute_s[k] = time.perf_counter() - t0
        plant.step(tau, n_sub)
        state = plant.state()
        rec["q"][k], rec["v"][k], rec["a"][k], rec["tau"][k] = state.q, state.v, state.a, tau
        rec_sat[k] = controller.saturated
        box[k] = state.box_pose
        tool_l[k], tool_r[k] = state.tool_pos_left, state.tool_pos_right
        wr_l[k], wr_r[k] = state.wrench_left, state.wrench_right
        if safety_event is None:
            safety_event = _check_safety(
                t, state, controller.saturated, sat_run, a_stop, sat_steps,
                safety.grip_force_limit_n, robot.joint_names,
            )  # fmt: skip
            if safety_event is not None and safety.stop:
                last = k + 1
                break
        if progress is not None and k % 100 == 0:
            progress(k, n_steps)
    if progress is not None:
        progress(n_steps, n_steps)
    cut = slice(0, last)
    target = np.asarray(box_target, float) if box_target is not None else box[last - 1].copy()
    return SimResult(
        t=t_grid[cut],
        q=rec["q"][cut],
        v=rec["v"][cut],
        a=rec["a"][cut],
        tau=rec["tau"][cut],
        tau_saturated=rec_sat[cut],
        q_ref=ref.q[cut],
        v_ref=ref.v[cut],
        a_ref=ref.a[cut],
        box_pose=box[cut],
        box_target=target,
        tool_pos_left=tool_l[cut],
        tool_pos_right=tool_r[cut],
        wrench_left=wr_l[cut],
        wrench_right=wr_r[cut],
        compute_time_s=compute_s[cut],
        joint_names=robot.joint_names,
        groups={k: tuple(v) for k, v in robot.groups.items()},
        pairs=robot.pairs,
        mirror=np.asarray(robot.mirror),
        a_max=np.asarray(lim.a_max),
        v_max=np.asarray(lim.v_max),
        tau_max=np.asarray(lim.tau_max),
        controller=controller.name,
        seed=int(seed),
        dt_control_s=float(control_dt_s),
        scenario=scenario or {},
        info={
            "safety_stop": safety_event,
            "completed": last == n_steps,
            "physics_dt_s": float(physics_dt_s),
            "settle_s": float(settle_s),
            "mass_factors": plant.mass_factors,
            "controller": controller.describe(),
        },
    )


def _check_safety(
    t: float,
    state: Any,
    saturated: NDArray[np.bool_],
    sat_run: NDArray[np.int_],
    a_stop: NDArray[np.float64],
    sat_steps: int,
    grip_limit_n: float,
    names: tuple[str, ...],
) -> dict[str, Any] | None:
    over = np.abs(state.a) > a_stop
    if over.any():
        i = int(np.flatnonzero(over)[0])
        return {"reason": "acceleration", "t": t, "joint": names[i], "value": float(state.a[i])}
    sat_run[:] = np.where(saturated, sat_run + 1, 0)
    long = sat_run > sat_steps
    if long.any():
        i = int(np.flatnonzero(long)[0])
        return {"reason": "torque_saturation", "t": t, "joint": names[i], "value": 0.0}
    for side, wrench in (("left", state.wrench_left), ("right", state.wrench_right)):
        f = wrench[:3]
        force = float(np.sqrt(f @ f))
        if force > grip_limit_n:
            return {"reason": "grip_force", "t": t, "joint": side, "value": force}
    return None
