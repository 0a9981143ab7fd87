"""Metrics: pure functions of a :class:`~dualarm.sim.result.SimResult` (docs/metrics.md).

Every metric has the signature ``metric(res, joints=None) -> float`` (``accel_limit_violations``
returns an int) and reads nothing but ``res``. ``joints`` selects the joints a metric looks at:

- ``None`` (default): every joint, in joint order (the same as ``"all"``): torso included,
  since a metric that skips a joint cannot show that joint's limit broken;
- a group name: ``"arm"`` (left + right), ``"all"`` (every joint), or any key of
  ``res.groups`` (``"left"``, ``"right"``, ``"torso"``, maybe ``"carrier"``);
- a joint name, a joint index, or a sequence of joint names and/or indices.

Unknown names raise :class:`~dualarm.errors.ConfigError` listing the valid ones.

Pair-based metrics (``lr_*``) use the pairs ``(left_i, right_i)`` with at least one joint in
the selection, so ``"left"``, ``"right"``, ``"arm"`` and ``None`` all give every pair and a
subset of left joints (or of right joints) gives the matching subset of pairs; ``None`` and
``"all"`` give every pair. When no pair
is selected (e.g. ``"torso"``) they return NaN ("does not apply").

The compute-time metrics do not depend on joints; they accept ``joints`` for a uniform
signature and still check it. A task's own metrics (the handling task's squeeze and final box
errors) are the task's (``Task.metrics``, e.g. :mod:`dualarm.tasks.handling_metrics`).

A metric over an empty record (T = 0; T < 2 for ``chattering_index``) returns NaN, except the
violation count, which is 0.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError
from dualarm.sim.result import SimResult

__all__ = [
    "METRICS",
    "METRIC_NAMES",
    "JointSelection",
    "accel_limit_violations",
    "accel_peak_ratio",
    "BREAKDOWN_METRICS",
    "chattering_index",
    "group_breakdown",
    "compute_all",
    "control_compute_us_p50",
    "control_compute_us_p99",
    "lr_accel_mismatch_rms",
    "lr_sync_error_rms_rad",
    "select_joints",
    "select_pairs",
    "torque_rms_nm",
    "torque_saturation_fraction",
    "tracking_error_max_rad",
    "tracking_error_mean_rad",
    "tracking_error_rms_rad",
]

JointSelection = str | int | Sequence[str | int] | None
"""What ``joints`` may be: None, a group name, a joint name or index, or a sequence of them."""

_NAN = float("nan")


# ---------------------------------------------------------------------- selection


def select_joints(res: SimResult, joints: JointSelection = None) -> tuple[int, ...]:
    """Joint indices picked by ``joints`` (see the module docstring), in the order given.

    Raises:
        ConfigError: unknown group or joint name, index out of range, or an empty selection.

    """
    if joints is None:
        selected = tuple(range(res.nv))
        what = "every joint"
    elif isinstance(joints, str):
        selected = _group_or_joint(res, joints)
        what = f"joints={joints!r}"
    elif isinstance(joints, (int, np.integer)) and not isinstance(joints, bool):
        selected = (_index(res, joints),)
        what = f"joints={joints!r}"
    elif isinstance(joints, Sequence) or isinstance(joints, np.ndarray):
        selected = tuple(_one_joint(res, item) for item in joints)
        what = f"joints={list(joints)!r}"
    else:
        raise ConfigError(
            f"joints must be None, a group name, a joint name or index, or a sequence of "
            f"names/indices; got {joints!r}"
        )
    if not selected:
        raise ConfigError(f"{what} selects no joints; groups: {_group_text(res)}")
    return tuple(selected)


def select_pairs(res: SimResult, joints: JointSelection = None) -> tuple[int, ...]:
    """Indices into ``res.pairs`` of the pairs with at least one joint in the selection."""
    chosen = set(select_joints(res, joints))
    return tuple(k for k, (li, ri) in enumerate(res.pairs) if li in chosen or ri in chosen)


def _group_names(res: SimResult) -> list[str]:
    return ["arm", "all", *[g for g in res.groups if g not in ("arm", "all")]]


def _group_text(res: SimResult) -> str:
    return ", ".join(_group_names(res))


def _group_or_joint(res: SimResult, name: str) -> tuple[int, ...]:
    if name == "arm":
        return res.arm_joints
    if name == "all":
        return tuple(range(res.nv))
    if name in res.groups:
        return tuple(res.groups[name])
    if name in res.joint_names:
        return (res.joint_names.index(name),)
    raise ConfigError(
        f"unknown joint selection {name!r}; valid groups: {_group_text(res)}; "
        f"valid joints: {', '.join(res.joint_names)}"
    )


def _index(res: SimResult, value: int | np.integer) -> int:
    if not 0 <= int(value) < res.nv:
        raise ConfigError(f"joint index must be in [0, {res.nv - 1}], got {int(value)}")
    return int(value)


def _one_joint(res: SimResult, item: object) -> int:
    if isinstance(item, str):
        if item not in res.joint_names:
            raise ConfigError(f"unknown joint {item!r}; valid joints: {', '.join(res.joint_names)}")
        return res.joint_names.index(item)
    if isinstance(item, (int, np.integer)) and not isinstance(item, bool):
        return _index(res, item)
    raise ConfigError(f"joint must be a name (str) or an index (int), got {item!r}")


def _rms(x: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else _NAN


# ---------------------------------------------------------------------- tracking


def _abs_error(res: SimResult, joints: JointSelection) -> NDArray[np.float64]:
    idx = list(select_joints(res, joints))
    return np.abs(res.q[:, idx] - res.q_ref[:, idx])


def tracking_error_mean_rad(res: SimResult, joints: JointSelection = None) -> float:
    """Mean of ``|q - q_ref|`` over time and the selected joints [rad] (m for prismatic)."""
    err = _abs_error(res, joints)
    return float(np.mean(err)) if err.size else _NAN


def tracking_error_max_rad(res: SimResult, joints: JointSelection = None) -> float:
    """Largest ``|q - q_ref|`` over time and the selected joints [rad]."""
    err = _abs_error(res, joints)
    return float(np.max(err)) if err.size else _NAN


def tracking_error_rms_rad(res: SimResult, joints: JointSelection = None) -> float:
    """RMS of ``q - q_ref`` over time and the selected joints [rad]."""
    return _rms(_abs_error(res, joints))


# ---------------------------------------------------------------------- acceleration limits


def _accel_ratio(res: SimResult, joints: JointSelection) -> NDArray[np.float64]:
    idx = list(select_joints(res, joints))
    return np.abs(res.a[:, idx]) / res.a_max[idx]


def accel_limit_violations(res: SimResult, joints: JointSelection = None) -> int:
    """Count of joint-samples with executed ``|a| > a_max`` (strict), over time and joints.

    ``res.a`` holds each period's substep of largest magnitude, so a period counts once per
    joint when any of its physics substeps broke that joint's limit.
    """
    idx = list(select_joints(res, joints))
    return int(np.count_nonzero(np.abs(res.a[:, idx]) > res.a_max[idx]))


def accel_peak_ratio(res: SimResult, joints: JointSelection = None) -> float:
    """``max |a| / a_max`` over time and the selected joints (dimensionless; > 1: violated)."""
    ratio = _accel_ratio(res, joints)
    return float(np.max(ratio)) if ratio.size else _NAN


# ---------------------------------------------------------------------- left/right balance


def _pair_columns(
    res: SimResult, joints: JointSelection
) -> tuple[list[int], list[int], NDArray[np.float64]]:
    chosen = select_pairs(res, joints)
    left = [res.pairs[k][0] for k in chosen]
    right = [res.pairs[k][1] for k in chosen]
    return left, right, res.mirror[list(chosen)]


def lr_accel_mismatch_rms(res: SimResult, joints: JointSelection = None) -> float:
    """RMS over time and pairs of ``(a_left - mirror * a_right) / a_max_left`` (dimensionless).

    Zero when the right arm's measured acceleration is the exact mirror image of the left's.
    NaN when the selection contains no pair.
    """
    left, right, mirror = _pair_columns(res, joints)
    if not left:
        return _NAN
    diff = (res.a[:, left] - mirror * res.a[:, right]) / res.a_max[left]
    return _rms(diff)


def lr_sync_error_rms_rad(res: SimResult, joints: JointSelection = None) -> float:
    """RMS over time and pairs of ``e_left - mirror * e_right``, ``e = q - q_ref`` [rad].

    Zero when both arms deviate from their references as mirror images (synchronised).
    NaN when the selection contains no pair.
    """
    left, right, mirror = _pair_columns(res, joints)
    if not left:
        return _NAN
    err = res.q - res.q_ref
    return _rms(err[:, left] - mirror * err[:, right])


# ---------------------------------------------------------------------- torque


def torque_rms_nm(res: SimResult, joints: JointSelection = None) -> float:
    """RMS of the commanded torque over time and the selected joints [N m] (N for prismatic)."""
    idx = list(select_joints(res, joints))
    return _rms(res.tau[:, idx])


def torque_saturation_fraction(res: SimResult, joints: JointSelection = None) -> float:
    """Fraction of joint-samples (time x selected joints) whose command was clipped, in [0, 1]."""
    idx = list(select_joints(res, joints))
    sat = res.tau_saturated[:, idx]
    return float(np.mean(sat)) if sat.size else _NAN


def chattering_index(res: SimResult, joints: JointSelection = None) -> float:
    """Mean over steps and selected joints of ``|tau[k+1] - tau[k]| / tau_max`` (dimensionless).

    The average per-step torque change as a fraction of the torque limit; NaN for T < 2.
    """
    idx = list(select_joints(res, joints))
    if res.n_steps < 2:
        return _NAN
    return float(np.mean(np.abs(np.diff(res.tau[:, idx], axis=0)) / res.tau_max[idx]))


# ---------------------------------------------------------------------- compute time


def _compute_percentile_us(res: SimResult, percent: float) -> float:
    if res.n_steps == 0:
        return _NAN
    return float(np.percentile(res.compute_time_s, percent) * 1e6)


def control_compute_us_p50(res: SimResult, joints: JointSelection = None) -> float:
    """Median wall time of a controller call [us] (numpy's linear-interpolation percentile)."""
    select_joints(res, joints)
    return _compute_percentile_us(res, 50.0)


def control_compute_us_p99(res: SimResult, joints: JointSelection = None) -> float:
    """99th percentile of the controller call wall time [us] (linear interpolation)."""
    select_joints(res, joints)
    return _compute_percentile_us(res, 99.0)


# ---------------------------------------------------------------------- registry

MetricFunction = Callable[[SimResult, JointSelection], float]

METRICS: Mapping[str, MetricFunction] = MappingProxyType(
    {
        "tracking_error_mean_rad": tracking_error_mean_rad,
        "tracking_error_max_rad": tracking_error_max_rad,
        "tracking_error_rms_rad": tracking_error_rms_rad,
        "accel_limit_violations": accel_limit_violations,
        "accel_peak_ratio": accel_peak_ratio,
        "lr_accel_mismatch_rms": lr_accel_mismatch_rms,
        "lr_sync_error_rms_rad": lr_sync_error_rms_rad,
        "torque_rms_nm": torque_rms_nm,
        "torque_saturation_fraction": torque_saturation_fraction,
        "chattering_index": chattering_index,
        "control_compute_us_p50": control_compute_us_p50,
        "control_compute_us_p99": control_compute_us_p99,
    }
)
"""Every joint-level metric, by name (read-only); a task adds its own."""

METRIC_NAMES: tuple[str, ...] = tuple(METRICS)
"""The metric names, in :data:`METRICS` order."""


BREAKDOWN_METRICS = ("accel_limit_violations", "accel_peak_ratio", "tracking_error_max_rad")
"""The metrics :func:`group_breakdown` gives per joint group."""


def group_breakdown(res: SimResult) -> dict[str, float]:
    """:data:`BREAKDOWN_METRICS` on each joint group alone, as ``<metric>_<group>``.

    The groups are ``res.groups`` ("left", "right", "torso", maybe "carrier"), e.g.
    ``accel_limit_violations_torso``: where over all joints a limit was broken.
    """
    return {
        f"{name}_{group}": float(METRICS[name](res, group))
        for name in BREAKDOWN_METRICS
        for group in res.groups
        if res.groups[group]
    }


def compute_all(res: SimResult, joints: JointSelection = None) -> dict[str, float]:
    """Every metric of :data:`METRICS` on ``res``, as floats, and the per-group breakdown.

    With the default selection (every joint) :func:`group_breakdown` is added; with another
    selection only the metrics of :data:`METRICS` are computed on it.

    Raises:
        ConfigError: ``joints`` is not a valid selection (checked once, up front).

    """
    select_joints(res, joints)
    out = {name: float(fn(res, joints)) for name, fn in METRICS.items()}
    if joints is None:
        out.update(group_breakdown(res))
    return out
