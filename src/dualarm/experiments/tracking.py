"""E1-E3: joint accelerations and tracking under nominal handling and base vibration.

All three run the binding references (:data:`~dualarm.experiments.paper.SCENARIOS`: every
segment at the shortest duration the planner allows, about 9.7 s in all). Each takes the runs
of the three composites (``variants``: label -> result, the headline "ours" first; see
:mod:`dualarm.experiments.ablation`) and sets them side by side, one row (or column) each.

- E1, Fig. 4: nominal handling; acceleration of the lower joints (U axis) of both arms under
  PID ("before") and the composite method ("after"), with the +-a_max lines and a marker at
  every sample over a_max (their count in the legend).
- E2, Fig. 5: desired and actual trajectories of the upper (L) and lower (U) joints of both
  arms; mean and max tracking error (paper: 0.062 and 0.08 rad).
- E3, Fig. 6 and Table 2: the same under 0.5 m/s^2, 5 Hz base vibration; the four joints'
  tracking errors at the paper's t = 2, 4, ..., 18 s of its 20 s task, scaled to the run's
  duration (:func:`table2_times_s`) (paper: mean 0.078, max 0.13 rad).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from dualarm._format import num
from dualarm.errors import ConfigError
from dualarm.experiments.paper import PAPER, TARGETS, ExperimentOutput
from dualarm.sim.result import SimResult

__all__ = ["experiment_e1", "experiment_e2", "experiment_e3", "over_a_max", "table2_times_s"]

UPPER, LOWER = "joint_2_l", "joint_4_u"  # the paper's "upper" and "lower" joints of an arm


def _joint(res: SimResult, side: str, which: str) -> int:
    return res.joint_names.index(f"arm_{side}_{which}")


_COLOURS = ("0.55", "tab:blue", "tab:green", "tab:purple", "tab:brown", "tab:olive")
_MARKERS = (("x", "tab:red"), ("o", "tab:orange"), ("^", "magenta"), ("s", "black"),
            ("v", "tab:cyan"), ("D", "darkred"))  # fmt: skip
"""Each run's line colour and excursion marker (shape, colour), in the order of the runs."""


def over_a_max(res: SimResult, joint: int) -> np.ndarray:
    """Where joint ``joint``'s executed acceleration exceeds its limit: ``|a| > a_max``.

    The samples :func:`dualarm.metrics.accel_limit_violations` counts on that joint (each
    control period's physics substep of largest magnitude), bool, shape (T,).
    """
    return np.abs(res.a[:, joint]) > res.a_max[joint]


def _scenarios(runs: Mapping[str, SimResult]) -> str:
    """The runs' scenario names, in order, for a figure's title."""
    names = dict.fromkeys(str(res.scenario.get("name", "?")) for res in runs.values())
    return ", ".join(names)


def _accel_figure(runs: Mapping[str, SimResult], title: str) -> Figure:
    """The lower joints' executed acceleration of every run, +-a_max, every excursion marked.

    Args:
        runs: legend label -> run (drawn in order: the first grey, the next in colour).
        title: the figure's title (the runs' scenario is added).
    """
    fig = Figure(figsize=(13, 6.5))
    axes = fig.subplots(2, 1, sharex=True)
    first = next(iter(runs.values()))
    for ax, side, letter in zip(axes, ("left", "right"), ("a", "b")):
        for k, (label, res) in enumerate(runs.items()):
            j = _joint(res, side, LOWER)
            colour = _COLOURS[k % len(_COLOURS)]
            marker, marker_colour = _MARKERS[k % len(_MARKERS)]
            ax.plot(res.t, res.a[:, j], color=colour, lw=0.8 if k == 0 else 0.9, label=label)
            over = over_a_max(res, j)
            ax.plot(res.t[over], res.a[over, j], ls="none", marker=marker, ms=6, mew=1.2,
                    mfc="none", color=marker_colour, zorder=5,
                    label=f"{label}: {int(over.sum())} samples over a_max")  # fmt: skip
        a_max = first.a_max[_joint(first, side, LOWER)]
        for sign in (1, -1):
            ax.axhline(sign * a_max, color="tab:red", ls="--", lw=1.0,
                       label="$\\pm a_{max}$" if sign == 1 else None)  # fmt: skip
        ax.set_ylabel("joint acceleration [rad/s$^2$]")
        ax.set_title(f"({letter}) lower joint (U axis) of the {side} arm", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{title}\n{_scenarios(runs)}: executed acceleration, every physics substep; "
                 "markers: samples over a_max", fontsize=11)  # fmt: skip
    fig.tight_layout()
    return fig


def _ours(variants: Mapping[str, SimResult]) -> tuple[str, SimResult]:
    """The headline variant (the first) and its run."""
    if not variants:
        raise ConfigError("E1-E3 need the run of at least one composite variant")
    label = next(iter(variants))
    return label, variants[label]


def _by_variant(variants: Mapping[str, SimResult], keys: Sequence[str]) -> dict[str, Any]:
    """Label -> {metric: value} of every variant (for metrics.json)."""
    return {label: {k: res.metrics[k] for k in keys} for label, res in variants.items()}


def _before_after(pid: SimResult, variants: Mapping[str, SimResult]) -> dict[str, SimResult]:
    """The runs of Fig. 4 and Fig. 6: PID ("before"), then every composite ("after")."""
    return {"before: PID": pid, **{f"after: {label}": res for label, res in variants.items()}}


def _accel_table(runs: Mapping[str, SimResult]) -> pd.DataFrame:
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


def experiment_e1(pid: SimResult, variants: Mapping[str, SimResult]) -> ExperimentOutput:
    """E1 (Fig. 4): lower-joint accelerations, nominal handling, PID vs the composites.

    Args:
        pid: the PID run on the nominal binding scenario.
        variants: label -> run of each composite on it, the headline first.
    """
    label, ours = _ours(variants)
    out = ExperimentOutput("E1: lower-joint accelerations, nominal (Fig. 4)")
    out.figures["fig4_accel_nominal"] = _accel_figure(
        _before_after(pid, variants), "Fig. 4: lower-joint acceleration, nominal handling"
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
            f"(peak {num(pid.metrics['accel_peak_ratio'])} a_max); the paper's 'before' curves "
            "exceed the limits. The experiment was not shaped to produce violations."
        )
    return out


def table2_times_s(res: SimResult) -> np.ndarray:
    """Where Table 2 samples a run: the paper's times, scaled to the run's duration [s].

    The paper samples its 20 s task (``PAPER["task_duration_s"]``) at t = 2, 4, ..., 18 s;
    a run of duration ``T = res.t[-1]`` is sampled at the same fractions of it,
    ``t_k = t_paper_k T / 20 s`` (the binding run of about 9.7 s at 0.97, 1.94, ... s).
    """
    paper_s = np.array(sorted(PAPER["table2"]), dtype=float)
    return paper_s * float(res.t[-1]) / float(PAPER["task_duration_s"])


def _errors_at(
    res: SimResult, times: Sequence[float] | np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The recorded times at or just after ``times`` [s], and the four joints' errors there."""
    idx = np.minimum(np.searchsorted(res.t, times), len(res.t) - 1)
    cols = [_joint(res, s, w) for s in ("left", "right") for w in (UPPER, LOWER)]
    return res.t[idx], np.abs(res.q[idx][:, cols] - res.q_ref[idx][:, cols])


def _table2(ours: SimResult) -> pd.DataFrame:
    """Table 2: the four joints' errors, the paper's beside ours at the scaled times.

    Columns: ``paper_time_s`` (the paper's 2, 4, ..., 18 s), ``time_s`` (ours:
    :func:`table2_times_s`, the recorded sample at or just after it), then
    ``paper_<joint>_rad`` and ``ours_<joint>_rad`` of the left and right upper and lower joints.
    """
    paper_s = sorted(PAPER["table2"])
    times_s, errors = _errors_at(ours, table2_times_s(ours))
    cols = ("left_upper", "left_lower", "right_upper", "right_lower")
    rows = []
    for k, t in enumerate(paper_s):
        row: dict[str, Any] = {"paper_time_s": t, "time_s": float(times_s[k])}
        for c, (paper_v, our_v) in enumerate(zip(PAPER["table2"][t], errors[k])):
            row[f"paper_{cols[c]}_rad"] = paper_v
            row[f"ours_{cols[c]}_rad"] = float(our_v)
        rows.append(row)
    return pd.DataFrame(rows)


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
    fig.suptitle(f"{title}\n{ours.scenario.get('name', '?')}")
    fig.tight_layout()
    return fig


_TRACKING = ("tracking_error_mean_rad", "tracking_error_max_rad")
"""The tracking-error metrics E2 and E3 set beside the paper's mean and max."""


def _target_rad(res: SimResult, metric: str) -> float:
    """Our target of ``metric`` on the run's scenario (:data:`TARGETS`), NaN when none."""
    scenario = res.scenario.get("name")
    for target in TARGETS:
        if target.path[0] == scenario and target.path[-1] == metric:
            return float(target.bound)
    return float("nan")


_ROW_METRICS = (*_TRACKING, "accel_limit_violations", "accel_peak_ratio", "lr_accel_mismatch_rms")
"""The metrics of each variant in metrics.json's E2 and E3 ``by_variant``."""


def _tracking_table(runs: Mapping[str, SimResult], experiment: str) -> pd.DataFrame:
    """Mean and max tracking error (one row each): the paper's, our target, then each run's.

    ``experiment`` ("e2", "e3") picks the paper's figures, ``PAPER["<experiment>_mean_rad"]``
    and ``PAPER["<experiment>_max_rad"]``; the target is the one of :data:`TARGETS` on the
    first run's scenario (NaN when it has none). One column per run, named by its label.
    """
    papers = (PAPER[f"{experiment}_mean_rad"], PAPER[f"{experiment}_max_rad"])
    first = next(iter(runs.values()))
    return pd.DataFrame([
        {"measure": k, "paper": paper, "target": _target_rad(first, k),
         **{label: res.metrics[k] for label, res in runs.items()}}
        for k, paper in zip(_TRACKING, papers)
    ])  # fmt: skip


def experiment_e2(variants: Mapping[str, SimResult]) -> ExperimentOutput:
    """E2 (Fig. 5): desired vs actual trajectories; mean and max tracking error.

    Args:
        variants: label -> run of each composite on the nominal binding scenario, the
            headline first.
    """
    label, ours = _ours(variants)
    out = ExperimentOutput("E2: trajectories and tracking error, nominal (Fig. 5)")
    out.figures["fig5_trajectories"] = _trajectory_figure(
        variants, "Fig. 5: desired and actual trajectories, nominal handling (the composites)"
    )
    out.tables["E2 tracking error (nominal)"] = _tracking_table(variants, "e2")
    out.summary = {**{k: ours.metrics[k] for k in _TRACKING}, "composite": label,
                   "by_variant": _by_variant(variants, _ROW_METRICS)}  # fmt: skip
    return out


def experiment_e3(pid: SimResult, variants: Mapping[str, SimResult]) -> ExperimentOutput:
    """E3 (Fig. 6, Table 2): accelerations and tracking errors under base vibration.

    Table 2 shows the headline variant; Fig. 6 and the tracking and acceleration tables show
    PID and every composite.

    Args:
        pid: the PID run on the vibration binding scenario.
        variants: label -> run of each composite on it, the headline first.
    """
    label, ours = _ours(variants)
    out = ExperimentOutput("E3: base vibration (Fig. 6, Table 2)")
    out.figures["fig6_accel_vibration"] = _accel_figure(
        _before_after(pid, variants),
        "Fig. 6: lower-joint acceleration under 0.5 m/s$^2$, 5 Hz base vibration",
    )
    out.tables["table2_vibration_errors"] = _table2(ours)
    out.notes.append(
        f"Table 2 ({label}): the paper samples its 20 s task at t = 2, 4, ..., 18 s; this run "
        f"lasts {num(float(ours.t[-1]))} s, so it is sampled at the same fractions of its "
        "duration (time_s = paper_time_s x duration / 20 s)."
    )
    out.tables["E3 tracking error (vibration)"] = _tracking_table({**variants, "PID": pid}, "e3")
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
            f"{num(pid.metrics['accel_peak_ratio'])} a_max)."
        )
    return out
