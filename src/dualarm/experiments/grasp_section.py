"""The reproduction's grasp section: E1-E3's binding runs with the friction grasp.

The paper claims that keeping the executed joint acceleration within a_max matters for the
held object; with the friction grasp that claim is physical: an acceleration the grasp was not
sized for needs more friction than the squeeze gives, and the box slips, or falls. This
section sets the three :data:`~dualarm.experiments.grasp.GRASP_ARMS` side by side on both
binding scenarios (:func:`experiment_grasp`):

- the hold table: slip, drop, the squeeze against its set-point (error RMS and peak, over the
  set-point), the friction margin, the first safety event, and how much of the slip accrued
  while (or just after) some joint's executed |a| exceeded a_max, beside how much of the run
  that was (:func:`excess_windows`);
- the motion table: executed-acceleration violations and peak ratio, tracking error, and the
  tracking error over the arm's weld counterpart's on the same scenario and seed;
- the squeeze figure: each pad's normal force against the set-point and the grip limit;
- the slip figure: each pad's slip against time, the spans of excess acceleration shaded, and
  beneath it the largest executed |a| / a_max over the joints.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from numpy.typing import NDArray

from dualarm._format import num
from dualarm.experiments.ablation import WALL_CLOCK
from dualarm.experiments.base import Context, Experiment, Settings
from dualarm.experiments.grasp import GRASP_ARMS, GraspOutcome, GraspRuns, run_grasp
from dualarm.experiments.paper import GRASP_TARGETS, SCENARIOS, VIBRATION, ExperimentOutput
from dualarm.experiments.randomised_handling import SLIP_TOLERANCE_MM
from dualarm.sim.result import SimResult
from dualarm.tasks.box import SIDES
from dualarm.tasks.grasp_hold import DROP_SLIP_M, quat_rows_to_matrices
from dualarm.tasks.handling_metrics import slip_series_mm
from dualarm.trials.engine import TrialRun

__all__ = [
    "GraspSection",
    "EXCESS_WINDOW_S",
    "accel_ratio_series",
    "excess_windows",
    "experiment_grasp",
    "grasp_summary",
    "hold_table",
    "motion_table",
    "pad_normal_forces_n",
    "slip_figure",
    "slip_in_excess",
    "squeeze_figure",
]


EXCESS_WINDOW_S = 0.02
"""How long after an executed excess of a_max its effect on the slip is counted [s]."""

_NAN = float("nan")


def pad_normal_forces_n(res: SimResult) -> NDArray[np.float64]:
    """Each pad's normal force on the box at each step [N], (T, 2), left then right.

    ``N = -f . n``: the pad's force on the box (``wrench_<side>``) against its face's outward
    normal, rotated to the world by the box pose; positive when the pad presses on the box.
    """
    grasp = res.info["task"]["grasp"]
    rot = quat_rows_to_matrices(res.channels["box_pose"][:, 3:])
    out = np.zeros((res.n_steps, 2))
    for k, side in enumerate(SIDES):
        normal_w = rot @ np.asarray(grasp["normal_box"][side], dtype=float)
        force = res.channels[f"wrench_{side}"][:, :3]
        out[:, k] = -np.einsum("ij,ij->i", force, normal_w)
    return out


def accel_ratio_series(res: SimResult) -> NDArray[np.float64]:
    """The largest executed ``|a| / a_max`` over the joints at each step, (T,)."""
    return np.asarray(np.max(np.abs(res.a) / res.a_max, axis=1), dtype=float)


def excess_windows(res: SimResult, window_s: float = EXCESS_WINDOW_S) -> NDArray[np.bool_]:
    """The steps at, or up to ``window_s`` after, an executed excess (some joint |a| > a_max).

    Returns:
        bool, (T,).
    """
    over = accel_ratio_series(res) > 1.0
    n = max(int(round(window_s / res.control_dt_s)), 0)
    out = over.copy()
    for k in range(1, n + 1):
        out[k:] |= over[:-k]
    return out


def slip_in_excess(res: SimResult) -> tuple[float, float]:
    """The share of the slip accrued in :func:`excess_windows`, and their share of the run.

    The slip accrued is the sum of the increases of the larger pad's slip from step to step
    (decreases left out); a step's increase counts in the windows when the step is in them.

    Returns:
        (slip share [%], time share [%]); the slip share is NaN when the slip never grew.
    """
    slip = slip_series_mm(res).max(axis=1)
    if slip.size < 2:
        return _NAN, _NAN
    grow = np.maximum(np.diff(slip), 0.0)
    windows = excess_windows(res)[1:]
    total = float(grow.sum())
    share = 100.0 * float(grow[windows].sum()) / total if total > 0 else _NAN
    return share, 100.0 * float(windows.mean())


def _event(res: SimResult) -> str:
    stop = res.info.get("safety_stop")
    if not stop:
        return "none"
    where = f" ({stop['joint']})" if stop.get("joint") else ""
    return f"{stop['reason']}{where} at {num(float(stop['t']))} s"


def _ratio(a: float, b: float) -> float:
    return a / b if math.isfinite(a) and math.isfinite(b) and b > 0 else _NAN


def _short(scenario: str) -> str:
    return scenario.replace("paper-", "")


def hold_table(outcomes: Sequence[GraspOutcome]) -> pd.DataFrame:
    """How each run held the box: one row per (arm, scenario, seed).

    Columns: arm, scenario, seed, ``setpoint_n``, ``slip_max_mm``, ``box_dropped``,
    ``squeeze_error_rms_over_setpoint`` (``internal_force_error_rms_n`` / set-point),
    ``squeeze_peak_over_setpoint`` (``internal_force_max_n`` / set-point),
    ``friction_margin_min``, ``slip_in_excess_pct`` and ``time_in_excess_pct``
    (:func:`slip_in_excess`), ``first_event`` (the first safety-stop condition met, or the
    failed run's error). A failed run has NaN numbers.
    """
    rows = []
    for o in outcomes:
        arm, scenario, seed = o.key
        row: dict[str, Any] = {"arm": arm, "scenario": _short(scenario), "seed": seed}
        if o.result is None:
            rows.append({**row, "first_event": o.error.split(":")[0] or "failed"})
            continue
        m = o.result.metrics
        setpoint = float(m["squeeze_setpoint_n"])
        share, time_share = slip_in_excess(o.result)
        rows.append(
            {
                **row,
                "setpoint_n": setpoint,
                "slip_max_mm": m["slip_max_mm"],
                "box_dropped": m["box_dropped"],
                "squeeze_error_rms_over_setpoint": _ratio(
                    m["internal_force_error_rms_n"], setpoint
                ),
                "squeeze_peak_over_setpoint": _ratio(m["internal_force_max_n"], setpoint),
                "friction_margin_min": m["friction_margin_min"],
                "slip_in_excess_pct": share,
                "time_in_excess_pct": time_share,
                "first_event": _event(o.result),
            }
        )
    columns = [
        "arm",
        "scenario",
        "seed",
        "setpoint_n",
        "slip_max_mm",
        "box_dropped",
        "squeeze_error_rms_over_setpoint",
        "squeeze_peak_over_setpoint",
        "friction_margin_min",
        "slip_in_excess_pct",
        "time_in_excess_pct",
        "first_event",
    ]
    return pd.DataFrame(rows, columns=columns).astype({"box_dropped": "Int64"})


_TRACKING = ("tracking_error_mean_rad", "tracking_error_rms_rad", "tracking_error_max_rad")


def motion_table(
    outcomes: Sequence[GraspOutcome], weld: Mapping[tuple[str, str, int], SimResult]
) -> pd.DataFrame:
    """How each run moved: one row per (arm, scenario, seed).

    Columns: arm, scenario, seed, ``accel_limit_violations``, ``accel_peak_ratio``, the
    tracking error's mean, RMS and max [rad], and each over its weld counterpart's
    (``<metric>_over_weld``: the same variant on the same scenario and seed with the weld
    grasp; NaN when that run is not given).

    Args:
        outcomes: the grasp section's runs.
        weld: (variant, scenario, seed) -> the weld run of that variant.
    """
    rows = []
    for o in outcomes:
        arm, scenario, seed = o.key
        row: dict[str, Any] = {"arm": arm, "scenario": _short(scenario), "seed": seed}
        if o.result is not None:
            m = o.result.metrics
            variant = GRASP_ARMS[arm].variant if arm in GRASP_ARMS else arm
            base = weld.get((variant, scenario, seed))
            row["accel_limit_violations"] = m["accel_limit_violations"]
            row["accel_peak_ratio"] = m["accel_peak_ratio"]
            for k in _TRACKING:
                row[k] = m[k]
            for k in _TRACKING:
                row[f"{k}_over_weld"] = _ratio(m[k], base.metrics[k]) if base else _NAN
        rows.append(row)
    columns = [
        "arm",
        "scenario",
        "seed",
        "accel_limit_violations",
        "accel_peak_ratio",
        *_TRACKING,
        *(f"{k}_over_weld" for k in _TRACKING),
    ]
    return pd.DataFrame(rows, columns=columns).astype({"accel_limit_violations": "Int64"})


def grasp_summary(hold: pd.DataFrame, motion: pd.DataFrame, seed: int) -> dict[str, Any]:
    """The values of seed ``seed``: ``{scenario: {arm: {column: value}}}`` (the scorecard's).

    The scenario is its full name (``paper-fast-vibration``); the numbers of both tables.
    """
    both = hold.merge(motion, on=["arm", "scenario", "seed"], how="outer")
    out: dict[str, Any] = {}
    for row in both[both["seed"] == seed].to_dict("records"):
        values = {
            k: (float(v) if not pd.isna(v) else _NAN)
            for k, v in row.items()
            if k not in ("arm", "scenario", "seed", "first_event")
        }
        values["first_event"] = row["first_event"]
        out.setdefault(f"paper-{row['scenario']}", {})[row["arm"]] = values
    return out


def _grid(outcomes: Sequence[GraspOutcome], seed: int) -> dict[tuple[str, str], SimResult | None]:
    return {(o.key[0], o.key[1]): o.result for o in outcomes if o.key[2] == seed}


def _arms_and_scenarios(outcomes: Sequence[GraspOutcome]) -> tuple[list[str], list[str]]:
    """The arms and the scenarios of the runs, each in the order they first appear."""
    arms = list(dict.fromkeys(o.key[0] for o in outcomes))
    return arms, list(dict.fromkeys(o.key[1] for o in outcomes))


def _no_run(ax: Any, what: str) -> None:
    ax.text(0.5, 0.5, f"no run ({what})", transform=ax.transAxes, ha="center")


def squeeze_figure(outcomes: Sequence[GraspOutcome], seed: int) -> Figure:
    """Each pad's normal force against the squeeze set-point and the grip limit.

    One panel per arm (rows) and scenario (columns), the runs of seed ``seed``.
    """
    grid = _grid(outcomes, seed)
    arms, scenarios = _arms_and_scenarios(outcomes)
    fig = Figure(figsize=(6.5 * len(scenarios), 3.0 * len(arms) + 1.0))
    axes = fig.subplots(len(arms), len(scenarios), sharex=True, squeeze=False)
    for i, arm in enumerate(arms):
        for j, scenario in enumerate(scenarios):
            ax = axes[i, j]
            ax.set_title(f"{arm}, {_short(scenario)}", fontsize=10)
            ax.set_ylabel("pad normal force [N]")
            ax.grid(alpha=0.3)
            res = grid.get((arm, scenario))
            if res is None:
                _no_run(ax, "failed")
                continue
            forces = pad_normal_forces_n(res)
            for k, side in enumerate(SIDES):
                ax.plot(res.t, forces[:, k], lw=0.8, label=f"{side} pad")
            top = 0.0
            setpoint = float(res.metrics["squeeze_setpoint_n"])
            ax.axhline(
                setpoint, color="black", ls="--", lw=1.0, label=f"set-point {num(setpoint)} N"
            )
            limit = (res.scenario.get("safety") or {}).get("grip_force_limit_n")
            if limit is not None:
                ax.axhline(
                    float(limit),
                    color="tab:red",
                    ls=":",
                    lw=1.2,
                    label=f"grip limit {num(float(limit))} N",
                )
                top = float(limit)
            finite = forces[np.isfinite(forces)]
            top = max(top, setpoint, float(finite.max()) if finite.size else 0.0)
            ax.set_ylim(top=1.3 * top)  # room for the legend above the traces
            ax.legend(fontsize=7, loc="upper right", ncol=2)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(
        f"Friction grasp: each pad's normal force on the box against the squeeze "
        f"set-point (seed {seed})",
        fontsize=11,
    )
    fig.tight_layout()
    return fig


def _spans(mask: NDArray[np.bool_], t: NDArray[np.float64]) -> list[tuple[float, float]]:
    """The [start, end] times of each run of True in ``mask``."""
    edges = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    return [(float(t[a]), float(t[b - 1])) for a, b in zip(edges[::2], edges[1::2])]


def slip_figure(outcomes: Sequence[GraspOutcome], seed: int) -> Figure:
    """Slip against time, executed excess of a_max shaded; beneath, max |a| / a_max.

    For each arm (row pairs) and scenario (columns), the runs of seed ``seed``: each pad's
    slip over the box [mm, log scale] with the tolerance (1 mm) and the drop threshold
    (20 mm), the spans where some joint's executed |a| exceeded a_max shaded red; below it,
    the largest executed |a| / a_max over the joints, with the limit at 1.
    """
    grid = _grid(outcomes, seed)
    arms, scenarios = _arms_and_scenarios(outcomes)
    fig = Figure(figsize=(6.5 * len(scenarios), 3.6 * len(arms) + 1.0))
    spec = fig.add_gridspec(2 * len(arms), len(scenarios), height_ratios=[2.2, 1.0] * len(arms))
    floor = 1e-3
    for i, arm in enumerate(arms):
        for j, scenario in enumerate(scenarios):
            top = fig.add_subplot(spec[2 * i, j])
            low = fig.add_subplot(spec[2 * i + 1, j], sharex=top)
            top.set_title(f"{arm}, {_short(scenario)}", fontsize=10)
            top.set_ylabel("slip [mm]")
            low.set_ylabel("max |a| / a_max")
            low.set_xlabel("time [s]")
            for ax in (top, low):
                ax.grid(alpha=0.3)
            res = grid.get((arm, scenario))
            if res is None:
                _no_run(top, "failed")
                continue
            slip = np.maximum(slip_series_mm(res), floor)
            ratio = accel_ratio_series(res)
            over = ratio > 1.0
            for k, (a, b) in enumerate(_spans(over, res.t)):
                for ax in (top, low):
                    ax.axvspan(
                        a - 0.5 * res.control_dt_s,
                        b + 0.5 * res.control_dt_s,
                        color="tab:red",
                        alpha=0.25,
                        lw=0,
                        label="|a| > a_max" if k == 0 and ax is top else None,
                    )
            for k, side in enumerate(SIDES):
                top.plot(res.t, slip[:, k], lw=0.9, label=f"{side} pad")
            # every sample over a_max also as a marker: a 1 ms span is too thin to see
            top.plot(
                res.t[over],
                slip[over].max(axis=1),
                ls="none",
                marker="x",
                ms=5,
                color="tab:red",
                zorder=5,
            )
            low.plot(
                res.t[over], ratio[over], ls="none", marker="x", ms=5, color="tab:red", zorder=5
            )
            top.axhline(
                SLIP_TOLERANCE_MM,
                color="black",
                ls="--",
                lw=1.0,
                label=f"tolerance {SLIP_TOLERANCE_MM:g} mm",
            )
            top.axhline(
                1e3 * DROP_SLIP_M,
                color="tab:red",
                ls=":",
                lw=1.2,
                label=f"drop {1e3 * DROP_SLIP_M:g} mm",
            )
            top.set_yscale("log")
            top.set_ylim(floor / 2, 1e3 * DROP_SLIP_M * 40)  # room for the legend at the top
            top.legend(fontsize=7, loc="upper left", ncol=5)
            low.plot(res.t, ratio, color="0.3", lw=0.7)
            low.axhline(1.0, color="tab:red", ls="--", lw=1.0)
            low.set_yscale("log")
            n = int(res.metrics["accel_limit_violations"])
            low.text(
                0.01,
                0.06,
                f"{n} samples over a_max (x)",
                transform=low.transAxes,
                fontsize=8,
                bbox={"facecolor": "white", "alpha": 0.8, "lw": 0},
            )
    fig.suptitle(
        f"Friction grasp: slip over the pads against executed acceleration "
        f"(red: some joint's |a| > a_max; seed {seed})",
        fontsize=11,
    )
    fig.tight_layout()
    return fig


def _notes(hold: pd.DataFrame, motion: pd.DataFrame) -> list[str]:
    notes = [
        "Friction grasp (task.grasp.mode = friction, the auto set-point), the runs of E1-E3's "
        "binding scenarios, each to its end (no safety stop). PID runs with the same "
        "internal-force layer as the regulated composite.",
        "slip_in_excess_pct: the share of the slip accrued at, or up to "
        f"{1e3 * EXCESS_WINDOW_S:g} ms after, a sample where some joint's executed |a| "
        "exceeded a_max; time_in_excess_pct: the share of the run those windows cover. A slip "
        "share well above the time share is slip caused by the excess.",
        "*_over_weld: the tracking error over the same variant's on the same scenario and seed "
        "with the weld grasp (the ablation's run).",
    ]
    both = hold.merge(motion, on=["arm", "scenario", "seed"], how="left")
    for row in both.to_dict("records"):
        if pd.isna(row.get("slip_max_mm")):
            notes.append(
                f"{row['arm']}, {row['scenario']}, seed {row['seed']}: failed "
                f"({row['first_event']})."
            )
            continue
        dropped = "dropped the box" if row["box_dropped"] else "held the box"
        notes.append(
            f"{row['arm']}, {row['scenario']}, seed {row['seed']}: {dropped}, slip "
            f"{num(row['slip_max_mm'])} mm, {int(row['accel_limit_violations'])} samples over "
            f"a_max (peak {num(row['accel_peak_ratio'])}), slip in excess windows "
            f"{num(row['slip_in_excess_pct'])} % over {num(row['time_in_excess_pct'])} % of "
            f"the run; first event: {row['first_event']}."
        )
    return notes


def experiment_grasp(
    outcomes: Sequence[GraspOutcome],
    weld: Mapping[tuple[str, str, int], SimResult],
    seed: int = 0,
) -> ExperimentOutput:
    """The grasp section: the hold and motion tables, the squeeze and slip figures.

    Args:
        outcomes: the runs (:func:`~dualarm.experiments.grasp.run_grasp`).
        weld: (variant, scenario, seed) -> the weld runs (the ablation's), for the ratios.
        seed: the seed the figures and the summary (the scorecard's values) show.
    """
    out = ExperimentOutput("Grasp: E1-E3 with the friction grasp")
    hold = hold_table(outcomes)
    motion = motion_table(outcomes, weld)
    out.tables["grasp_hold"] = hold
    out.tables["grasp_motion"] = motion
    out.figures["grasp_squeeze"] = squeeze_figure(outcomes, seed)
    out.figures["grasp_slip"] = slip_figure(outcomes, seed)
    out.summary = grasp_summary(hold, motion, seed)
    out.notes.extend(_notes(hold, motion))
    return out


class GraspSection(Experiment):
    """E1-E3's binding runs with the friction grasp.

    The composite with and without internal-force regulation, and PID. The quick run's
    budget (a friction run costs 3-10 weld runs): the scorecard's scenario
    (paper-fast-vibration) at the reproduction's seed; the full run: both binding scenarios
    at two seeds.
    """

    name = "Grasp"
    stage = "grasp trials"
    targets = GRASP_TARGETS

    @staticmethod
    def seeds(settings: Settings) -> tuple[int, ...]:
        """The seeds it runs."""
        return (settings.seed,) if settings.quick else (settings.seed, settings.seed + 1)

    @staticmethod
    def scenarios(settings: Settings) -> tuple[str, ...]:
        """The scenarios it runs."""
        return (VIBRATION,) if settings.quick else SCENARIOS

    def run(self, ctx: Context) -> tuple[GraspRuns, TrialRun]:
        """Every arm on its scenarios and seeds, with the weld runs to compare with."""
        s = ctx.settings
        return run_grasp(
            ctx.store, self.seeds(s), ctx.backend, ctx.progress, scenarios=self.scenarios(s)
        )

    def outputs(self, results: GraspRuns, settings: Settings) -> list[ExperimentOutput]:
        """The section's tables and figures."""
        return [experiment_grasp(results.outcomes, results.weld, settings.seed)]

    def measured(self, results: GraspRuns, outputs: list[ExperimentOutput]) -> dict[str, Any]:
        """Its summary, ``{"Grasp": {scenario: {arm: values}}}``."""
        return {"Grasp": dict(outputs[0].summary)}

    def rows(self, results: GraspRuns, settings: Settings) -> list[dict[str, Any]]:
        """One row per arm, scenario and seed (experiment "Grasp", the variant: the arm)."""
        rows = []
        for g in results.outcomes:
            arm, scenario, seed = g.key
            row = {
                "experiment": "Grasp",
                "variant": arm,
                "scenario": scenario,
                "seed": seed,
                "trial": -1,
                "error": g.error,
            }
            if g.result is not None:
                row["controller"] = g.result.controller
                row.update({k: v for k, v in g.result.metrics.items() if k not in WALL_CLOCK})
            rows.append(row)
        return rows

    def config(self, settings: Settings) -> dict[str, Any]:
        """Its seeds and scenarios."""
        return {
            "grasp_seeds": list(self.seeds(settings)),
            "grasp_scenarios": list(self.scenarios(settings)),
        }
