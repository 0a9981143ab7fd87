"""The handling task's own metrics: pure functions of a SimResult's box channels.

They read the channels the handling task records (``box_pose``, ``tool_pos_left``,
``tool_pos_right``, ``wrench_left``, ``wrench_right``) and the target pose in
``res.info["task"]["box_target"]``. A record of T = 0 steps gives NaN.

With a table (``table_force`` recorded) the squeeze is taken over the whole record, the pick
dwell on the table included: the grippers are closed on the box there, and whatever they
squeeze it with is a real squeeze (the table pushes up and holds it by friction, which changes
the net gripper force, not its squeezing part ``0.5 (f_R - f_L) . u``). On the table the welds
carry next to nothing, so that part of the record adds small values to the RMS.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError
from dualarm.sim.result import SimResult
from dualarm.tasks.box import SIDES
from dualarm.tasks.grasp_hold import (
    DROP_SLIP_M,
    friction_margin,
    pad_face_corners,
    quat_rows_to_matrices,
    slip_m,
)

__all__ = [
    "FRICTION_METRICS",
    "HANDLING_METRICS",
    "box_dropped",
    "box_target",
    "compute_all",
    "friction_margin_min",
    "friction_margin_series",
    "internal_force_error_rms_n",
    "internal_force_max_n",
    "internal_force_rms_n",
    "internal_force_series_n",
    "object_orientation_error_final_deg",
    "object_position_error_final_m",
    "slip_max_mm",
    "slip_series_mm",
    "squeeze_setpoint_n",
]

_NAN = float("nan")


def _channel(res: SimResult, name: str) -> NDArray[np.float64]:
    if name not in res.channels:
        raise ConfigError(
            f"the result has no channel {name!r} (channels: {', '.join(res.channels) or 'none'});"
            " handling metrics need a handling-task run"
        )
    return res.channels[name]


def box_target(res: SimResult) -> NDArray[np.float64]:
    """The target box pose (x, y, z, qw, qx, qy, qz) the handling task stored in the result."""
    task = res.info.get("task") or {}
    if "box_target" not in task:
        raise ConfigError("the result's info['task'] has no 'box_target' (not a handling run)")
    return np.asarray(task["box_target"], dtype=float)


def _rms(x: NDArray[np.float64]) -> float:
    if x.size == 0:
        return _NAN
    return float(np.sqrt(np.mean(np.square(x))))


def internal_force_series_n(res: SimResult) -> NDArray[np.float64]:
    """Squeeze force through the box at each step [N], shape (T,).

    With ``u = (p_L - p_R) / |p_L - p_R|`` the unit vector from the right grasp point to the
    left one and ``f_L``, ``f_R`` the forces the grippers exert ON THE BOX,
    ``f_int = 0.5 (f_R - f_L) . u``: positive when the grippers push into the box (squeeze),
    negative when they pull it apart. (For two contacts, ``0.5 (f_L - f_R)`` is the part of the
    grasp force that does not change the net force on the box.) Steps where the two grasp
    points coincide have no grasp axis and give NaN.
    """
    axis = _channel(res, "tool_pos_left") - _channel(res, "tool_pos_right")
    dist = np.linalg.norm(axis, axis=1)
    ok = dist > 0.0
    u = np.zeros_like(axis)
    u[ok] = axis[ok] / dist[ok, None]
    force = _channel(res, "wrench_right")[:, :3] - _channel(res, "wrench_left")[:, :3]
    f_int = 0.5 * np.einsum("ij,ij->i", force, u)
    f_int[~ok] = _NAN
    return f_int


def internal_force_rms_n(res: SimResult) -> float:
    """RMS over time of the squeeze force ``f_int`` (see :func:`internal_force_series_n`) [N]."""
    return _rms(internal_force_series_n(res))


def internal_force_max_n(res: SimResult) -> float:
    """Largest ``|f_int|`` over time (see :func:`internal_force_series_n`) [N]."""
    f_int = internal_force_series_n(res)
    return float(np.max(np.abs(f_int))) if f_int.size else _NAN


def object_position_error_final_m(res: SimResult) -> float:
    """Distance between the final box position and the target position [m]."""
    pose = _channel(res, "box_pose")
    if res.n_steps == 0:
        return _NAN
    return float(np.linalg.norm(pose[-1, :3] - box_target(res)[:3]))


def _quat_angle_rad(q1: NDArray[np.float64], q2: NDArray[np.float64]) -> float:
    """Angle of the rotation taking unit quaternion ``q2`` to ``q1`` (w, x, y, z), in [0, pi]."""
    n1, n2 = np.linalg.norm(q1), np.linalg.norm(q2)
    if not (n1 > 0.0 and n2 > 0.0):
        return _NAN
    a, b = q1 / n1, q2 / n2
    w = abs(float(np.dot(a, b)))  # |w| of conj(b) * a; q and -q are the same rotation
    vec = b[0] * a[1:] - a[0] * b[1:] - np.cross(b[1:], a[1:])  # vector part of conj(b) * a
    return 2.0 * float(np.arctan2(np.linalg.norm(vec), w))


def object_orientation_error_final_deg(res: SimResult) -> float:
    """Rotation angle between the final box orientation and the target's [deg], in [0, 180]."""
    pose = _channel(res, "box_pose")
    if res.n_steps == 0:
        return _NAN
    return float(np.degrees(_quat_angle_rad(pose[-1, 3:], box_target(res)[3:])))


def _friction_info(res: SimResult) -> dict[str, Any]:
    grasp = (res.info.get("task") or {}).get("grasp")
    if not grasp or grasp.get("mode") != "friction":
        raise ConfigError(
            "the result's info['task'] has no friction grasp (task.grasp.mode = 'friction'); "
            "slip, drop and friction metrics need one"
        )
    return dict(grasp)


def squeeze_setpoint_n(res: SimResult) -> float:
    """The friction grasp's squeeze set-point [N] (``task.grasp.squeeze_n`` resolved)."""
    return float(_friction_info(res)["squeeze_setpoint_n"])


def internal_force_error_rms_n(res: SimResult) -> float:
    """RMS over time of ``f_int - squeeze_setpoint_n`` [N] (:func:`internal_force_series_n`)."""
    return _rms(internal_force_series_n(res) - squeeze_setpoint_n(res))


def slip_series_mm(res: SimResult) -> NDArray[np.float64]:
    """Slip of each pad over the box since the first recorded step [mm], shape (T, 2).

    The largest displacement, over the four corners of the pad's contact patch, of the pad
    relative to the box in the face plane (channels ``pad_pose_left``/``_right``: the pad
    frame in the box frame); the component along the face normal (the contact's compression)
    is left out. The corners make a twist about the grasp axis count too.
    """
    info = _friction_info(res)
    out = np.zeros((res.n_steps, 2))
    for k, side in enumerate(SIDES):
        normal = np.asarray(info["normal_box"][side], dtype=float)
        corners = pad_face_corners(np.asarray(info["pad_half_m"][side], dtype=float), normal)
        out[:, k] = 1e3 * slip_m(_channel(res, f"pad_pose_{side}"), corners, normal)
    return out


def slip_max_mm(res: SimResult) -> float:
    """Largest slip of the box relative to either pad over the run [mm] (:func:`slip_series_mm`)."""
    slip = slip_series_mm(res)
    return float(slip.max()) if slip.size else _NAN


def box_dropped(res: SimResult) -> float:
    """1 when the grasp lost the box, else 0.

    Dropped: a pad has slid more than :data:`~dualarm.tasks.grasp_hold.DROP_SLIP_M` over the box,
    or has had no contact with it (``pad_contacts`` 0) for longer than the grasp's
    ``violation_stop_s`` (the same rule as the safety stop "dropped").
    """
    if res.n_steps == 0:
        return _NAN
    slid = bool((slip_series_mm(res) > 1e3 * DROP_SLIP_M).any())
    limit_s = float(_friction_info(res)["violation_stop_s"])
    t = np.asarray(res.t, dtype=float)
    lost = False
    for k in range(2):
        off = _channel(res, "pad_contacts")[:, k] <= 0
        if off.any():
            # the start of each run of steps without contact, and how long it lasted
            edges = np.flatnonzero(np.diff(np.r_[0, off.astype(int), 0]))
            starts, ends = edges[::2], edges[1::2] - 1
            lost = lost or bool((t[ends] - t[starts] > limit_s).any())
    return 1.0 if (lost or slid) else 0.0


def friction_margin_series(res: SimResult) -> NDArray[np.float64]:
    """Available over needed friction of each pad, ``mu N / |T|``, at each step, shape (T, 2).

    ``N`` and ``T`` are the normal and tangential parts of the pad's force on the box
    (``wrench_left``/``_right``) on its face's normal (the box pose's rotation of the face
    normal); 0 when the pad has no normal force (:func:`~dualarm.tasks.grasp_hold.friction_margin`).
    """
    info = _friction_info(res)
    rot = quat_rows_to_matrices(_channel(res, "box_pose")[:, 3:])
    out = np.zeros((res.n_steps, 2))
    for k, side in enumerate(SIDES):
        normal_w = rot @ np.asarray(info["normal_box"][side], dtype=float)
        force = _channel(res, f"wrench_{side}")[:, :3]
        out[:, k] = friction_margin(force, normal_w, float(info["friction"]))
    return out


def friction_margin_min(res: SimResult) -> float:
    """The smallest ratio of available to needed friction over the run and both pads [-]."""
    margin = friction_margin_series(res)
    return float(margin.min()) if margin.size else _NAN


FRICTION_METRICS: Mapping[str, Callable[[SimResult], float]] = MappingProxyType(
    {
        "squeeze_setpoint_n": squeeze_setpoint_n,
        "internal_force_error_rms_n": internal_force_error_rms_n,
        "slip_max_mm": slip_max_mm,
        "box_dropped": box_dropped,
        "friction_margin_min": friction_margin_min,
    }
)
"""The friction grasp's metrics, by name (read-only): only for a friction-grasp run."""


HANDLING_METRICS: Mapping[str, Callable[[SimResult], float]] = MappingProxyType(
    {
        "internal_force_rms_n": internal_force_rms_n,
        "internal_force_max_n": internal_force_max_n,
        "object_position_error_final_m": object_position_error_final_m,
        "object_orientation_error_final_deg": object_orientation_error_final_deg,
    }
)
"""The handling task's metrics, by name (read-only)."""


def compute_all(res: SimResult) -> dict[str, float]:
    """Every metric of :data:`HANDLING_METRICS`, and of :data:`FRICTION_METRICS` if friction.

    A weld run has no friction keys: its metrics are what they were before the friction grasp.
    """
    out = {name: float(fn(res)) for name, fn in HANDLING_METRICS.items()}
    grasp = (res.info.get("task") or {}).get("grasp") or {}
    if grasp.get("mode") == "friction":
        out.update({name: float(fn(res)) for name, fn in FRICTION_METRICS.items()})
    return out
