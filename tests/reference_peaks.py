"""Peaks of a box path's segments, sampled so that no sample sits on a jump.

A box path's acceleration ``Q''(u) u'^2 + Q'(u) u''`` jumps where u'' switches sign (at half
the segment) and drops to 0 where the segment ends. A sample exactly there lands on either side
by the rounding of ``t_start + tau``, which differs between machines (with the OpenBLAS kernel
that these machines force, ``OPENBLAS_CORETYPE=Haswell``, the IK's last digits move the
segment's start and duration by 1e-9 and the half-way sample lands on the other side). So the
peaks here are the fine grid plus both sides of each jump, taken ``SIDE_S`` away from it.
"""

import numpy as np

FINE = 20001  # samples per segment: the planner's own 2001 are every tenth of them
SIDE_S = 1e-11  # [s] from a jump: far above the rounding of t (1e-16), far below any change
# of the acceleration (the reference's jerk, < 1e4 rad/s^3, moves it by < 1e-7 rad/s^2 there)

AT_LIMIT_BELOW = 1e-9
"""How far below its limit the limiting joint may peak: the planner makes one of its own
samples of each segment land on the limit, up to the rounding of ``sqrt`` and a square."""

AT_LIMIT_ABOVE = 1e-4
"""How far above: the planner's stated accuracy (``plan_box_path``): it holds the limits on
2001 samples of each segment and both sides of the switch; between its samples the spline's
curvature may lift the peak by at most this (2.2e-5 is the largest seen, E4's trial 20)."""


def segment_peaks(traj, seg, a_lim, v_lim):
    """Peak |a| / a_lim and |v| / v_lim over one moving segment, per joint."""
    big_t = seg.duration
    local = np.concatenate(
        [
            big_t * np.linspace(0.0, 1.0, FINE)[:-1],
            [0.5 * big_t - SIDE_S, 0.5 * big_t + SIDE_S, big_t - SIDE_S],
        ]
    )
    s = traj.sample(seg.t_start + local)
    accel = np.abs(s.a).max(axis=0) / np.asarray(a_lim)
    vel = np.abs(s.v).max(axis=0) / np.asarray(v_lim)
    return accel, vel


def at_limit(peak):
    """Whether a peak ratio is on its limit, within the planner's accuracy."""
    return 1.0 - AT_LIMIT_BELOW <= peak <= 1.0 + AT_LIMIT_ABOVE
