"""A synthetic record of a four-joint dual-arm run (the lower and upper joints of both arms).

The figure, report and grasp tests build their runs on it: known angles, references and
accelerations in, a :class:`~dualarm.sim.SimResult` out, with the robot's facts fixed here.
"""

import numpy as np

from dualarm.sim import SimResult

NAMES = ("arm_left_joint_2_l", "arm_left_joint_4_u", "arm_right_joint_2_l", "arm_right_joint_4_u")
A_MAX = np.array([3.0, 4.0, 3.0, 4.0])  # [rad/s^2]
DT_S = 0.01  # [s]


def four_joint_result(q, q_ref, a, *, controller, seed, scenario, channels=None, info=None):
    """A result with these angles, references and accelerations [rad, rad/s^2], shape (n, 4).

    Velocities and torques are zero, nothing saturates, the measured angle is the true one;
    ``channels`` maps a channel's name to ``(columns, values)``; ``scenario`` is its JSON data.
    """
    zeros = np.zeros_like(q)
    channels = channels or {}
    return SimResult(
        t=(np.arange(len(q)) + 1) * DT_S,
        q=q,
        v=zeros,
        a=a,
        tau=zeros,
        tau_saturated=np.zeros(q.shape, dtype=bool),
        accel_limited=np.zeros(q.shape, dtype=bool),
        q_ref=q_ref,
        v_ref=zeros,
        a_ref=zeros,
        q_meas=q,
        v_meas=zeros,
        channels={name: values for name, (_, values) in channels.items()},
        channel_columns={name: columns for name, (columns, _) in channels.items()},
        compute_time_s=np.full(len(q), 2e-5),
        joint_names=NAMES,
        groups={"left": (0, 1), "right": (2, 3)},
        pairs=((0, 2), (1, 3)),
        mirror=np.array([1.0, -1.0]),
        a_max=A_MAX,
        v_max=np.full(4, 2.0),
        tau_max=np.full(4, 100.0),
        controller=controller,
        seed=seed,
        control_dt_s=DT_S,
        scenario=scenario,
        info=info or {},
    )
