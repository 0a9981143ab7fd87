"""E4 (Table 3): randomised handling trials, run on the trial engine; placed / correct, F1.

Each trial draws a box (mass, centre-of-mass offset), a place pose and whether the base
vibrates (:func:`make_trials`); every controller runs it on paper-nominal with those
overrides (:func:`trial_overrides`), ending at the first safety-stop condition. A run is one
engine trial (:mod:`dualarm.experiments.engine`), stored with its metrics, so a rerun of
``dualarm reproduce`` into the same folder runs only the trials it has not finished.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from dualarm.errors import ConfigError, DualArmError
from dualarm.experiments.engine import Backend, Trial, TrialOptions, TrialRun, run_trials
from dualarm.experiments.paper import PAPER, ExperimentOutput
from dualarm.experiments.store import TrialStore
from dualarm.tasks.scenario import Scenario, load_scenario

__all__ = [
    "E4_CONTROLLERS",
    "E4_SCENARIO",
    "E4_TIMING",
    "TrialOutcome",
    "count_outcomes",
    "e4_trials",
    "experiment_e4",
    "make_trials",
    "run_e4",
    "trial_overrides",
]

E4_SCENARIO = "paper-nominal"
"""The scenario every E4 trial overrides."""

E4_CONTROLLERS = ("composite", "pid")
"""The controllers of Table 3, in its order."""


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
    """The randomised trial parameters, from a seeded generator (E4, docs/results.md).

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


def e4_trials(
    params: Sequence[dict[str, Any]],
    seed: int = 0,
    controllers: Sequence[str] = E4_CONTROLLERS,
    base: Scenario | None = None,
) -> list[tuple[Trial, dict[str, Any]]]:
    """The engine trials of E4: for each trial's parameters, one per controller.

    Trial ``k`` runs with seed ``seed + k`` and stops at the first safety-stop condition.

    Returns:
        (trial, its parameters) pairs, trial by trial, controllers in the given order.

    Raises:
        ConfigError: a trial's overrides give an invalid scenario.
    """
    base = base or load_scenario(E4_SCENARIO)
    out = []
    for p in params:
        overrides = trial_overrides(p)
        scn = base.with_overrides(overrides)
        run_seed = int(seed) + int(p["trial"])
        for controller in controllers:
            trial = Trial.for_scenario(controller, run_seed, scn, overrides, E4_SCENARIO,
                                       stop_on_safety=True)  # fmt: skip
            out.append((trial, p))
    return out


def _outcome(store: TrialStore, trial: Trial, params: dict[str, Any], tol: Any) -> TrialOutcome:
    """The outcome of a finished E4 trial, from its record and metrics."""
    rec = store.record(trial.trial_id)
    if rec is None:
        raise ConfigError(f"E4 trial {trial.trial_id} did not finish")
    k = int(params["trial"])
    if rec.status == "error":  # a build or run failure (e.g. an unreachable place pose)
        nan = float("nan")
        return TrialOutcome(k, trial.controller, False, False, nan, nan, str(rec.error_type),
                            params)  # fmt: skip
    metrics = store.metrics(trial.trial_id)
    placed = rec.safety_stop is None and bool(rec.completed)
    # the final box error against the place pose is a metric of the run
    dp = metrics["object_position_error_final_m"]
    dr_deg = metrics["object_orientation_error_final_deg"]
    correct = placed and dp <= tol.position_tol_m and dr_deg <= tol.orientation_tol_deg
    return TrialOutcome(k, trial.controller, placed, bool(correct), dp, dr_deg,
                        rec.safety_stop or "", params)  # fmt: skip


def run_e4(
    store: TrialStore,
    n_trials: int,
    seed: int = 0,
    backend: Backend | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[TrialOutcome], TrialRun]:
    """Run the unfinished E4 trials into ``store`` (hold its lock) and read every outcome.

    Only the metrics of each run are stored (no time series). A failure of the library
    (``UnreachablePose``, ``SimulationDiverged``, ...) is that trial's outcome, not placed;
    any other exception ends the run.

    Returns:
        The outcomes, trial by trial and :data:`E4_CONTROLLERS` in order, and what the
        engine ran.
    """
    base = load_scenario(E4_SCENARIO)
    pairs = e4_trials(make_trials(n_trials, seed), seed, base=base)
    options = TrialOptions(timeseries=False, errors=(DualArmError,))
    ran = run_trials(store, [t for t, _ in pairs], {E4_SCENARIO: base}, backend, options,
                     progress)  # fmt: skip
    outcomes = [_outcome(store, trial, params, base.success) for trial, params in pairs]
    return outcomes, ran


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
