"""E1-E3: joint accelerations and tracking under nominal handling and base vibration.

Each experiment takes the runs of the three composites (``variants``: label -> result, the
headline "ours" first: the paper's method, then the rigid-body and the fixed fuzzy model; see
:mod:`dualarm.experiments.ablation`) and sets them side by side, one row each.

- E1, Fig. 4: nominal handling; acceleration of the lower joints (U axis) of both arms under
  PID ("before") and the composite method ("after"), with the +-a_max lines.
- E2, Fig. 5: desired and actual trajectories of the upper (L) and lower (U) joints of both
  arms; mean and max tracking error (paper: 0.062 and 0.08 rad).
- E3, Fig. 6 and Table 2: the same under 0.5 m/s^2, 5 Hz base vibration; the four joints'
  tracking errors at t = 2, 4, ..., 18 s (paper: mean 0.078, max 0.13 rad).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from dualarm.errors import ConfigError
from dualarm.experiments.paper import PAPER, ExperimentOutput
from dualarm.sim.result import SimResult

__all__ = ["experiment_e1", "experiment_e2", "experiment_e3"]

UPPER, LOWER = "joint_2_l", "joint_4_u"  # the paper's "upper" and "lower" joints of an arm


def _joint(res: SimResult, side: str, which: str) -> int:
    return res.joint_names.index(f"arm_{side}_{which}")


def _ours(variants: Mapping[str, SimResult]) -> tuple[str, SimResult]:
    """The headline variant (the first) and its run."""
    if not variants:
        raise ConfigError("E1-E3 need the run of at least one composite variant")
    label = next(iter(variants))
    return label, variants[label]


def _accel_figure(pid: SimResult, ours: SimResult, label: str, title: str) -> Figure:
    fig = Figure(figsize=(10, 6.5))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, side, letter in zip(axes, ("left", "right"), ("a", "b")):
        j = _joint(ours, side, LOWER)
        a_max = ours.a_max[j]
        ax.plot(pid.t, pid.a[:, j], color="0.55", lw=0.8, label="before: PID")
        ax.plot(ours.t, ours.a[:, j], color="tab:blue", lw=0.9, label=f"after: {label}")
        for sign in (1, -1):
            ax.axhline(sign * a_max, color="tab:red", ls="--", lw=1.0,
                       label="$\\pm a_{max}$" if sign == 1 else None)  # fmt: skip
        ax.set_ylabel("joint acceleration [rad/s$^2$]")
        ax.set_title(f"({letter}) lower joint (U axis) of the {side} arm", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def _accel_table(runs: dict[str, SimResult]) -> pd.DataFrame:
    rows = []
    for label, res in runs.items():
        for side in ("left", "right"):
            j = _joint(res, side, LOWER)
            a = np.abs(res.a[:, j])
            rows.append({
                "controller": label,
                "joint": res.joint_names[j],
                "a_max_rad_s2": res.a_max[j],
                "peak_abs_accel_rad_s2": float(a.max()),
                "peak_ratio": float(a.max() / res.a_max[j]),
                "samples_over_a_max": int((a > res.a_max[j]).sum()),
            })  # fmt: skip
    return pd.DataFrame(rows)


def _by_variant(variants: Mapping[str, SimResult], keys: Sequence[str]) -> dict[str, Any]:
    """Label -> {metric: value} of every variant (for metrics.json)."""
    return {label: {k: res.metrics[k] for k in keys} for label, res in variants.items()}


def experiment_e1(pid: SimResult, variants: Mapping[str, SimResult]) -> ExperimentOutput:
    """E1 (Fig. 4): lower-joint accelerations, nominal handling, PID vs the composites.

    Args:
        pid: the PID run on paper-nominal.
        variants: label -> run of each composite on paper-nominal, the headline first.
    """
    label, ours = _ours(variants)
    out = ExperimentOutput("E1: lower-joint accelerations, nominal (Fig. 4)")
    out.figures["fig4_accel_nominal"] = _accel_figure(
        pid, ours, label, "Fig. 4: lower-joint acceleration, nominal handling"
    )
    table = _accel_table({"PID": pid, **variants})
    out.tables["E1 lower-joint accelerations (nominal)"] = table
    keys = ("accel_limit_violations", "lr_accel_mismatch_rms")
    out.summary = {
        "pid_accel_limit_violations": pid.metrics["accel_limit_violations"],
        "composite_accel_limit_violations": ours.metrics["accel_limit_violations"],
        "pid_lr_accel_mismatch_rms": pid.metrics["lr_accel_mismatch_rms"],
        "composite_lr_accel_mismatch_rms": ours.metrics["lr_accel_mismatch_rms"],
        "composite": label,
        "by_variant": _by_variant(variants, keys),
    }
    if pid.metrics["accel_limit_violations"] == 0:
        out.notes.append(
            "Measured: PID keeps every measured joint acceleration within a_max here "
            f"(peak {pid.metrics['accel_peak_ratio']:.2f} a_max); the paper's 'before' curves "
            "exceed the limits. The experiment was not shaped to produce violations."
        )
    return out


def _errors_at(res: SimResult, times: Sequence[float]) -> np.ndarray:
    idx = np.searchsorted(res.t, times)
    cols = [_joint(res, s, w) for s in ("left", "right") for w in (UPPER, LOWER)]
    return np.abs(res.q[idx][:, cols] - res.q_ref[idx][:, cols])


def _trajectory_figure(variants: Mapping[str, SimResult], title: str) -> Figure:
    fig = Figure(figsize=(11, 7))
    axes = fig.subplots(2, 2, sharex=True)
    panels = [("left", UPPER, "a"), ("left", LOWER, "b"), ("right", UPPER, "c"),
              ("right", LOWER, "d")]  # fmt: skip
    _, ours = _ours(variants)
    for ax, (side, which, letter) in zip(axes.ravel(), panels):
        j = _joint(ours, side, which)
        ax.plot(ours.t, ours.q_ref[:, j], "k--", lw=1.2, label="desired")
        for k, (label, res) in enumerate(variants.items()):
            ax.plot(res.t, res.q[:, j], lw=1.0 if k == 0 else 0.7, label=f"actual: {label}",
                    color=("tab:blue", "tab:orange", "tab:green", "tab:red")[k % 4])  # fmt: skip
        name = "upper (L axis)" if which == UPPER else "lower (U axis)"
        ax.set_title(f"({letter}) {name} joint of the {side} arm", fontsize=10)
        ax.set_ylabel("joint angle [rad]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


_TRACKING = ("tracking_error_mean_rad", "tracking_error_max_rad")
"""The tracking-error metrics E2 and E3 set beside the paper's mean and max."""


_ROW_METRICS = (*_TRACKING, "accel_limit_violations", "accel_peak_ratio", "lr_accel_mismatch_rms")
"""The metrics of each run's row in the E2 and E3 tracking tables."""


def _tracking_table(
    runs: Mapping[str, SimResult], experiment: str, targets: tuple[float, float]
) -> pd.DataFrame:
    """Mean and max tracking error: the paper's row, our target's, then one row per run.

    ``experiment`` ("e2", "e3") picks the paper's figures, ``PAPER["<experiment>_mean_rad"]``
    and ``PAPER["<experiment>_max_rad"]``; the runs' rows add the acceleration metrics (NaN in
    the paper's and the target's rows, which give none).
    """
    nan = float("nan")
    papers = (PAPER[f"{experiment}_mean_rad"], PAPER[f"{experiment}_max_rad"])
    rows: list[dict[str, Any]] = [
        {"variant": "paper (reported)", **dict(zip(_ROW_METRICS, (*papers, nan, nan, nan)))},
        {"variant": "target", **dict(zip(_ROW_METRICS, (*targets, nan, nan, nan)))},
    ]
    for label, res in runs.items():
        rows.append({"variant": label, **{k: res.metrics[k] for k in _ROW_METRICS}})
    return pd.DataFrame(rows)


def experiment_e2(variants: Mapping[str, SimResult]) -> ExperimentOutput:
    """E2 (Fig. 5): desired vs actual trajectories; mean and max tracking error.

    Args:
        variants: label -> run of each composite on paper-nominal, the headline first.
    """
    label, ours = _ours(variants)
    out = ExperimentOutput("E2: trajectories and tracking error, nominal (Fig. 5)")
    out.figures["fig5_trajectories"] = _trajectory_figure(
        variants, "Fig. 5: desired and actual trajectories, nominal handling (the composites)"
    )
    out.tables["E2 tracking error (nominal)"] = _tracking_table(variants, "e2", (0.006, 0.02))
    out.summary = {**{k: ours.metrics[k] for k in _TRACKING}, "composite": label,
                   "by_variant": _by_variant(variants, _ROW_METRICS)}  # fmt: skip
    return out


def experiment_e3(pid: SimResult, variants: Mapping[str, SimResult]) -> ExperimentOutput:
    """E3 (Fig. 6, Table 2): accelerations and tracking errors under base vibration.

    Table 2 and Fig. 6 show the headline variant; the tracking and acceleration tables have a
    row for PID and for every composite.

    Args:
        pid: the PID run on paper-vibration.
        variants: label -> run of each composite on paper-vibration, the headline first.
    """
    label, ours = _ours(variants)
    out = ExperimentOutput("E3: base vibration (Fig. 6, Table 2)")
    out.figures["fig6_accel_vibration"] = _accel_figure(
        pid, ours, label,
        "Fig. 6: lower-joint acceleration under 0.5 m/s$^2$, 5 Hz base vibration",
    )  # fmt: skip
    times = sorted(PAPER["table2"])
    ours_err = _errors_at(ours, times)
    cols = ("left_upper", "left_lower", "right_upper", "right_lower")
    rows = []
    for k, t in enumerate(times):
        row: dict[str, Any] = {"time_s": t}
        for c, (paper_v, our_v) in enumerate(zip(PAPER["table2"][t], ours_err[k])):
            row[f"paper_{cols[c]}_rad"] = paper_v
            row[f"ours_{cols[c]}_rad"] = float(our_v)
        rows.append(row)
    out.tables["table2_vibration_errors"] = pd.DataFrame(rows)
    out.tables["E3 tracking error (vibration)"] = _tracking_table(
        {**variants, "PID": pid}, "e3", (0.008, 0.03)
    )
    out.tables["E3 lower-joint accelerations (vibration)"] = _accel_table({"PID": pid, **variants})
    m = ours.metrics
    out.summary = {**{k: m[k] for k in _TRACKING},
                   "accel_limit_violations": m["accel_limit_violations"],
                   "pid_accel_limit_violations": pid.metrics["accel_limit_violations"],
                   "lr_accel_mismatch_rms": m["lr_accel_mismatch_rms"],
                   "pid_lr_accel_mismatch_rms": pid.metrics["lr_accel_mismatch_rms"],
                   "composite": label,
                   "by_variant": _by_variant(variants, _ROW_METRICS)}  # fmt: skip
    if pid.metrics["accel_limit_violations"] == 0:
        out.notes.append(
            "Measured: under vibration PID also stays within a_max here (peak "
            f"{pid.metrics['accel_peak_ratio']:.2f} a_max)."
        )
    return out
