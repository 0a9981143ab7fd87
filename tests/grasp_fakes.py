"""A synthetic friction-grasp run with known channels, and the grasp section's runs of it."""

import numpy as np

import dualarm.metrics as m
from dualarm.experiments.grasp import GRASP_ARMS, PID_ARM, GraspOutcome
from dualarm.experiments.paper import SCENARIOS
from dualarm.tasks import handling_metrics
from synthetic_run import A_MAX, DT_S, four_joint_result

STEPS = 200  # 2 s
SETPOINT_N = 150.0
GRASP_INFO = {
    "mode": "friction",
    "friction": 0.8,
    "squeeze_setpoint_n": SETPOINT_N,
    "violation_stop_s": 0.05,
    "normal_box": {"left": [0.0, 1.0, 0.0], "right": [0.0, -1.0, 0.0]},
    "pad_half_m": {"left": [0.04, 0.005, 0.04], "right": [0.04, 0.005, 0.04]},
}


def friction_run(
    scenario,
    seed=0,
    slip_steps=(),
    excess=(),
    n_left=150.0,
    n_right=150.0,
    error=1e-4,
    controller="composite",
):
    """A 2 s friction-grasp run with known channels.

    The pads sit on the box's +y / -y faces, the box and pads unrotated; each pad presses with
    ``n_left`` / ``n_right`` [N] (the squeeze is their mean). The left pad slides 1 mm along
    the box's x in each step of ``slip_steps`` (the right one stays); some joint's executed
    |a| is 1.5 a_max at each step of ``excess``; the tracking error is ``error`` everywhere.
    """
    t = (np.arange(STEPS) + 1) * DT_S
    q_ref = np.outer(np.sin(t), [0.1, 0.2, -0.1, -0.2])
    q = q_ref + error
    a = 0.2 * np.outer(np.ones(STEPS), A_MAX)
    for k in excess:
        a[k, 1] = 1.5 * A_MAX[1]
    x_left = 1e-3 * np.cumsum(np.isin(np.arange(STEPS), slip_steps))
    ident = np.tile([1.0, 0.0, 0.0, 0.0], (STEPS, 1))
    pad_left = np.column_stack([x_left, np.full(STEPS, 0.2), np.zeros(STEPS), ident])
    pad_right = np.column_stack([np.zeros(STEPS), np.full(STEPS, -0.2), np.zeros(STEPS), ident])
    force = np.zeros((STEPS, 6))
    wrench_left, wrench_right = force.copy(), force.copy()
    wrench_left[:, 1] = -n_left  # on the box, against the +y face's outward normal
    wrench_right[:, 1] = n_right
    pose = ("x", "y", "z", "qw", "qx", "qy", "qz")
    channels = {
        "box_pose": np.column_stack([np.zeros((STEPS, 3)), ident]),
        "pad_pose_left": pad_left,
        "pad_pose_right": pad_right,
        "wrench_left": wrench_left,
        "wrench_right": wrench_right,
        "tool_pos_left": np.tile([0.0, 0.2, 0.0], (STEPS, 1)),
        "tool_pos_right": np.tile([0.0, -0.2, 0.0], (STEPS, 1)),
        "pad_contacts": np.full((STEPS, 2), 4.0),
    }
    wrench = ("fx", "fy", "fz", "mx", "my", "mz")
    columns = {
        "box_pose": pose,
        "pad_pose_left": pose,
        "pad_pose_right": pose,
        "wrench_left": wrench,
        "wrench_right": wrench,
        "tool_pos_left": ("x", "y", "z"),
        "tool_pos_right": ("x", "y", "z"),
        "pad_contacts": ("left", "right"),
    }
    res = four_joint_result(
        q,
        q_ref,
        a,
        controller=controller,
        seed=seed,
        scenario={"name": scenario, "safety": {"grip_force_limit_n": 200.0}},
        channels={name: (columns[name], values) for name, values in channels.items()},
        info={
            "task": {"kind": "handling", "box_target": [0, 0, 0, 1, 0, 0, 0], "grasp": GRASP_INFO}
        },
    )
    return res.with_metrics({**m.compute_all(res), **handling_metrics.compute_all(res)})


def outcomes_and_welds(slip_steps=(50,), excess=(), seed=0):
    """Every arm on both scenarios (PID with the ``excess``), and their weld counterparts."""
    outcomes, weld = [], {}
    for arm in GRASP_ARMS:
        for scenario in SCENARIOS:
            pid = arm == PID_ARM
            res = friction_run(
                scenario, seed, slip_steps, excess if pid else (), error=4e-4 if pid else 1.5e-4
            )
            outcomes.append(GraspOutcome((arm, scenario, seed), res))
            variant = GRASP_ARMS[arm].variant
            weld[(variant, scenario, seed)] = friction_run(scenario, seed, error=1e-4)
    return outcomes, weld
