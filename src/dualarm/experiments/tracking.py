"""E1-E3: joint accelerations and tracking under nominal handling and base vibration.

All three run the binding references (:data:`~dualarm.experiments.paper.SCENARIOS`: every
segment at the shortest duration the planner allows, about 9.7 s in all). Each takes the runs
of the three composites (``variants``: label -> result, the headline "ours" first; see
:mod:`dualarm.experiments.ablation`) and sets them side by side, one row (or column) each.

- E1, Fig. 4: nominal handling; acceleration of the lower joints (U axis) of both arms under
  PID ("before") and the composite method ("after"), with the +-a_max lines and a marker at
  every sample over a_max (their count in the legend); the judged run (the headline) on top,
  and a zoom on the densest excursions.
- E2, Fig. 5: desired and actual trajectories of the upper (L) and lower (U) joints of both
  arms, each with its tracking error |q - q_ref| (log scale) below it; mean and max tracking
  error (paper: 0.062 and 0.08 rad).
- E3, Fig. 6 and Table 2: the same under 0.5 m/s^2, 5 Hz base vibration; the four joints'
  tracking errors at the paper's t = 2, 4, ..., 18 s of its 20 s task, scaled to the run's
  duration (:func:`table2_times_s`) (paper: mean 0.078, max 0.13 rad).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
import pandas as pd
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from dualarm._format import num
from dualarm.errors import ConfigError
from dualarm.experiments.ablation import COMPOSITE_VARIANTS, BindingRuns, binding_runs
from dualarm.experiments.base import Context, Experiment, Settings
from dualarm.experiments.labels import PID
from dualarm.experiments.paper import (
    NOMINAL,
    PAPER,
    RUN_TARGETS,
    TARGETS,
    VIBRATION,
    ExperimentOutput,
)
from dualarm.experiments.scorecard import measured_values
from dualarm.sim.result import SimResult
from dualarm.trials.engine import TrialRun

__all__ = [
    "E1",
    "E2",
    "E3",
    "experiment_e1",
    "experiment_e2",
    "experiment_e3",
    "over_a_max",
    "table2_times_s",
]

UPPER, LOWER = "joint_2_l", "joint_4_u"  # the paper's "upper" and "lower" joints of an arm


def _joint(res: SimResult, side: str, which: str) -> int:
    return res.joint_names.index(f"arm_{side}_{which}")


_JUDGED = ("tab:blue", "o", "tab:red")
"""The judged run's line colour and excursion marker (shape, colour): drawn last, on top."""
_OTHERS = (
    ("0.45", "x", "black"),
    ("tab:orange", "^", "saddlebrown"),
    ("tab:green", "s", "darkgreen"),
    ("tab:purple", "v", "indigo"),
    ("tab:brown", "D", "black"),
    ("tab:olive", "P", "darkolivegreen"),
)
"""The other runs' line colour and excursion marker (shape, colour), in the order of the runs."""
_ZOOM_S = 0.2
"""The time window of the acceleration figures' zoom [s]."""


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


def _zoom_window(runs: Mapping[str, SimResult], side: str) -> tuple[float, float]:
    """The ``_ZOOM_S`` window [s] holding the most samples over a_max of the lower joint.

    Without any: the window around the run's closest approach to a_max (largest |a|/a_max).
    """
    joints = {label: _joint(res, side, LOWER) for label, res in runs.items()}
    times = np.concatenate([res.t[over_a_max(res, joints[k])] for k, res in runs.items()])
    if times.size == 0:
        ratio = {k: np.abs(res.a[:, joints[k]]) / res.a_max[joints[k]] for k, res in runs.items()}
        closest = max(ratio, key=lambda k: float(ratio[k].max()))
        times = runs[closest].t[[int(np.argmax(ratio[closest]))]]
    times = np.sort(times)
    counts = np.searchsorted(times, times + _ZOOM_S, side="right") - np.arange(times.size)
    k = int(np.argmax(counts))
    inside = times[k : k + int(counts[k])]
    first = next(iter(runs.values()))
    t_lo, t_hi = float(first.t[0]), float(first.t[-1])
    start = 0.5 * float(inside[0] + inside[-1]) - 0.5 * _ZOOM_S
    start = min(max(start, t_lo), max(t_hi - _ZOOM_S, t_lo))
    return start, min(start + _ZOOM_S, t_hi)


def _zoom_ylim(
    runs: Mapping[str, SimResult], side: str, window: tuple[float, float]
) -> tuple[float, float]:
    """The zoom's y range: every run's lower-joint acceleration in ``window``.

    Widened to the a_max line the accelerations there come within half of a_max of.
    """
    lo, hi = np.inf, -np.inf
    a_max = np.inf
    for res in runs.values():
        j = _joint(res, side, LOWER)
        inside = (res.t >= window[0]) & (res.t <= window[1])
        if inside.any():
            lo, hi = min(lo, float(res.a[inside, j].min())), max(hi, float(res.a[inside, j].max()))
        a_max = min(a_max, float(res.a_max[j]))
    if not np.isfinite(lo):
        return -1.1 * a_max, 1.1 * a_max
    if hi > 0.5 * a_max:
        hi = max(hi, a_max)
    if lo < -0.5 * a_max:
        lo = min(lo, -a_max)
    pad = 0.08 * max(hi - lo, 1e-9)
    return lo - pad, hi + pad


def _draw_accel(
    ax: Axes, res: SimResult, j: int, style: tuple[str, str, str], judged: bool, label: str | None
) -> list[Artist]:
    """One run's acceleration of joint ``j`` and a marker at each sample over a_max.

    The judged run's line and markers go on top (zorder 3 and 6), the others' line thin and
    faded below (zorder 2) and their markers on top of every line (zorder 5). ``label``: the
    legend labels (the run's, and ``"<label>: N samples over a_max"`` on its markers), None
    to leave both out of the legend (the zoom). Returns the line and the markers.
    """
    colour, marker, marker_colour = style
    (line,) = ax.plot(
        res.t,
        res.a[:, j],
        color=colour,
        lw=1.1 if judged else 0.7,
        alpha=1.0 if judged else 0.55,
        zorder=3 if judged else 2,
        label=label if label is not None else "_run",
    )
    over = over_a_max(res, j)
    n = int(over.sum())
    (markers,) = ax.plot(
        res.t[over],
        res.a[over, j],
        ls="none",
        marker=marker,
        ms=10 if judged else 6,
        mew=1.8 if judged else 1.3,
        mfc="none",
        color=marker_colour,
        zorder=6 if judged else 5,
        label=f"{label}: {n} samples over a_max" if label is not None else "_over",
    )
    return [line, markers]


def _a_max_lines(ax: Axes, a_max: float) -> Artist:
    """Dashed lines at +-a_max, below every run; returns the upper one."""
    lines = [
        ax.axhline(sign * a_max, color="tab:red", ls="--", lw=1.0, zorder=1, label="$\\pm a_{max}$")
        for sign in (1, -1)
    ]
    return lines[0]


def _accel_figure(runs: Mapping[str, SimResult], title: str, judged: str | None = None) -> Figure:
    """The lower joints' executed acceleration of every run, +-a_max, every excursion marked.

    One row per arm: the whole run on the left, on the right a zoom on the ``_ZOOM_S`` window
    with the most samples over a_max (shaded on the left). The judged run is drawn last, on
    top, in a strong colour; the others thin and faded below it, each excursion marker on
    top of every line. Each row's legend (below it) gives every run's count of samples over
    a_max on that joint.

    Args:
        runs: legend label -> run.
        title: the figure's title (the runs' scenario is added).
        judged: the label of the run the scorecard judges (default: the first run).
    """
    if judged is None:
        judged = next(iter(runs))
    if judged not in runs:
        raise ConfigError(f"judged run {judged!r} is not one of {', '.join(runs)}")
    others = [label for label in runs if label != judged]
    styles = {label: _OTHERS[k % len(_OTHERS)] for k, label in enumerate(others)}
    styles[judged] = _JUDGED
    fig = Figure(figsize=(11.5, 10.5), layout="constrained")
    axes = fig.subplots(2, 2, width_ratios=(2.4, 1.0))
    first = runs[judged]
    for row, (side, letter) in enumerate((("left", "a"), ("right", "b"))):
        full, zoom = axes[row]
        window = _zoom_window(runs, side)
        span = full.axvspan(
            *window, color="0.88", zorder=0, label=f"zoomed on the right ({_ZOOM_S:g} s)"
        )
        drawn: dict[str, list[Artist]] = {}
        for label in [*others, judged]:  # the judged run last: on top
            res = runs[label]
            j = _joint(res, side, LOWER)
            drawn[label] = _draw_accel(full, res, j, styles[label], label == judged, label)
            _draw_accel(zoom, res, j, styles[label], label == judged, None)
        a_max = first.a_max[_joint(first, side, LOWER)]
        limit = _a_max_lines(full, a_max)
        _a_max_lines(zoom, a_max)
        for ax in (full, zoom):
            ax.grid(alpha=0.3)
            ax.set_xlabel("time [s]")
        zoom.set_xlim(*window)
        zoom.set_ylim(*_zoom_ylim(runs, side, window))
        full.set_ylabel("joint acceleration [rad/s$^2$]")
        full.set_title(f"({letter}) lower joint (U axis) of the {side} arm", fontsize=11)
        zoom.set_title(f"({letter}) zoom: {window[0]:.2f} to {window[1]:.2f} s", fontsize=11)
        # the legend: the judged run first, then the others, then the limits and the zoom
        # one entry per run, its line and its marker: "<label>: N samples over a_max"
        handles: list[Any] = [tuple(drawn[k]) for k in (judged, *others)] + [limit, span]
        labels = [str(drawn[k][1].get_label()) for k in (judged, *others)]
        full.legend(
            handles,
            [*labels, str(limit.get_label()), str(span.get_label())],
            loc="upper left",
            bbox_to_anchor=(0.0, -0.13),
            ncol=1,
            fontsize=9,
            frameon=False,
        )
    fig.suptitle(
        f"{title}\n{_scenarios(runs)}: executed acceleration, every physics substep; "
        f"markers: samples over a_max\non top: {judged} (the faded runs lie under it where "
        "they coincide)",
        fontsize=11,
    )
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
            rows.append(
                {
                    "controller": label,
                    "joint": res.joint_names[j],
                    "a_max_rad_s2": res.a_max[j],
                    "peak_abs_accel_rad_s2": float(a.max()),
                    "peak_ratio": float(a.max() / res.a_max[j]),
                    "samples_over_a_max": int((a > res.a_max[j]).sum()),
                }
            )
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
        _before_after(pid, variants),
        "Fig. 4: lower-joint acceleration, nominal handling",
        judged=f"after: {label}",
    )
    table = _accel_table({PID: pid, **variants})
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


def _trajectory_figure(
    variants: Mapping[str, SimResult], title: str, paper_max_rad: float | None = None
) -> Figure:
    """Desired and actual trajectories of the four joints, and each joint's tracking error.

    For each joint, the angle panel (every variant's actual angle, thick, below the desired
    one, black and dashed, on top) and below it the error panel: ``|q - q_ref|`` of every
    variant on a log scale. The headline variant (the first) is drawn in a strong colour
    above the others; one legend below the panels.

    Args:
        variants: label -> run, the headline first.
        title: the figure's title (the headline's scenario is added).
        paper_max_rad: the paper's max tracking error [rad], drawn in the error panels
            (None: not drawn).
    """
    fig = Figure(figsize=(12, 11), layout="constrained")
    axes = fig.subplots(4, 2, sharex=True, height_ratios=(2.0, 1.3, 2.0, 1.3))
    label, ours = _ours(variants)
    others = [k for k in variants if k != label]
    colours = {
        k: ("tab:orange", "tab:green", "tab:purple", "tab:brown")[n % 4]
        for n, k in enumerate(others)
    }
    colours[label] = "tab:blue"
    for row, side in enumerate(("left", "right")):
        for col, (which, name) in enumerate(((UPPER, "upper (L axis)"), (LOWER, "lower (U axis)"))):
            ax, err_ax = axes[2 * row, col], axes[2 * row + 1, col]
            letter = "abcd"[2 * row + col]
            for k in [*others, label]:  # the headline last: on top of the others
                res = variants[k]
                j = _joint(res, side, which)
                top = k == label
                ax.plot(
                    res.t,
                    res.q[:, j],
                    color=colours[k],
                    lw=3.2 if top else 2.0,
                    alpha=0.9 if top else 0.6,
                    zorder=3 if top else 2,
                    label=f"actual: {k}",
                )
                err_ax.plot(
                    res.t,
                    np.abs(res.q[:, j] - res.q_ref[:, j]),
                    color=colours[k],
                    lw=1.0 if top else 0.7,
                    alpha=1.0 if top else 0.6,
                    zorder=3 if top else 2,
                    label=f"|q - q_ref|: {k}",
                )
            j = _joint(ours, side, which)
            ax.plot(
                ours.t,
                ours.q_ref[:, j],
                color="black",
                ls="--",
                lw=1.3,
                zorder=4,
                label="desired (q_ref)",
            )
            if paper_max_rad is not None:
                err_ax.axhline(
                    paper_max_rad,
                    color="tab:red",
                    ls=":",
                    lw=1.2,
                    zorder=1,
                    label=f"paper's max error ({num(paper_max_rad)} rad)",
                )
            err_ax.set_yscale("log")
            err_ax.set_ylim(*_error_ylim(variants, side, which, paper_max_rad))
            ax.set_title(f"({letter}) {name} joint of the {side} arm", fontsize=11)
            ax.set_ylabel("joint angle [rad]")
            err_ax.set_ylabel("|q - q_ref| [rad]")
            for a in (ax, err_ax):
                a.grid(alpha=0.3, which="major")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    err_handles, err_labels = axes[1, 0].get_legend_handles_labels()
    order = [
        labels.index("desired (q_ref)"),
        labels.index(f"actual: {label}"),
        *(labels.index(f"actual: {k}") for k in others),
    ]
    handles = [handles[k] for k in order] + err_handles[len(variants) :]
    labels = [labels[k] for k in order] + err_labels[len(variants) :]
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=9, frameon=False)
    fig.suptitle(
        f"{title}\n{ours.scenario.get('name', '?')}: angles (desired dashed, on top) "
        f"and tracking error |q - q_ref| (log scale); on top: {label}",
        fontsize=11,
    )
    return fig


def _error_ylim(
    variants: Mapping[str, SimResult], side: str, which: str, paper_max_rad: float | None
) -> tuple[float, float]:
    """The error panel's y range [rad].

    From the decade of the errors' 5th percentile (their dips to zero at the crossings go
    below it) to 2.5 times the largest error or the paper's max, whichever is larger.
    """
    errors = np.concatenate(
        [
            np.abs(res.q[:, j] - res.q_ref[:, j])
            for res in variants.values()
            for j in [_joint(res, side, which)]
        ]
    )
    positive = errors[errors > 0]
    if positive.size == 0:
        return 1e-6, 1.0
    top = max(float(positive.max()), paper_max_rad or 0.0)
    low = float(np.percentile(positive, 5))
    return 10.0 ** np.floor(np.log10(low)), 2.5 * top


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
    return pd.DataFrame(
        [
            {
                "measure": k,
                "paper": paper,
                "target": _target_rad(first, k),
                **{label: res.metrics[k] for label, res in runs.items()},
            }
            for k, paper in zip(_TRACKING, papers)
        ]
    )


def experiment_e2(variants: Mapping[str, SimResult]) -> ExperimentOutput:
    """E2 (Fig. 5): desired vs actual trajectories; mean and max tracking error.

    Args:
        variants: label -> run of each composite on the nominal binding scenario, the
            headline first.
    """
    label, ours = _ours(variants)
    out = ExperimentOutput("E2: trajectories and tracking error, nominal (Fig. 5)")
    out.figures["fig5_trajectories"] = _trajectory_figure(
        variants,
        "Fig. 5: desired and actual trajectories, nominal handling (the composites)",
        paper_max_rad=float(PAPER["e2_max_rad"]),
    )
    out.tables["E2 tracking error (nominal)"] = _tracking_table(variants, "e2")
    out.summary = {
        **{k: ours.metrics[k] for k in _TRACKING},
        "composite": label,
        "by_variant": _by_variant(variants, _ROW_METRICS),
    }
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
        judged=f"after: {label}",
    )
    out.tables["table2_vibration_errors"] = _table2(ours)
    out.notes.append(
        f"Table 2 ({label}): the paper samples its 20 s task at t = 2, 4, ..., 18 s; this run "
        f"lasts {num(float(ours.t[-1]))} s, so it is sampled at the same fractions of its "
        "duration (time_s = paper_time_s x duration / 20 s)."
    )
    out.tables["E3 tracking error (vibration)"] = _tracking_table({**variants, PID: pid}, "e3")
    out.tables["E3 lower-joint accelerations (vibration)"] = _accel_table({PID: pid, **variants})
    m = ours.metrics
    out.summary = {
        **{k: m[k] for k in _TRACKING},
        "accel_limit_violations": m["accel_limit_violations"],
        "pid_accel_limit_violations": pid.metrics["accel_limit_violations"],
        "lr_accel_mismatch_rms": m["lr_accel_mismatch_rms"],
        "pid_lr_accel_mismatch_rms": pid.metrics["lr_accel_mismatch_rms"],
        "composite": label,
        "by_variant": _by_variant(variants, _ROW_METRICS),
    }
    if pid.metrics["accel_limit_violations"] == 0:
        out.notes.append(
            "Measured: under vibration PID also stays within a_max here (peak "
            f"{num(pid.metrics['accel_peak_ratio'])} a_max)."
        )
    return out


class _OnBindingRuns(Experiment):
    """An experiment on the binding runs of one scenario: PID (``with_pid``) and the composites."""

    scenario: ClassVar[str]
    with_pid: ClassVar[bool] = True

    def _keys(self) -> list[tuple[str, str]]:
        pid = [(PID, self.scenario)] if self.with_pid else []
        return pid + [(v, self.scenario) for v in COMPOSITE_VARIANTS]

    def run(self, ctx: Context) -> tuple[BindingRuns, TrialRun]:
        """Its runs (shared with the others on the same scenario and the ablation)."""
        return binding_runs(ctx, self._keys())

    def composites(self, results: BindingRuns) -> dict[str, SimResult]:
        """The composites' runs by variant, the judged one first."""
        return {v: results[(v, self.scenario)] for v in COMPOSITE_VARIANTS}

    def measured(self, results: BindingRuns, outputs: list[ExperimentOutput]) -> dict[str, Any]:
        """Its runs' metrics, ``{scenario: {variant: metrics}}``."""
        return measured_values(results)


class E1(_OnBindingRuns):
    """E1 (Fig. 4): the lower joints' executed accelerations, PID against the composites."""

    name = "E1"
    stage = "E1 runs"
    scenario = NOMINAL

    def outputs(self, results: BindingRuns, settings: Settings) -> list[ExperimentOutput]:
        """Fig. 4 and its table."""
        return [experiment_e1(results[(PID, NOMINAL)], self.composites(results))]


class E2(_OnBindingRuns):
    """E2 (Fig. 5): desired and actual trajectories, the tracking errors, nominal."""

    name = "E2"
    stage = "E2 runs"
    scenario = NOMINAL
    with_pid = False
    targets = RUN_TARGETS[NOMINAL]

    def outputs(self, results: BindingRuns, settings: Settings) -> list[ExperimentOutput]:
        """Fig. 5 and the tracking table."""
        return [experiment_e2(self.composites(results))]


class E3(_OnBindingRuns):
    """E3 (Fig. 6, Table 2): the same under the paper's base vibration."""

    name = "E3"
    stage = "E3 runs"
    scenario = VIBRATION
    targets = RUN_TARGETS[VIBRATION]

    def outputs(self, results: BindingRuns, settings: Settings) -> list[ExperimentOutput]:
        """Fig. 6, Table 2 and the tracking table."""
        return [experiment_e3(results[(PID, VIBRATION)], self.composites(results))]
