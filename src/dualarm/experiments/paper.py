"""The paper's experiments (section 4): E1 to E4 and an ablation, as data.

Each experiment function takes simulation results and returns an :class:`ExperimentOutput`
(pandas tables and matplotlib figures); nothing here prints. :func:`run_paper_experiments`
runs every simulation (optionally in parallel processes) and builds all of them.

- E1, Fig. 4: nominal handling; acceleration of the lower joints (U axis) of both arms under
  PID ("before") and the composite method ("after"), with the +-a_max lines.
- E2, Fig. 5: desired and actual trajectories of the upper (L) and lower (U) joints of both
  arms; mean and max tracking error (paper: 0.062 and 0.08 rad).
- E3, Fig. 6 and Table 2: the same under 0.5 m/s^2, 5 Hz base vibration; the four joints'
  tracking errors at t = 2, 4, ..., 18 s (paper: mean 0.078, max 0.13 rad).
- E4, Table 3: randomised handling trials; placed / correct, precision, recall, F1.
- Ablation: composite, composite without governor, sliding mode alone, computed torque,
  Slotine-Li and PID on both scenarios.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from dualarm.errors import ConfigError, DualArmError
from dualarm.sim.result import SimResult

__all__ = [
    "ABLATION",
    "PAPER",
    "ExperimentOutput",
    "Reproduction",
    "RunSpec",
    "TrialOutcome",
    "ablation",
    "count_outcomes",
    "experiment_e1",
    "experiment_e2",
    "experiment_e3",
    "experiment_e4",
    "make_trials",
    "run_paper_experiments",
    "run_trial",
]

#: The paper's reported figures.
PAPER: dict[str, Any] = {
    "e2_mean_rad": 0.062,
    "e2_max_rad": 0.08,
    "e3_mean_rad": 0.078,
    "e3_max_rad": 0.13,
    "table2": {  # t [s]: (left upper, left lower, right upper, right lower) [rad]
        2: (0.11, 0.11, 0.12, 0.11),
        4: (0.09, 0.11, 0.10, 0.12),
        6: (0.13, 0.08, 0.09, 0.09),
        8: (0.08, 0.10, 0.10, 0.10),
        10: (0.10, 0.07, 0.08, 0.08),
        12: (0.09, 0.08, 0.06, 0.07),
        14: (0.06, 0.07, 0.07, 0.05),
        16: (0.04, 0.05, 0.05, 0.06),
        18: (0.02, 0.04, 0.02, 0.03),
    },
    "table3": {  # [%]: precision ("accuracy rate"), recall, F1
        "composite": (96.4, 95.8, 96.1),
        "pid": (84.0, 85.2, 84.6),
    },
}

#: Ablation variants: label -> (controller, extra parameters).
ABLATION: dict[str, tuple[str, dict[str, Any]]] = {
    "composite": ("composite", {}),
    "composite, no governor": ("composite", {"governor": "off"}),
    "sliding mode alone": ("smc", {}),
    "computed torque": ("computed_torque", {}),
    "Slotine-Li": ("slotine_li", {}),
    "PID": ("pid", {}),
}
SCENARIOS = ("paper-nominal", "paper-vibration")
UPPER, LOWER = "joint_2_l", "joint_4_u"  # the paper's "upper" and "lower" joints of an arm
WALL_CLOCK = ("control_compute_us_p50", "control_compute_us_p99")


@dataclass(frozen=True)
class RunSpec:
    """One simulation: a shipped scenario, a controller and its extra parameters."""

    scenario: str
    controller: str
    params: tuple[tuple[str, Any], ...] = ()
    seed: int = 0
    label: str = ""


@dataclass
class ExperimentOutput:
    """What one experiment produced.

    Attributes:
        name: e.g. "E3".
        tables: name -> DataFrame (the paper's figures beside ours).
        figures: file stem -> matplotlib Figure.
        summary: headline numbers for metrics.json.
        notes: observations to show with the tables (honest caveats).
    """

    name: str
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    figures: dict[str, Figure] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _run_spec(spec: RunSpec) -> SimResult:
    from dualarm.run import simulate

    return simulate(spec.scenario, spec.controller, seed=spec.seed,
                    controller_params=dict(spec.params))  # fmt: skip


def _map(fn: Callable[[Any], Any], items: Sequence[Any], jobs: int,
         progress: Callable[[int, int], None] | None) -> list[Any]:  # fmt: skip
    """Map in ``jobs`` processes (1: in this process), keeping the order of ``items``."""
    out: list[Any] = [None] * len(items)
    done = 0
    if jobs <= 1:
        for i, item in enumerate(items):
            out[i] = fn(item)
            done += 1
            if progress:
                progress(done, len(items))
        return out
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(fn, item): i for i, item in enumerate(items)}
        from concurrent.futures import as_completed

        for future in as_completed(futures):
            out[futures[future]] = future.result()
            done += 1
            if progress:
                progress(done, len(items))
    return out


# ------------------------------------------------------------------------------ E1-E3
def _joint(res: SimResult, side: str, which: str) -> int:
    return res.joint_names.index(f"arm_{side}_{which}")


def _accel_figure(pid: SimResult, ours: SimResult, title: str) -> Figure:
    fig = Figure(figsize=(10, 6.5))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, side, letter in zip(axes, ("left", "right"), ("a", "b")):
        j = _joint(ours, side, LOWER)
        a_max = ours.a_max[j]
        ax.plot(pid.t, pid.a[:, j], color="0.55", lw=0.8, label="before: PID")
        ax.plot(ours.t, ours.a[:, j], color="tab:blue", lw=0.9, label="after: composite (ours)")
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


def experiment_e1(pid: SimResult, ours: SimResult) -> ExperimentOutput:
    """E1 (Fig. 4): lower-joint accelerations, nominal handling, PID vs composite."""
    out = ExperimentOutput("E1: lower-joint accelerations, nominal (Fig. 4)")
    out.figures["fig4_accel_nominal"] = _accel_figure(
        pid, ours, "Fig. 4: lower-joint acceleration, nominal handling"
    )
    table = _accel_table({"PID": pid, "composite": ours})
    out.tables["E1 lower-joint accelerations (nominal)"] = table
    out.summary = {
        "pid_accel_limit_violations": pid.metrics["accel_limit_violations"],
        "composite_accel_limit_violations": ours.metrics["accel_limit_violations"],
        "pid_lr_accel_mismatch_rms": pid.metrics["lr_accel_mismatch_rms"],
        "composite_lr_accel_mismatch_rms": ours.metrics["lr_accel_mismatch_rms"],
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


def _trajectory_figure(ours: SimResult, title: str) -> Figure:
    fig = Figure(figsize=(11, 7))
    axes = fig.subplots(2, 2, sharex=True)
    panels = [("left", UPPER, "a"), ("left", LOWER, "b"), ("right", UPPER, "c"),
              ("right", LOWER, "d")]  # fmt: skip
    for ax, (side, which, letter) in zip(axes.ravel(), panels):
        j = _joint(ours, side, which)
        ax.plot(ours.t, ours.q_ref[:, j], "k--", lw=1.2, label="desired")
        ax.plot(ours.t, ours.q[:, j], color="tab:blue", lw=1.0, label="actual (composite)")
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


def experiment_e2(ours: SimResult) -> ExperimentOutput:
    """E2 (Fig. 5): desired vs actual trajectories; mean and max tracking error."""
    out = ExperimentOutput("E2: trajectories and tracking error, nominal (Fig. 5)")
    out.figures["fig5_trajectories"] = _trajectory_figure(
        ours, "Fig. 5: desired and actual trajectories, nominal handling (composite)"
    )
    m = ours.metrics
    out.tables["E2 tracking error (nominal)"] = pd.DataFrame([
        {"measure": "tracking_error_mean_rad", "paper": PAPER["e2_mean_rad"],
         "ours": m["tracking_error_mean_rad"], "target": 0.006},
        {"measure": "tracking_error_max_rad", "paper": PAPER["e2_max_rad"],
         "ours": m["tracking_error_max_rad"], "target": 0.02},
    ])  # fmt: skip
    out.summary = {"tracking_error_mean_rad": m["tracking_error_mean_rad"],
                   "tracking_error_max_rad": m["tracking_error_max_rad"]}  # fmt: skip
    return out


def experiment_e3(pid: SimResult, ours: SimResult) -> ExperimentOutput:
    """E3 (Fig. 6, Table 2): accelerations and tracking errors under base vibration."""
    out = ExperimentOutput("E3: base vibration (Fig. 6, Table 2)")
    out.figures["fig6_accel_vibration"] = _accel_figure(
        pid, ours, "Fig. 6: lower-joint acceleration under 0.5 m/s$^2$, 5 Hz base vibration"
    )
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
    m = ours.metrics
    out.tables["E3 tracking error (vibration)"] = pd.DataFrame([
        {"measure": "tracking_error_mean_rad", "paper": PAPER["e3_mean_rad"],
         "ours": m["tracking_error_mean_rad"], "target": 0.008},
        {"measure": "tracking_error_max_rad", "paper": PAPER["e3_max_rad"],
         "ours": m["tracking_error_max_rad"], "target": 0.03},
    ])  # fmt: skip
    out.tables["E3 lower-joint accelerations (vibration)"] = _accel_table(
        {"PID": pid, "composite": ours}
    )
    out.summary = {"tracking_error_mean_rad": m["tracking_error_mean_rad"],
                   "tracking_error_max_rad": m["tracking_error_max_rad"],
                   "accel_limit_violations": m["accel_limit_violations"],
                   "pid_accel_limit_violations": pid.metrics["accel_limit_violations"],
                   "lr_accel_mismatch_rms": m["lr_accel_mismatch_rms"],
                   "pid_lr_accel_mismatch_rms": pid.metrics["lr_accel_mismatch_rms"]}  # fmt: skip
    if pid.metrics["accel_limit_violations"] == 0:
        out.notes.append(
            "Measured: under vibration PID also stays within a_max here (peak "
            f"{pid.metrics['accel_peak_ratio']:.2f} a_max)."
        )
    return out


# ------------------------------------------------------------------------------ ablation
def ablation(results: dict[tuple[str, str], SimResult]) -> ExperimentOutput:
    """Every ablation variant on both scenarios: key metrics and a bar chart."""
    out = ExperimentOutput("Ablation")
    keys = ("tracking_error_mean_rad", "tracking_error_max_rad", "accel_limit_violations",
            "accel_peak_ratio", "lr_accel_mismatch_rms", "internal_force_max_n",
            "torque_saturation_fraction", "chattering_index",
            "object_position_error_final_m")  # fmt: skip
    rows = []
    for (label, scenario), res in results.items():
        rows.append({"variant": label, "scenario": scenario,
                     **{k: res.metrics[k] for k in keys}})  # fmt: skip
    table = pd.DataFrame(rows)
    out.tables["ablation"] = table
    fig = Figure(figsize=(12, 7))
    axes = fig.subplots(2, 2)
    shown = (("tracking_error_max_rad", "max tracking error [rad]", True),
             ("accel_peak_ratio", "peak |a| / a_max", False),
             ("lr_accel_mismatch_rms", "left/right accel mismatch (RMS / a_max)", False),
             ("internal_force_max_n", "max internal (squeeze) force [N]", False))  # fmt: skip
    labels = list(dict.fromkeys(table["variant"]))
    x = np.arange(len(labels))
    for ax, (key, ylabel, log) in zip(axes.ravel(), shown):
        for k, scenario in enumerate(SCENARIOS):
            sub = table[table["scenario"] == scenario].set_index("variant").reindex(labels)
            ax.bar(x + (k - 0.5) * 0.38, sub[key].to_numpy(), width=0.38,
                   label=scenario.replace("paper-", ""))  # fmt: skip
        if key == "accel_peak_ratio":
            ax.axhline(1.0, color="tab:red", ls="--", lw=1.0, label="$a_{max}$")
        if log:
            ax.set_yscale("log")
        ax.set_xticks(x, labels, rotation=25, ha="right", fontsize=8)
        ax.set_ylabel(ylabel, fontsize=9)
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8)
    fig.suptitle("Ablation on the SDA10 handling task")
    fig.tight_layout()
    out.figures["ablation"] = fig
    return out


# ------------------------------------------------------------------------------ E4
@dataclass(frozen=True)
class TrialOutcome:
    """One randomised handling trial with one controller.

    Attributes:
        trial: trial index; controller: name.
        placed: ran to the end without a safety stop.
        correct: placed, final box error within the position and orientation tolerances.
        position_error_m, orientation_error_deg: final box error.
        stop_reason: the safety stop ("acceleration", "torque_saturation", "grip_force") or
            an error type (e.g. "SimulationDiverged"), or "".
        params: the trial's parameters (box mass, offset, place pose, vibration).
    """

    trial: int
    controller: str
    placed: bool
    correct: bool
    position_error_m: float
    orientation_error_deg: float
    stop_reason: str
    params: dict[str, Any]


def count_outcomes(outcomes: Sequence[TrialOutcome]) -> pd.DataFrame:
    """Precision = correct / placed (the paper's "accuracy rate"), recall = correct / N, F1.

    One row per controller: n, placed, correct, precision_pct, recall_pct, f1_pct.
    """
    rows = []
    for controller in dict.fromkeys(o.controller for o in outcomes):
        mine = [o for o in outcomes if o.controller == controller]
        n = len(mine)
        placed = sum(o.placed for o in mine)
        correct = sum(o.correct for o in mine)
        precision = correct / placed if placed else 0.0
        recall = correct / n if n else 0.0
        f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
        rows.append({"controller": controller, "n": n, "placed": placed, "correct": correct,
                     "precision_pct": 100 * precision, "recall_pct": 100 * recall,
                     "f1_pct": 100 * f1})  # fmt: skip
    return pd.DataFrame(rows)


def make_trials(n: int, seed: int = 0) -> list[dict[str, Any]]:
    """The randomised trial parameters, from a seeded generator (DESIGN.md section 7).

    Box mass uniform in [2, 18] kg; centre-of-mass offset uniform in a ball of 0.1 m; the place
    pose uniform over a sector in front of the robot (distance 0.75-0.95 m from the torso
    axis, bearing 20-60 deg to the left, height 0.78-0.95 m, box turned to face the torso);
    vibration (0.5 m/s^2, 5 Hz, vertical) on in every other trial.
    """
    if n < 1:
        raise ConfigError(f"trials must be >= 1, got {n}")
    rng = np.random.default_rng([int(seed), 4])
    trials = []
    for k in range(n):
        direction = rng.normal(size=3)
        offset = direction / np.linalg.norm(direction) * 0.1 * rng.uniform() ** (1 / 3)
        radius, bearing = rng.uniform(0.75, 0.95), np.deg2rad(rng.uniform(20.0, 60.0))
        trials.append({
            "trial": k,
            "box_mass_kg": float(rng.uniform(2.0, 18.0)),
            "box_com_offset_m": [float(x) for x in offset],
            "place_xyz_yaw": [float(radius * np.cos(bearing)), float(radius * np.sin(bearing)),
                              float(rng.uniform(0.78, 0.95)), float(bearing)],
            "vibration": k % 2 == 1,
        })  # fmt: skip
    return trials


#: The E4 task: pick, lift, carry to the trial's place pose (from above), lower, place.
E4_TIMING = {"task.segment_duration_s": [3.0, 4.0, 3.0], "task.dwell_s": [0.5, 0.75, 0.75, 1.0]}


def trial_overrides(params: dict[str, Any]) -> dict[str, Any]:
    """The scenario overrides of one E4 trial (on top of paper-nominal)."""
    x, y, z, yaw = params["place_xyz_yaw"]
    overrides: dict[str, Any] = {
        "task.box_mass_kg": params["box_mass_kg"],
        "task.box_com_offset_m": params["box_com_offset_m"],
        "task.waypoints": [[0.85, 0.0, 0.80, 0.0, 0.0, 0.0], [0.85, 0.0, 1.05, 0.0, 0.0, 0.0],
                           [x, y, z + 0.2, 0.0, 0.0, yaw], [x, y, z, 0.0, 0.0, yaw]],
        **E4_TIMING,
    }  # fmt: skip
    if params["vibration"]:
        overrides["disturbance.vibration.amplitude_mps2"] = 0.5
        overrides["disturbance.vibration.frequency_hz"] = 5.0
    return overrides


def run_trial(job: tuple[dict[str, Any], tuple[str, ...], int]) -> list[TrialOutcome]:
    """Run one E4 trial with each controller (the task is built once and shared)."""
    from dualarm.run import simulate
    from dualarm.tasks import build_handling_task, load_scenario

    params, controllers, seed = job
    scn = load_scenario("paper-nominal", overrides=trial_overrides(params))
    outcomes = []
    try:
        task = build_handling_task(scn)
    except DualArmError as exc:  # an unreachable place pose fails every controller alike
        return [TrialOutcome(params["trial"], c, False, False, float("nan"), float("nan"),
                             type(exc).__name__, params) for c in controllers]  # fmt: skip
    tol = scn.success
    for controller in controllers:
        try:
            res = simulate(scn, controller, seed=seed + params["trial"], task=task,
                           stop_on_safety=True)  # fmt: skip
        except DualArmError as exc:
            outcomes.append(TrialOutcome(params["trial"], controller, False, False,
                                         float("nan"), float("nan"), type(exc).__name__,
                                         params))  # fmt: skip
            continue
        stop = res.info["safety_stop"]
        placed = stop is None and bool(res.info["completed"])
        # the final box error against the place pose (res.box_target) is already a metric
        dp = res.metrics["object_position_error_final_m"]
        dr_deg = res.metrics["object_orientation_error_final_deg"]
        correct = placed and dp <= tol.position_tol_m and dr_deg <= tol.orientation_tol_deg
        outcomes.append(TrialOutcome(params["trial"], controller, placed, bool(correct), dp,
                                     dr_deg, "" if stop is None else stop["reason"],
                                     params))  # fmt: skip
    return outcomes


def experiment_e4(outcomes: Sequence[TrialOutcome]) -> ExperimentOutput:
    """E4 (Table 3): handling accuracy over the randomised trials."""
    out = ExperimentOutput("E4: randomised handling trials (Table 3)")
    counts = count_outcomes(outcomes).set_index("controller")
    rows = []
    for measure, column, k in (("precision (accuracy rate)", "precision_pct", 0),
                               ("recall", "recall_pct", 1), ("F1", "f1_pct", 2)):  # fmt: skip
        row: dict[str, Any] = {"measure": measure}
        for controller in ("composite", "pid"):
            row[f"paper_{controller}_pct"] = PAPER["table3"][controller][k]
            row[f"ours_{controller}_pct"] = (
                float(counts.loc[controller, column]) if controller in counts.index else None
            )
        rows.append(row)
    out.tables["table3_handling_accuracy"] = pd.DataFrame(rows)
    out.tables["E4 trial counts"] = counts.reset_index()
    stops = pd.Series([o.stop_reason for o in outcomes if o.stop_reason], dtype=object)
    out.summary = {
        c: {k: float(counts.loc[c, k]) for k in ("n", "placed", "correct", "precision_pct",
                                                 "recall_pct", "f1_pct")}
        for c in counts.index
    }  # fmt: skip
    if len(stops):
        out.notes.append("Safety stops and failures: " + ", ".join(
            f"{reason} x{count}" for reason, count in stops.value_counts().items()))  # fmt: skip
    return out


# ------------------------------------------------------------------------------ driver
@dataclass
class Reproduction:
    """Everything ``dualarm reproduce`` produced."""

    experiments: list[ExperimentOutput]
    runs: dict[tuple[str, str], SimResult]
    outcomes: list[TrialOutcome]
    config: dict[str, Any]
    wall_time_s: float = 0.0

    def results_frame(self) -> pd.DataFrame:
        """One row per simulation run and per E4 trial outcome (for results.parquet)."""
        rows = []
        for (label, scenario), res in self.runs.items():
            metrics = {k: v for k, v in res.metrics.items() if k not in WALL_CLOCK}
            rows.append({"experiment": "E1-E3+ablation", "variant": label, "scenario": scenario,
                         "controller": res.controller, "seed": res.seed, "trial": -1,
                         **metrics})  # fmt: skip
        for o in self.outcomes:
            rows.append({"experiment": "E4", "variant": o.controller, "scenario": "paper-nominal",
                         "controller": o.controller, "seed": -1, "trial": o.trial,
                         "placed": o.placed, "correct": o.correct,
                         "object_position_error_final_m": o.position_error_m,
                         "object_orientation_error_final_deg": o.orientation_error_deg,
                         "stop_reason": o.stop_reason,
                         "box_mass_kg": o.params["box_mass_kg"],
                         "vibration": o.params["vibration"]})  # fmt: skip
        return pd.DataFrame(rows)


def run_paper_experiments(
    quick: bool = False,
    trials: int | None = None,
    jobs: int | None = None,
    seed: int = 0,
    progress: Callable[[str, int, int], None] | None = None,
) -> Reproduction:
    """Run E1-E4 and the ablation.

    Args:
        quick: 20 E4 trials instead of 200.
        trials: override the number of E4 trials.
        jobs: worker processes (default: the number of CPUs).
        seed: seeds the plants' mass factors and noise, and the E4 trial generator.
        progress: called as progress(stage, done, total).
    """
    import time

    start = time.perf_counter()
    n_trials = trials if trials is not None else (20 if quick else 200)
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise ConfigError(f"jobs must be >= 1, got {jobs}")
    specs = [RunSpec(scenario, controller, tuple(sorted(params.items())), seed, label)
             for label, (controller, params) in ABLATION.items()
             for scenario in SCENARIOS]  # fmt: skip
    step = (lambda stage: lambda d, n: progress(stage, d, n)) if progress else (lambda s: None)
    results = _map(_run_spec, specs, jobs, step("simulations"))
    runs = {(spec.label, spec.scenario): res for spec, res in zip(specs, results)}
    trial_params = make_trials(n_trials, seed)
    jobs_e4 = [(p, ("composite", "pid"), seed) for p in trial_params]
    outcomes = [o for group in _map(run_trial, jobs_e4, jobs, step("E4 trials")) for o in group]
    experiments = [
        experiment_e1(runs[("PID", "paper-nominal")], runs[("composite", "paper-nominal")]),
        experiment_e2(runs[("composite", "paper-nominal")]),
        experiment_e3(runs[("PID", "paper-vibration")], runs[("composite", "paper-vibration")]),
        experiment_e4(outcomes),
        ablation(runs),
    ]
    config = {"quick": quick, "trials": n_trials, "jobs": jobs, "seed": seed,
              "scenarios": list(SCENARIOS), "e4_timing": E4_TIMING}  # fmt: skip
    return Reproduction(experiments, runs, outcomes, config, time.perf_counter() - start)
