"""The friction grasp's squeeze set-point from the friction cone: shares, accelerations.

The set-point ``"auto"`` (:func:`auto_squeeze_n`) is the least squeeze that holds the box by
friction under the largest acceleration the box path asks for (:func:`plan_accel_mps2`) and
the scenario's disturbances, on the pad that carries the larger share of the load
(:func:`load_share`, the lever rule on the centre of mass), times a safety margin. A centre of
mass off the grasp axis (:func:`twist_lever_m`) also twists the pads about the axis; a pad's
patch resists a twist only by the friction at its corners, so the twist counts against the
same friction as the shear (:func:`needed_friction_n`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from dualarm.tasks.box import BoxSpec

__all__ = [
    "auto_squeeze_n",
    "load_share",
    "needed_friction_n",
    "patch_radius_m",
    "plan_accel_mps2",
    "twist_lever_m",
]


def load_share(grasp: Mapping[str, NDArray[np.float64]], box: BoxSpec) -> dict[str, float]:
    """Lever rule: the left pad's share is where the centre of mass lies between the pads.

    With ``p_L``, ``p_R`` the grasp points and ``c`` the centre of mass (box frame), the left
    share is ``s = (c - p_R) . (p_L - p_R) / |p_L - p_R|^2`` clipped to [0, 1], the right's
    ``1 - s``: the two shares of the weight then make no moment about the centre of mass's
    projection on the grasp axis.
    """
    p_l, p_r = grasp["left"][:3, 3], grasp["right"][:3, 3]
    axis = p_l - p_r
    c = np.asarray(box.com_offset_m, dtype=float)
    s = float(np.clip((c - p_r) @ axis / (axis @ axis), 0.0, 1.0))
    return {"left": s, "right": 1.0 - s}


def twist_lever_m(
    grasp: Mapping[str, NDArray[np.float64]],
    box: BoxSpec,
    box_waypoints: NDArray[np.float64],
) -> tuple[float, float]:
    """The levers of the box's load about the grasp axis (through both grasp points) [m].

    A load ``W`` along the unit direction ``e`` (box frame) at the centre of mass ``c`` twists
    the box about the axis ``u`` by ``W ((c - p) x e) . u``. Returns:

    - the weight's lever: the largest ``|((c - p) x e_g) . u|`` over the box path's
      waypoints (world poses), ``e_g`` gravity's direction in the box frame there (0 for a
      centre of mass straight below or above the axis of a level box);
    - the lever of a load in any direction: the centre of mass's distance from the axis.
    """
    p_l, p_r = grasp["left"][:3, 3], grasp["right"][:3, 3]
    axis = (p_l - p_r) / np.linalg.norm(p_l - p_r)
    d = np.asarray(box.com_offset_m, dtype=float) - p_r
    across = float(np.linalg.norm(d - (d @ axis) * axis))
    down = np.array([0.0, 0.0, -1.0])
    weight = max(abs(float(np.cross(d, pose[:3, :3].T @ down) @ axis)) for pose in box_waypoints)
    return weight, across


def patch_radius_m(pad_size_m: tuple[float, float]) -> float:
    """The distance of a pad patch's corners from its centre [m]: ``sqrt(a^2 + b^2) / 2``."""
    return 0.5 * float(np.hypot(*pad_size_m))


def needed_friction_n(  # noqa: PLR0913 - the friction cone's inputs
    box: BoxSpec,
    friction: float,
    share: float,
    accel_mps2: float,
    gravity_mps2: float = 9.81,
    levers_m: tuple[float, float] = (0.0, 0.0),
    patch_radius_m: float = np.inf,
) -> float:
    """The least squeeze that holds the box against shear and twist [N].

    The pad that carries ``share`` of the box's load takes the shear ``F = share m (g + a)``
    and, with the same share, the twist ``M = share m (g l_g + a l_a)`` about the grasp axis
    (``levers_m = (l_g, l_a)``, :func:`twist_lever_m`). Its four patch corners
    (``patch_radius_m`` from the centre, the squeeze N shared evenly) give at most ``mu N``
    of shear alone or ``mu N r`` of twist alone; both together need
    ``mu N >= sqrt(F^2 + (M / r)^2)`` (the corners' friction limit surface, elliptic).
    Without levers it is ``share m (g + a) / mu``, for an even share ``m (g + a) / (2 mu)``:
    65.4 N for 12 kg at mu = 0.9 and a = 0.
    """
    shear = share * box.mass_kg * (gravity_mps2 + accel_mps2)
    twist = share * box.mass_kg * (gravity_mps2 * levers_m[0] + accel_mps2 * levers_m[1])
    return float(np.hypot(shear, twist / patch_radius_m)) / friction


def auto_squeeze_n(  # noqa: PLR0913 - the friction cone's inputs
    box: BoxSpec,
    friction: float,
    share: float,
    plan_accel_mps2: float,
    disturbance_mps2: float,
    margin: float,
    levers_m: tuple[float, float] = (0.0, 0.0),
    patch_radius_m: float = np.inf,
) -> float:
    """The "auto" set-point: :func:`needed_friction_n` at the worst acceleration, times margin.

    Args:
        box: the box.
        friction: mu [-].
        share: the larger pad's share of the load [-].
        plan_accel_mps2: the largest planned acceleration of the box [m/s^2].
        disturbance_mps2: the largest base acceleration of the scenario (vibration amplitude
            plus shock peak) [m/s^2].
        margin: the safety factor [-] >= 1.
        levers_m: the weight's and any load's lever about the grasp axis [m]
            (:func:`twist_lever_m`).
        patch_radius_m: the pads' corner radius [m] (:func:`patch_radius_m`).
    """
    accel = plan_accel_mps2 + disturbance_mps2
    return margin * needed_friction_n(
        box, friction, share, accel, levers_m=levers_m, patch_radius_m=patch_radius_m
    )


def plan_accel_mps2(
    box: BoxSpec,
    box_waypoints: NDArray[np.float64],
    durations_s: NDArray[np.float64],
) -> float:
    """The largest acceleration the box path asks of the grasp [m/s^2].

    Each segment moves the box on a straight line (slerp in orientation) with a triangular
    path acceleration ``u'' = +-4 / T^2``: the linear acceleration is ``|dp| 4 / T^2`` and
    the angular ``|dtheta| 4 / T^2``. The rotation is counted as the linear acceleration it
    gives at the box's largest radius of gyration ``rho = sqrt(I_max / m)``.
    """
    rho = float(np.sqrt(np.max(box.inertia_kgm2()) / box.mass_kg))
    worst = 0.0
    for k, big_t in enumerate(np.asarray(durations_s, dtype=float)):
        a, b = box_waypoints[k], box_waypoints[k + 1]
        rel = a[:3, :3].T @ b[:3, :3]
        angle = float(np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)))
        dp = float(np.linalg.norm(b[:3, 3] - a[:3, 3]))
        worst = max(worst, (dp + rho * angle) * 4.0 / big_t**2)
    return worst
