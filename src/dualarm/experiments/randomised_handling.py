"""E4 (Table 3): randomised handling trials on binding references, run on the trial engine.

Each trial draws a box (mass, centre-of-mass offset), a place pose and whether the base
vibrates (:func:`make_trials`); every controller runs it on paper-fast-nominal with those
overrides (:func:`trial_overrides`): every segment at the shortest duration the planner allows
(``"min"``), so the limiting joint's reference reaches ``accel_scale * a_max``, and the run ends
at the first safety-stop condition. A run is one engine trial
(:mod:`dualarm.trials.engine`), stored with its metrics, so a rerun of
``dualarm reproduce`` into the same folder runs only the trials it has not finished.

Of ``N`` trials of a controller, ``placed`` ran to the end without a safety stop or a failure,
and ``correct`` were placed with the final box error within the scenario's ``[success]``
tolerance (5 mm and 1 deg, the paper's sense). The rates (:func:`count_outcomes`):

- completion = placed / N;
- success = correct / N, at that tolerance and at :data:`STRICT_TOLERANCE` (1 mm, 0.2 deg);
- the paper's measures: precision = correct / placed (its "accuracy rate"),
  recall = correct / N (the success rate under another name), F1 = 2 P R / (P + R).

The final box errors of the placed trials are reported as distributions (p50, p95, max:
:func:`error_percentiles`; a histogram: :func:`error_histogram`), since a success rate at a
tolerance far above them says little about them.

The trials also run with the friction grasp (``grasp="friction"``: ``task.grasp.mode =
"friction"``, the auto set-point, each controller with the internal-force layer on, its
default there, and the composite without it: :data:`E4_FRICTION_CONTROLLERS`). Then a correct
placement also needs the box held: no drop and a slip of at most :data:`SLIP_TOLERANCE_MM` (1
mm) over the pads (``slip_max_mm``); a trial placed within the error tolerance with 2 mm of
slip is placed but not correct (:func:`placement_correct`). :func:`experiment_e4_friction`
reports those trials.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from dualarm.config import SuccessSection
from dualarm.errors import ConfigError, DualArmError
from dualarm.experiments.base import Context, Experiment, Settings
from dualarm.experiments.paper import E4_TARGETS, GRASP_UNREGULATED, PAPER, ExperimentOutput
from dualarm.scenario import Scenario, load_scenario
from dualarm.trials.engine import Backend, Trial, TrialOptions, TrialRun, run_trials
from dualarm.trials.store import TrialStore

__all__ = [
    "E4",
    "E4Friction",
    "E4_CONTROLLERS",
    "E4_FRICTION_CONTROLLERS",
    "E4_VARIANTS",
    "E4_GRASPS",
    "E4_SCENARIO",
    "E4_TIMING",
    "SLIP_TOLERANCE_MM",
    "STRICT_TOLERANCE",
    "TrialOutcome",
    "count_outcomes",
    "e4_trials",
    "error_histogram",
    "error_percentiles",
    "experiment_e4",
    "experiment_e4_friction",
    "make_trials",
    "placement_correct",
    "run_e4",
    "trial_overrides",
]

E4_SCENARIO = "paper-fast-nominal"
"""The scenario every E4 trial overrides (paper-nominal with every segment at "min")."""

E4_CONTROLLERS = ("composite", "pid")
"""The controllers of Table 3, in its order."""

E4_VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    GRASP_UNREGULATED: ("composite", {"controllers.composite.internal_force": False}),
}
"""E4's labels that are not a controller's name: label -> (controller, its overrides)."""

E4_FRICTION_CONTROLLERS = ("composite", GRASP_UNREGULATED, "pid")
"""E4 with the friction grasp: the composite with and without the internal-force layer, PID
(with the layer, its default with a friction grasp)."""

STRICT_TOLERANCE = SuccessSection(position_tol_m=0.001, orientation_tol_deg=0.2)
"""A strict success tolerance: 1 mm and 0.2 deg (the paper's sense is 5 mm and 1 deg)."""

E4_GRASPS = ("weld", "friction")
"""The grasps E4 runs with (``task.grasp.mode``): the weld (Table 3) and the friction grasp."""

SLIP_TOLERANCE_MM = 1.0
"""The most slip of the box over the pads a correct placement may have with the friction
grasp [mm] (``slip_max_mm``; a drop is never correct)."""


@dataclass(frozen=True)
class TrialOutcome:
    """One randomised handling trial with one controller.

    Attributes:
        trial: trial index; controller: its name, or its label of :data:`E4_VARIANTS`.
        placed: ran to the end without a safety stop.
        correct: placed, final box error within the scenario's ``[success]`` tolerances.
        position_error_m: final box position error [m] (NaN: the run failed).
        orientation_error_deg: final box orientation error [deg] (NaN: the run failed).
        stop_reason: the safety stop ("acceleration", "torque_saturation", "grip_force",
            with the friction grasp also "dropped" and "friction_cone") or an error type
            (e.g. "SimulationDiverged"), or "".
        params: the trial's parameters (box mass, offset, place pose, vibration).
        grasp: "weld" or "friction".
        slip_mm: friction grasp: the run's ``slip_max_mm`` [mm] (NaN: weld, or failed).
        dropped: friction grasp: the run's ``box_dropped``.
    """

    trial: int
    controller: str
    placed: bool
    correct: bool
    position_error_m: float
    orientation_error_deg: float
    stop_reason: str
    params: dict[str, Any]
    grasp: str = "weld"
    slip_mm: float = math.nan  # one NaN object: equal outcomes compare equal
    dropped: bool = False

    def within(self, tolerance: SuccessSection) -> bool:
        """A correct placement at ``tolerance`` (:func:`placement_correct`)."""
        return placement_correct(
            self.placed,
            self.position_error_m,
            self.orientation_error_deg,
            tolerance,
            self.grasp,
            self.slip_mm,
            self.dropped,
        )

    @property
    def correct_strict(self) -> bool:
        """Correct, and within :data:`STRICT_TOLERANCE` too."""
        return self.correct and self.within(STRICT_TOLERANCE)


def placement_correct(  # noqa: PLR0913 - the placement's measured figures
    placed: bool,
    position_error_m: float,
    orientation_error_deg: float,
    tolerance: SuccessSection,
    grasp: str = "weld",
    slip_mm: float = math.nan,
    dropped: bool = False,
) -> bool:
    """Whether a trial is a correct placement.

    Placed, the final box error within ``tolerance`` (a NaN error is not); with the friction
    grasp also held: not dropped and ``slip_mm <= SLIP_TOLERANCE_MM`` (a NaN slip is not).
    """
    ok = bool(
        placed
        and position_error_m <= tolerance.position_tol_m
        and orientation_error_deg <= tolerance.orientation_tol_deg
    )
    if grasp == "friction":
        ok = ok and not dropped and bool(slip_mm <= SLIP_TOLERANCE_MM)
    return ok


def _by_controller(outcomes: Sequence[TrialOutcome]) -> dict[str, list[TrialOutcome]]:
    """The outcomes of each controller, controllers in the order they first appear."""
    out: dict[str, list[TrialOutcome]] = {}
    for o in outcomes:
        out.setdefault(o.controller, []).append(o)
    return out


def count_outcomes(outcomes: Sequence[TrialOutcome]) -> pd.DataFrame:
    """The counts and rates of each controller's trials.

    Of ``n`` trials, ``placed`` ran to the end, ``correct`` were placed within the scenario's
    tolerance, ``correct_strict`` within :data:`STRICT_TOLERANCE` as well. Rates [%]:
    completion = placed / n; success = correct / n; success_strict = correct_strict / n;
    precision = correct / placed (the paper's "accuracy rate"); recall = correct / n;
    F1 = 2 precision recall / (precision + recall). A rate with a zero denominator is 0.

    Returns:
        One row per controller: n, placed, correct, correct_strict, completion_pct,
        success_pct, success_strict_pct, precision_pct, recall_pct, f1_pct.
    """
    rows = []
    for controller, mine in _by_controller(outcomes).items():
        n = len(mine)
        placed = sum(o.placed for o in mine)
        correct = sum(o.correct for o in mine)
        strict = sum(o.correct_strict for o in mine)
        precision = correct / placed if placed else 0.0
        recall = correct / n
        f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
        rows.append(
            {
                "controller": controller,
                "n": n,
                "placed": placed,
                "correct": correct,
                "correct_strict": strict,
                "completion_pct": 100 * placed / n,
                "success_pct": 100 * correct / n,
                "success_strict_pct": 100 * strict / n,
                "precision_pct": 100 * precision,
                "recall_pct": 100 * recall,
                "f1_pct": 100 * f1,
            }
        )
    return pd.DataFrame(rows)


def _placed_errors(mine: Sequence[TrialOutcome]) -> tuple[np.ndarray, np.ndarray]:
    """The final position [m] and orientation [deg] errors of the placed trials (finite)."""
    dp = np.array([o.position_error_m for o in mine if o.placed], dtype=float)
    dr = np.array([o.orientation_error_deg for o in mine if o.placed], dtype=float)
    return dp[np.isfinite(dp)], dr[np.isfinite(dr)]


def _p50_p95_max(values: np.ndarray) -> tuple[float, float, float]:
    if not len(values):
        return (float("nan"),) * 3
    p50, p95 = np.percentile(values, [50.0, 95.0])
    return float(p50), float(p95), float(values.max())


def error_percentiles(outcomes: Sequence[TrialOutcome]) -> pd.DataFrame:
    """The final box error of each controller's placed trials: p50, p95 and max.

    Trials not placed (a safety stop, where the box is not at its place pose, or a failed
    run, whose errors are NaN) are left out; percentiles as ``numpy.percentile`` (linear), NaN
    when no trial was placed.

    Returns:
        One row per controller: n_placed, position_error_{p50,p95,max}_mm [mm],
        orientation_error_{p50,p95,max}_deg [deg].
    """
    rows = []
    for controller, mine in _by_controller(outcomes).items():
        dp_m, dr_deg = _placed_errors(mine)
        row: dict[str, Any] = {"controller": controller, "n_placed": int(len(dp_m))}
        for stat, value in zip(("p50", "p95", "max"), _p50_p95_max(1e3 * dp_m)):
            row[f"position_error_{stat}_mm"] = value
        for stat, value in zip(("p50", "p95", "max"), _p50_p95_max(dr_deg)):
            row[f"orientation_error_{stat}_deg"] = value
        rows.append(row)
    return pd.DataFrame(rows)


def error_histogram(
    outcomes: Sequence[TrialOutcome], tolerance: SuccessSection, strict: SuccessSection
) -> Figure:
    """Histograms of the placed trials' final box errors per controller, on log-x bins.

    Args:
        outcomes: the trials.
        tolerance: the scenario's success tolerance (a dashed line).
        strict: the strict tolerance (a dotted line).
    """
    fig = Figure(figsize=(11, 4.2))
    axes = fig.subplots(1, 2)
    groups = _by_controller(outcomes)
    errors = {c: _placed_errors(mine) for c, mine in groups.items()}
    shown = (
        (0, 1e3, "mm", "position", tolerance.position_tol_m * 1e3, strict.position_tol_m * 1e3),
        (1, 1.0, "deg", "orientation", tolerance.orientation_tol_deg, strict.orientation_tol_deg),
    )
    for ax, (k, scale, unit, what, tol, tol_strict) in zip(axes, shown):
        values = {c: scale * e[k] for c, e in errors.items()}
        pooled = np.concatenate([*values.values(), [tol, tol_strict]])
        positive = pooled[pooled > 0]
        bins = np.geomspace(positive.min() / 2, positive.max() * 2, 31)
        for controller, v in values.items():  # an error of 0 goes into the lowest bin
            ax.hist(
                np.clip(v, bins[0], None),
                bins=bins,
                histtype="step",
                lw=1.5,
                label=f"{controller} ({len(v)} placed)",
            )
        ax.set_ylim(0.0, None if any(len(v) for v in values.values()) else 1.0)
        if not any(len(v) for v in values.values()):
            ax.text(0.5, 0.5, "no trial was placed", transform=ax.transAxes, ha="center")
        ax.axvline(tol, color="tab:red", ls="--", lw=1.0, label=f"success: {tol:g} {unit}")
        ax.axvline(
            tol_strict, color="tab:orange", ls=":", lw=1.2, label=f"strict: {tol_strict:g} {unit}"
        )
        ax.set_xscale("log")
        ax.set_xlim(bins[0], bins[-1])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(f"final box {what} error [{unit}] (log scale)")
        ax.set_ylabel("placed trials")
        ax.set_title(f"final box {what} error [{unit}]", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    n = ", ".join(f"{c} {len(mine)}" for c, mine in groups.items())
    fig.suptitle(f"E4: final box error of the placed trials (trials: {n})")
    fig.tight_layout()
    return fig


def make_trials(n: int, seed: int = 0) -> list[dict[str, Any]]:
    """The randomised trial parameters, from a seeded generator (E4, docs/results.md).

    Box mass uniform in [2, 18] kg; centre-of-mass offset uniform in a ball of 0.1 m; the place
    pose uniform over a sector in front of the robot (distance 0.75-0.95 m from the torso
    axis, bearing 20-60 deg to the left, height 0.83-0.95 m, box turned to face the torso);
    vibration (0.5 m/s^2, 5 Hz, vertical) on in every other trial. The box starts on a table
    (its top at 0.675 m): the place height keeps the box's bottom 3 cm or more above the
    table top wherever the place pose is, and :data:`E4_TABLE_TOP_M` keeps every drawn centre
    of mass over the table, so no trial conflicts with the world it runs in.
    """
    if n < 1:
        raise ConfigError(f"trials must be >= 1, got {n}")
    rng = np.random.default_rng([int(seed), 4])
    trials = []
    for k in range(n):
        direction = rng.normal(size=3)
        offset = direction / np.linalg.norm(direction) * 0.1 * rng.uniform() ** (1 / 3)
        radius, bearing = rng.uniform(0.75, 0.95), np.deg2rad(rng.uniform(20.0, 60.0))
        trials.append(
            {
                "trial": k,
                "box_mass_kg": float(rng.uniform(2.0, 18.0)),
                "box_com_offset_m": [float(x) for x in offset],
                "place_xyz_yaw": [
                    float(radius * np.cos(bearing)),
                    float(radius * np.sin(bearing)),
                    float(rng.uniform(0.83, 0.95)),
                    float(bearing),
                ],
                "vibration": k % 2 == 1,
            }
        )
    return trials


#: The E4 task: pick, lift, carry to the trial's place pose (from above), lower, place; every
#: segment at the shortest duration the planner allows (the references bind), short rests.
E4_TIMING = {"task.segment_duration_s": "min", "task.dwell_s": [0.5, 0.75, 0.75, 1.0]}


E4_TABLE_TOP_M = (0.27, 0.36)
"""The table top under the E4 box [m], 0.9 of its 0.3 x 0.4 m footprint: wide enough that a
centre of mass anywhere in the 0.1 m ball of :func:`make_trials` rests over it."""


def trial_overrides(params: dict[str, Any]) -> dict[str, Any]:
    """The scenario overrides of one E4 trial (on top of :data:`E4_SCENARIO`)."""
    x, y, z, yaw = params["place_xyz_yaw"]
    overrides: dict[str, Any] = {
        "task.box_mass_kg": params["box_mass_kg"],
        "task.box_com_offset_m": params["box_com_offset_m"],
        "task.table_top_m": list(E4_TABLE_TOP_M),
        "task.waypoints": [
            [0.85, 0.0, 0.80, 0.0, 0.0, 0.0],
            [0.85, 0.0, 1.05, 0.0, 0.0, 0.0],
            [x, y, z + 0.2, 0.0, 0.0, yaw],
            [x, y, z, 0.0, 0.0, yaw],
        ],
        **E4_TIMING,
    }
    if params["vibration"]:
        overrides["disturbance.vibration.amplitude_mps2"] = 0.5
        overrides["disturbance.vibration.frequency_hz"] = 5.0
    return overrides


def _check_grasp(grasp: str) -> None:
    if grasp not in E4_GRASPS:
        raise ConfigError(f"unknown E4 grasp {grasp!r}; valid: {', '.join(E4_GRASPS)}")


def e4_trials(
    params: Sequence[dict[str, Any]],
    seed: int = 0,
    controllers: Sequence[str] = E4_CONTROLLERS,
    base: Scenario | None = None,
    grasp: str = "weld",
) -> list[tuple[Trial, dict[str, Any], str]]:
    """The engine trials of E4: for each trial's parameters, one per controller.

    Trial ``k`` runs with seed ``seed + k`` and stops at the first safety-stop condition.
    ``grasp="friction"`` adds ``task.grasp.mode = "friction"`` (the weld trials' ids are
    what they were). A controller is a registered name or a label of :data:`E4_VARIANTS`
    (a controller with overrides of its own; friction grasp only).

    Returns:
        (trial, its parameters, its label) triples, trial by trial, controllers in the given
        order.

    Raises:
        ConfigError: a trial's overrides give an invalid scenario, or a variant label with
            the weld.
    """
    _check_grasp(grasp)
    for label in controllers:
        if label in E4_VARIANTS and grasp != "friction":
            raise ConfigError(
                f"E4 controller {label!r} is a friction-grasp variant; with grasp = "
                f"{grasp!r} use one of {', '.join(E4_CONTROLLERS)}"
            )
    base = base or load_scenario(E4_SCENARIO)
    out = []
    for p in params:
        overrides = trial_overrides(p)
        if grasp == "friction":
            overrides["task.grasp.mode"] = "friction"
        scn = base.with_overrides(overrides)
        run_seed = int(seed) + int(p["trial"])
        for label in controllers:
            controller, extra = E4_VARIANTS.get(label, (label, {}))
            mine, my_scn = overrides, scn
            if extra:
                mine = {**overrides, **extra}
                my_scn = base.with_overrides(mine)
            trial = Trial.for_scenario(
                controller, run_seed, my_scn, mine, E4_SCENARIO, stop_on_safety=True
            )
            out.append((trial, p, label))
    return out


def _outcome(  # noqa: PLR0913 - the trial and how to read it
    store: TrialStore,
    trial: Trial,
    params: dict[str, Any],
    label: str,
    tol: SuccessSection,
    grasp: str,
) -> TrialOutcome:
    """The outcome of a finished E4 trial (``label``: its controller's), from its record."""
    rec = store.record(trial.trial_id)
    if rec is None:
        raise ConfigError(f"E4 trial {trial.trial_id} did not finish")
    k = int(params["trial"])
    nan = math.nan  # the one NaN object (float() of it is itself): outcomes compare equal
    if rec.status == "error":  # a build or run failure (e.g. an unreachable place pose)
        return TrialOutcome(k, label, False, False, nan, nan, str(rec.error_type), params, grasp)
    metrics = store.metrics(trial.trial_id)
    placed = rec.safety_stop is None and bool(rec.completed)
    # the final box error against the place pose is a metric of the run
    dp = float(metrics["object_position_error_final_m"])
    dr_deg = float(metrics["object_orientation_error_final_deg"])
    slip = float(metrics.get("slip_max_mm", nan))
    dropped = bool(metrics.get("box_dropped", 0.0))
    correct = placement_correct(placed, dp, dr_deg, tol, grasp, slip, dropped)
    return TrialOutcome(
        k, label, placed, correct, dp, dr_deg, rec.safety_stop or "", params, grasp, slip, dropped
    )


def run_e4(
    store: TrialStore,
    n_trials: int,
    seed: int = 0,
    backend: Backend | None = None,
    progress: Callable[[int, int], None] | None = None,
    controllers: Sequence[str] = E4_CONTROLLERS,
    grasp: str = "weld",
) -> tuple[list[TrialOutcome], TrialRun]:
    """Run the unfinished E4 trials into ``store`` (hold its lock) and read every outcome.

    Only the metrics of each run are stored (no time series). A failure of the library
    (``UnreachablePose``, ``SimulationDiverged``, ...) is that trial's outcome, not placed;
    any other exception ends the run. ``correct`` is judged at the scenario's ``[success]``
    tolerance.

    Args:
        store: the trial store (its lock held: :func:`~dualarm.trials.engine.open_store`).
        n_trials: trials drawn by :func:`make_trials`, each run by every controller.
        seed: seeds the trial generator; trial ``k`` runs with seed ``seed + k``.
        backend: where the trials run (default: a local pool).
        progress: called as ``progress(done, total)``.
        controllers: the controllers (default: :data:`E4_CONTROLLERS`), or labels of
            :data:`E4_VARIANTS` with the friction grasp (:data:`E4_FRICTION_CONTROLLERS`).
        grasp: "weld" or "friction" (:data:`E4_GRASPS`; with friction a correct placement
            also needs the box held, :func:`placement_correct`).

    Returns:
        The outcomes, trial by trial and controllers in order, and what the engine ran.
    """
    base = load_scenario(E4_SCENARIO)
    triples = e4_trials(make_trials(n_trials, seed), seed, controllers, base=base, grasp=grasp)
    options = TrialOptions(timeseries=False, errors=(DualArmError,))
    ran = run_trials(
        store, [t for t, _, _ in triples], {E4_SCENARIO: base}, backend, options, progress
    )
    outcomes = [
        _outcome(store, trial, params, label, base.success, grasp)
        for trial, params, label in triples
    ]
    return outcomes, ran


def _rates_table(counts: pd.DataFrame, tol: SuccessSection) -> pd.DataFrame:
    """One row per rate: its definition and each controller's value [%]."""
    paper = f"{1e3 * tol.position_tol_m:g} mm, {tol.orientation_tol_deg:g} deg"
    strict = (
        f"{1e3 * STRICT_TOLERANCE.position_tol_m:g} mm, "
        f"{STRICT_TOLERANCE.orientation_tol_deg:g} deg"
    )
    measures = (
        ("completion", "placed / N (ran to the end, no safety stop)", "completion_pct"),
        (f"success ({paper})", f"correct / N, final box error within {paper}", "success_pct"),
        (
            f"success ({strict})",
            f"correct / N, final box error within {strict}",
            "success_strict_pct",
        ),
        ("precision (paper's accuracy rate)", f"correct / placed, at {paper}", "precision_pct"),
        ("recall (paper)", f"correct / N, at {paper}: the success rate", "recall_pct"),
        ("F1 (paper)", "2 precision recall / (precision + recall)", "f1_pct"),
    )
    rows = []
    for measure, definition, column in measures:
        row: dict[str, Any] = {"measure": measure, "definition": definition}
        for controller in counts.index:
            row[f"{controller}_pct"] = float(counts.loc[controller, column])
        rows.append(row)
    return pd.DataFrame(rows)


def experiment_e4(
    outcomes: Sequence[TrialOutcome], tolerance: SuccessSection | None = None
) -> ExperimentOutput:
    """E4 (Table 3): completion and success rates, the paper's measures, the error spread.

    Args:
        outcomes: the trials (:func:`run_e4`).
        tolerance: the tolerance ``correct`` was judged at, for the labels and the figure
            (default: the ``[success]`` table of :data:`E4_SCENARIO`).
    """
    tol = tolerance if tolerance is not None else load_scenario(E4_SCENARIO).success
    out = ExperimentOutput("E4: randomised handling trials (Table 3)")
    counts = count_outcomes(outcomes).set_index("controller")
    rows = []
    for measure, column, k in (
        ("precision = correct / placed (accuracy rate)", "precision_pct", 0),
        ("recall = correct / N", "recall_pct", 1),
        ("F1 = 2PR / (P + R)", "f1_pct", 2),
    ):
        row: dict[str, Any] = {"measure": measure}
        for controller in ("composite", "pid"):
            row[f"paper_{controller}_pct"] = PAPER["table3"][controller][k]
            row[f"ours_{controller}_pct"] = (
                float(counts.loc[controller, column]) if controller in counts.index else None
            )
        rows.append(row)
    out.tables["table3_handling_accuracy"] = pd.DataFrame(rows)
    out.tables["E4 rates"] = _rates_table(counts, tol)
    tallies = ["n", "placed", "correct", "correct_strict"]
    out.tables["E4 trial counts"] = counts[tallies].reset_index()
    errors = error_percentiles(outcomes).set_index("controller")
    out.tables["E4 final box error (placed trials)"] = errors.reset_index()
    out.figures["e4_final_errors"] = error_histogram(outcomes, tol, STRICT_TOLERANCE)
    out.summary = {
        c: {
            **{k: int(v) if k in tallies else float(v) for k, v in counts.loc[c].items()},
            "n_placed": int(errors.loc[c, "n_placed"]),
            **{k: float(v) for k, v in errors.loc[c].drop("n_placed").items()},
        }
        for c in counts.index
    }
    out.summary["tolerances"] = {
        "success": tol.model_dump(),
        "success_strict": STRICT_TOLERANCE.model_dump(),
    }
    out.notes += [
        'Every trial\'s segments run at the shortest duration the planner allows ("min"), '
        "so each segment's reference reaches accel_scale a_max on its limiting joint.",
        "Completion = placed / N: the share of trials that ran to the end without a safety "
        "stop or a failed run.",
        f"Success = correct / N: the share of trials placed with the final box error within "
        f"{1e3 * tol.position_tol_m:g} mm and {tol.orientation_tol_deg:g} deg (the paper's "
        f"sense), or within {1e3 * STRICT_TOLERANCE.position_tol_m:g} mm and "
        f"{STRICT_TOLERANCE.orientation_tol_deg:g} deg (strict).",
        'Precision (the paper\'s "accuracy rate") = correct / placed: success among the '
        "trials that completed.",
        "Recall = correct / N is the success rate under the paper's name; F1 = 2 precision "
        "recall / (precision + recall).",
        "The final box error percentiles and histogram are over the placed trials only (a "
        "stopped or failed run has no final placement).",
    ]
    out.notes += _stop_notes(outcomes)
    return out


def _stop_notes(outcomes: Sequence[TrialOutcome]) -> list[str]:
    """The note counting the trials' safety stops and failures by reason (none: no note)."""
    stops = pd.Series([o.stop_reason for o in outcomes if o.stop_reason], dtype=object)
    if not len(stops):
        return []
    listed = ", ".join(f"{reason} x{count}" for reason, count in stops.value_counts().items())
    return ["Safety stops and failures: " + listed]


def _slip_table(outcomes: Sequence[TrialOutcome]) -> pd.DataFrame:
    """Per controller: trials that ran, their slip (p50, p95, max) [mm], drops, over 1 mm."""
    rows = []
    for controller, mine in _by_controller(outcomes).items():
        slip = np.array([o.slip_mm for o in mine], dtype=float)
        ran = slip[np.isfinite(slip)]
        p50, p95, top = _p50_p95_max(ran)
        rows.append(
            {
                "controller": controller,
                "n": len(mine),
                "n_ran": int(len(ran)),
                "slip_p50_mm": p50,
                "slip_p95_mm": p95,
                "slip_max_mm": top,
                "dropped": sum(o.dropped for o in mine),
                "placed_but_slipped": sum(
                    o.placed and not o.dropped and not o.slip_mm <= SLIP_TOLERANCE_MM for o in mine
                ),
            }
        )
    return pd.DataFrame(rows)


def experiment_e4_friction(
    outcomes: Sequence[TrialOutcome], tolerance: SuccessSection | None = None
) -> ExperimentOutput:
    """E4 with the friction grasp: the rates, counts and errors of Table 3, and the slip.

    Args:
        outcomes: the friction-grasp trials (``run_e4(..., grasp="friction")``).
        tolerance: the tolerance ``correct`` was judged at (default: the ``[success]`` table
            of :data:`E4_SCENARIO`).
    """
    tol = tolerance if tolerance is not None else load_scenario(E4_SCENARIO).success
    out = ExperimentOutput("E4 friction: randomised handling trials, friction grasp")
    counts = count_outcomes(outcomes).set_index("controller")
    out.tables["E4 friction rates"] = _rates_table(counts, tol)
    tallies = ["n", "placed", "correct", "correct_strict"]
    out.tables["E4 friction trial counts"] = counts[tallies].reset_index()
    out.tables["E4 friction final box error (placed trials)"] = error_percentiles(outcomes)
    slip = _slip_table(outcomes)
    out.tables["E4 friction slip"] = slip
    out.summary = {
        c: {
            **{k: int(v) if k in tallies else float(v) for k, v in counts.loc[c].items()},
            **{k: float(v) for k, v in row.items() if k not in ("controller", "n")},
        }
        for c in counts.index
        for row in [slip.set_index("controller").loc[c].to_dict()]
    }
    out.summary["slip_tolerance_mm"] = SLIP_TOLERANCE_MM
    out.notes += [
        "The E4 trials (the same boxes, place poses and seeds) with the friction grasp: "
        "task.grasp.mode = friction, the auto set-point from the friction cone, each "
        "controller with the internal-force layer (its default with a friction grasp), and "
        f"'{GRASP_UNREGULATED}': the composite without it.",
        f"A correct placement also needs the box held: no drop and a slip over the pads of at "
        f"most {SLIP_TOLERANCE_MM:g} mm (slip_max_mm); a trial placed within the error "
        "tolerance with more slip is placed but not correct.",
        "A trial whose auto set-point is above the grip limit (a heavy or far off-centre box) "
        "cannot be built: it is recorded as failed (ConfigError), not placed.",
    ]
    out.notes += _stop_notes(outcomes)
    return out


def outcome_rows(outcomes: Sequence[TrialOutcome], experiment: str) -> list[dict[str, Any]]:
    """One ``results.parquet`` row per trial outcome.

    ``correct`` is at the scenario's ``[success]`` tolerance, ``correct_strict`` at
    :data:`STRICT_TOLERANCE` too (with the friction grasp both also need the box held).
    """
    return [
        {
            "experiment": experiment,
            "variant": o.controller,
            "scenario": E4_SCENARIO,
            "controller": o.controller,
            "seed": -1,
            "trial": o.trial,
            "placed": o.placed,
            "correct": o.correct,
            "correct_strict": o.correct_strict,
            "object_position_error_final_m": o.position_error_m,
            "object_orientation_error_final_deg": o.orientation_error_deg,
            "stop_reason": o.stop_reason,
            "box_mass_kg": o.params["box_mass_kg"],
            "vibration": o.params["vibration"],
            "slip_max_mm": o.slip_mm,
            "box_dropped": float(o.dropped),
        }
        for o in outcomes
    ]


class E4(Experiment):
    """E4 (Table 3): the randomised handling trials with the weld, ours and PID."""

    name = "E4"
    stage = "E4 trials"
    targets = E4_TARGETS

    def run(self, ctx: Context) -> tuple[list[TrialOutcome], TrialRun]:
        """``settings.trials`` trials per controller."""
        s = ctx.settings
        return run_e4(ctx.store, s.trials, s.seed, ctx.backend, ctx.progress)

    def outputs(self, results: list[TrialOutcome], settings: Settings) -> list[ExperimentOutput]:
        """Table 3, the error distributions."""
        return [experiment_e4(results)]

    def measured(
        self, results: list[TrialOutcome], outputs: list[ExperimentOutput]
    ) -> dict[str, Any]:
        """Its summary, ``{"E4": {controller: rates}}``."""
        return {"E4": dict(outputs[0].summary)}

    def rows(self, results: list[TrialOutcome], settings: Settings) -> list[dict[str, Any]]:
        """One row per trial."""
        return outcome_rows(results, "E4")

    def config(self, settings: Settings) -> dict[str, Any]:
        """The number of trials and their timing."""
        return {"trials": settings.trials, "e4_timing": E4_TIMING}


class E4Friction(Experiment):
    """E4 with the friction grasp: ours with and without regulation, and PID (full run)."""

    name = "E4 friction"
    stage = "E4 friction trials"

    def included(self, settings: Settings) -> bool:
        """Not in the quick run (its time budget has no room for it)."""
        return not settings.quick

    def run(self, ctx: Context) -> tuple[list[TrialOutcome], TrialRun]:
        """The same trials as E4's, with the friction grasp."""
        s = ctx.settings
        return run_e4(
            ctx.store,
            s.trials,
            s.seed,
            ctx.backend,
            ctx.progress,
            E4_FRICTION_CONTROLLERS,
            grasp="friction",
        )

    def outputs(self, results: list[TrialOutcome], settings: Settings) -> list[ExperimentOutput]:
        """Its rates, slips and drops."""
        return [experiment_e4_friction(results)]

    def rows(self, results: list[TrialOutcome], settings: Settings) -> list[dict[str, Any]]:
        """One row per trial, experiment "E4 friction"."""
        return outcome_rows(results, "E4 friction")
