"""E5: the stress suite. The binding reference under disturbances, every controller variant.

The paper claims its composite method keeps every joint's executed acceleration within a_max
under disturbance, while PID exceeds it. E5 runs the binding reference (:data:`E5_SCENARIO`,
``paper-fast-nominal``: every segment at the shortest duration the planner allows, so the
limiting joint's reference reaches 0.8 a_max) crossed with each cell of :func:`e5_cells`:

- base vibration of 0.5, 1 and 2 m/s^2 at 2, 5 and 10 Hz, vertical (9 cells);
- a payload step: the box gains 50 % of its mass (and inertia) in the middle of the carry
  segment (between the handling task's waypoints 2 and 3, :func:`carry_midpoint_s`);
- a base shock: a vertical half-sine of 5 m/s^2 over 50 ms starting at the same instant;
- encoder noise x10 (1e-4 rad); 2 ms of sensing delay (2 control periods at 1 kHz);
- and, as the reference point, the binding reference alone (:data:`BASELINE`).

Each (variant, cell) is one engine trial (:mod:`dualarm.trials.engine`), metrics only,
run to its end: the runs do not stop at a safety-stop condition, so the metrics cover the
whole run, and a run is *completed* when it met no safety-stop condition and did not fail
(what a run with ``stop_on_safety`` would have called completed). A failure of the library
(``SimulationDiverged``, ...) is the cell's outcome, recorded, not a crash.

With ``grasp="friction"`` (the full reproduction, :data:`E5_FRICTION_VARIANTS`) every cell
also has ``task.grasp.mode = "friction"`` (the auto set-point, the internal-force layer on,
but for the composite's variant without it): the table then also gives each cell's slip and
drop. A cell whose auto set-point is above the grip limit (the payload step and the shock size
it for their peaks) cannot be built: it is recorded as failed (``ConfigError``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from dualarm._format import num
from dualarm.config.gains import tuned_variant_params
from dualarm.errors import ConfigError, DualArmError
from dualarm.experiments.ablation import (
    ABLATION,
    FIXED_VARIANT,
    PAPER_VARIANT,
    RIGID_VARIANT,
    Variant,
)
from dualarm.experiments.base import Context, Experiment, Settings
from dualarm.experiments.labels import COMPUTED_TORQUE, PID, SLOTINE_LI, SMC_ALONE
from dualarm.experiments.paper import GRASP_UNREGULATED, ExperimentOutput
from dualarm.planning.task_path import BoxPathTrajectory
from dualarm.scenario import Scenario, load_scenario
from dualarm.tasks.registry import build_task
from dualarm.trials.engine import Backend, Trial, TrialOptions, TrialRun, run_trials
from dualarm.trials.store import TrialStore

__all__ = [
    "E5",
    "E5Friction",
    "BASELINE",
    "CARRY_SEGMENT",
    "E5_FRICTION_VARIANTS",
    "E5_METRICS",
    "E5_SCENARIO",
    "E5_QUICK_VARIANTS",
    "E5_VARIANTS",
    "StressOutcome",
    "carry_midpoint_s",
    "e5_cells",
    "e5_trials",
    "experiment_e5",
    "run_e5",
    "stress_figure",
]

E5_SCENARIO = "paper-fast-nominal"
"""The binding reference every E5 cell overrides."""

E5_VARIANTS: dict[str, Variant] = {
    label: ABLATION[label]
    for label in (
        RIGID_VARIANT,
        PAPER_VARIANT,
        FIXED_VARIANT,
        PID,
        COMPUTED_TORQUE,
        SMC_ALONE,
        SLOTINE_LI,
    )
}
"""The controller variants of E5, label -> :class:`~dualarm.experiments.ablation.Variant`: the
three composites and the four baselines of the ablation, with the same labels."""

E5_QUICK_VARIANTS: dict[str, Variant] = {k: v for k, v in E5_VARIANTS.items() if k != FIXED_VARIANT}
"""The variants of the quick grid: all but the fixed fuzzy model (a fuzzy run costs ~10x)."""

E5_FRICTION_VARIANTS: dict[str, Variant] = {
    RIGID_VARIANT: E5_VARIANTS[RIGID_VARIANT],
    GRASP_UNREGULATED: E5_VARIANTS[RIGID_VARIANT]._replace(
        params={**E5_VARIANTS[RIGID_VARIANT].params, "internal_force": False}
    ),
    PID: E5_VARIANTS[PID],
}
"""The variants of the friction-grasp grid (full run only): ours with and without the
internal-force layer, and PID with it (its default with a friction grasp); a friction run
costs 3-5 weld runs."""

GRASPS = ("weld", "friction")

E5_METRICS = (
    "accel_limit_violations",
    "accel_peak_ratio",
    "tracking_error_mean_rad",
    "tracking_error_max_rad",
)
"""The metrics of each E5 cell (every joint, executed acceleration at every physics step)."""

BASELINE = "no disturbance"
"""The cell of the binding reference alone: what each variant does without a disturbance."""

CARRY_SEGMENT = 1
"""Index of the carry segment among the handling task's moving segments (waypoints 2 -> 3)."""

VIBRATION_AMPLITUDES_MPS2 = (0.5, 1.0, 2.0)
VIBRATION_FREQUENCIES_HZ = (2.0, 5.0, 10.0)
QUICK_VIBRATION = (1.0, 5.0)
"""The one vibration cell of the quick grid: 1 m/s^2 at 5 Hz."""
PAYLOAD_MASS_FACTOR = 1.5
SHOCK_PEAK_MPS2 = 5.0
SHOCK_DURATION_S = 0.05
NOISE_RAD = 1e-4
DELAY_STEPS = 2


def carry_midpoint_s(scenario: Scenario) -> float:
    """The record time of the middle of the carry segment of a handling scenario [s].

    The carry is the moving segment between the task's waypoints 2 and 3 (lift -> carry
    across, :data:`CARRY_SEGMENT`); its middle is ``t_start + T / 2`` of that segment of the
    planned reference.

    Raises:
        ConfigError: the scenario's task has no box path with a carry segment.
        UnreachablePose, InfeasibleTrajectory: the task cannot be planned.
    """
    reference = build_task(scenario).reference
    if not isinstance(reference, BoxPathTrajectory) or len(reference.segments) <= CARRY_SEGMENT:
        raise ConfigError(
            f"scenario {scenario.name!r}: the carry segment (the motion between waypoints 2 and "
            "3) needs a handling task with at least 3 waypoints"
        )
    segment = reference.segments[CARRY_SEGMENT]
    return float(segment.t_start + 0.5 * segment.duration)


def _vibration_cell(amplitude_mps2: float, frequency_hz: float) -> tuple[str, dict[str, Any]]:
    name = f"vib {amplitude_mps2:g} m/s^2 {frequency_hz:g} Hz"
    return name, {
        "disturbance.vibration.amplitude_mps2": amplitude_mps2,
        "disturbance.vibration.frequency_hz": frequency_hz,
        "disturbance.vibration.direction": [0.0, 0.0, 1.0],
    }


def e5_cells(at_s: float, quick: bool = False) -> dict[str, dict[str, Any]]:
    """The E5 grid: cell name -> scenario overrides on :data:`E5_SCENARIO`.

    Args:
        at_s: the record time of the payload step and of the shock's start [s] (E5 uses
            :func:`carry_midpoint_s`).
        quick: the reduced grid: the one vibration cell :data:`QUICK_VIBRATION` instead of 9.

    Returns:
        :data:`BASELINE` first, then the vibration cells (amplitude by amplitude), then the
        payload step, the shock, the noise and the delay.
    """
    if not (math.isfinite(at_s) and at_s >= 0):
        raise ConfigError(f"at_s must be a record time >= 0 [s], got {at_s!r}")
    cells: dict[str, dict[str, Any]] = {BASELINE: {}}
    vibrations = (
        [QUICK_VIBRATION]
        if quick
        else [(a, f) for a in VIBRATION_AMPLITUDES_MPS2 for f in VIBRATION_FREQUENCIES_HZ]
    )
    cells.update(_vibration_cell(a, f) for a, f in vibrations)
    cells[f"payload +{100 * (PAYLOAD_MASS_FACTOR - 1):g} %"] = {
        "disturbance.payload_step.mass_factor": PAYLOAD_MASS_FACTOR,
        "disturbance.payload_step.at_s": at_s,
    }
    cells[f"shock {SHOCK_PEAK_MPS2:g} m/s^2 {1e3 * SHOCK_DURATION_S:g} ms"] = {
        "disturbance.shock.peak_mps2": SHOCK_PEAK_MPS2,
        "disturbance.shock.duration_s": SHOCK_DURATION_S,
        "disturbance.shock.at_s": at_s,
        "disturbance.shock.direction": [0.0, 0.0, 1.0],
    }
    cells["noise x10"] = {"sensing.encoder_noise_rad": NOISE_RAD}
    cells[f"delay {DELAY_STEPS} ms"] = {"sensing.delay_steps": DELAY_STEPS}
    return cells


def e5_trials(
    cells: Mapping[str, Mapping[str, Any]],
    variants: Mapping[str, Variant] = E5_VARIANTS,
    seed: int = 0,
    base: Scenario | None = None,
    grasp: str = "weld",
) -> list[tuple[tuple[str, str], Trial]]:
    """The engine trials of E5: one per variant and cell, all with the same seed.

    A variant's parameters become overrides of its ``[controllers.NAME]`` table, on top of
    the cell's overrides (as in the ablation); ``grasp="friction"`` adds
    ``task.grasp.mode = "friction"`` (the weld trials' ids are what they were).

    Returns:
        ((variant label, cell name), trial) pairs, variant by variant, cells in order.

    Raises:
        ConfigError: a cell's or a variant's overrides give an invalid scenario (the message
            names the cell and the variant).
    """
    if grasp not in GRASPS:
        raise ConfigError(f"unknown E5 grasp {grasp!r}; valid: {', '.join(GRASPS)}")
    base = base or load_scenario(E5_SCENARIO)
    out = []
    for label, (controller, params, model) in variants.items():
        tuned = tuned_variant_params("sda10", label)  # the tuning protocol's, if it ran
        own = {f"controllers.{controller}.{k}": v for k, v in sorted({**params, **tuned}.items())}
        if grasp == "friction":
            own["task.grasp.mode"] = "friction"
        for cell, overrides in cells.items():
            both = {**overrides, **own}
            try:
                scn = base.with_overrides(both)
            except ConfigError as exc:
                raise ConfigError(f"E5 cell {cell!r}, variant {label!r}: {exc}") from None
            trial = Trial.for_scenario(controller, seed, scn, both, E5_SCENARIO, model=model)
            out.append(((label, cell), trial))
    return out


@dataclass(frozen=True)
class StressOutcome:
    """One variant in one E5 cell.

    Attributes:
        variant: the variant's label; controller: its registry name; cell: the cell's name.
        completed: ran to its end with no safety-stop condition and no failure.
        violations: samples of executed |a| > a_max over every joint (``accel_limit_violations``).
        peak_ratio: max over joints and samples of executed |a| / a_max.
        error_mean_rad, error_max_rad: tracking error, mean and max over every joint [rad].
        stop_reason: the first safety-stop condition met ("acceleration", ...) or the error
            type of a failed run (e.g. "SimulationDiverged"); "" when none.
        slip_mm: friction grasp: ``slip_max_mm`` [mm] (NaN: weld or failed).
        dropped: friction grasp: ``box_dropped`` (NaN: weld or failed).
    """

    variant: str
    controller: str
    cell: str
    completed: bool
    violations: float
    peak_ratio: float
    error_mean_rad: float
    error_max_rad: float
    stop_reason: str
    slip_mm: float = math.nan
    dropped: float = math.nan


def _outcome(store: TrialStore, key: tuple[str, str], trial: Trial) -> StressOutcome:
    """The outcome of a finished E5 trial, from its record and metrics."""
    rec = store.record(trial.trial_id)
    if rec is None:
        raise ConfigError(f"E5 trial {trial.trial_id} ({key[0]!r}, {key[1]!r}) did not finish")
    label, cell = key
    if rec.status == "error":
        nan = float("nan")
        return StressOutcome(
            label, trial.controller, cell, False, nan, nan, nan, nan, str(rec.error_type)
        )
    m = store.metrics(trial.trial_id)
    stop = rec.safety_stop or ""
    return StressOutcome(
        label,
        trial.controller,
        cell,
        bool(rec.completed) and not stop,
        float(m["accel_limit_violations"]),
        float(m["accel_peak_ratio"]),
        float(m["tracking_error_mean_rad"]),
        float(m["tracking_error_max_rad"]),
        stop,
        float(m.get("slip_max_mm", math.nan)),
        float(m.get("box_dropped", math.nan)),
    )


def run_e5(  # noqa: PLR0913 - the documented keywords of the E5 run
    store: TrialStore,
    quick: bool = False,
    seed: int = 0,
    backend: Backend | None = None,
    progress: Callable[[int, int], None] | None = None,
    variants: Mapping[str, Variant] | None = None,
    cells: Mapping[str, Mapping[str, Any]] | None = None,
    grasp: str = "weld",
) -> tuple[list[StressOutcome], TrialRun]:
    """Run the unfinished E5 trials into ``store`` (hold its lock) and read every outcome.

    Args:
        store: the trial store.
        quick: the reduced grid (:func:`e5_cells`).
        seed: every run's seed (the same plant mass factors and noise in every cell).
        backend: where the trials run (default: a local pool).
        progress: ``progress(done, total)`` over the trials.
        variants: the controller variants, label -> Variant (default:
            :data:`E5_QUICK_VARIANTS` when quick, else :data:`E5_VARIANTS`).
        cells: the grid, cell name -> overrides (default: :func:`e5_cells` at the carry's
            midpoint, quick or full).
        grasp: "weld" or "friction" (:func:`e5_trials`).

    Returns:
        The outcomes, variant by variant, cells in grid order; and what the engine ran.
    """
    base = load_scenario(E5_SCENARIO)
    grid = e5_cells(carry_midpoint_s(base), quick) if cells is None else cells
    if variants is None:
        variants = E5_QUICK_VARIANTS if quick else E5_VARIANTS
    pairs = e5_trials(grid, variants, seed, base, grasp)
    unique = list({t.trial_id: t for _, t in pairs}.values())
    options = TrialOptions(timeseries=False, errors=(DualArmError,))
    ran = run_trials(store, unique, {E5_SCENARIO: base}, backend, options, progress)
    return [_outcome(store, key, trial) for key, trial in pairs], ran


_COLUMNS = {
    "variant": "controller",
    "cell": "cell",
    "violations": "accel_limit_violations",
    "peak_ratio": "accel_peak_ratio",
    "error_mean_rad": "tracking_error_mean_rad",
    "error_max_rad": "tracking_error_max_rad",
    "completed": "completed",
    "stop_reason": "stop",
}
_FRICTION_COLUMNS = {"slip_mm": "slip_max_mm", "dropped": "box_dropped"}


def _table(outcomes: Sequence[StressOutcome], grasp: str = "weld") -> pd.DataFrame:
    """The long-form table: controller (variant label), cell, the metrics, completion.

    With ``grasp="friction"`` also each cell's slip and drop.
    """
    columns = {**_COLUMNS, **(_FRICTION_COLUMNS if grasp == "friction" else {})}
    rows = [{column: getattr(o, attr) for attr, column in columns.items()} for o in outcomes]
    table = pd.DataFrame(rows, columns=list(columns.values()))
    counts = {"accel_limit_violations": "Int64"}
    if grasp == "friction":
        counts["box_dropped"] = "Int64"
    return table.astype(counts)


def stress_figure(table: pd.DataFrame, title: str) -> Figure:
    """Heat map of cells x controllers: colour peak |a| / a_max, text the violations.

    The colour is ``log2(peak |a| / a_max)`` on a diverging map centred at 0, i.e. at the
    limit (blue below, red above, the same shade for half and for twice the limit); the
    colour bar is labelled in ratios. Each cell shows the samples over a_max (with "*" when
    the run met a safety-stop condition) and, below, the peak ratio; a failed run is grey.
    """
    cells = list(dict.fromkeys(table["cell"]))
    variants = list(dict.fromkeys(table["controller"]))
    by = table.set_index(["cell", "controller"])
    peak = np.full((len(cells), len(variants)), np.nan)
    for i, cell in enumerate(cells):
        for j, variant in enumerate(variants):
            if (cell, variant) in by.index:
                peak[i, j] = by.loc[(cell, variant), "accel_peak_ratio"]
    with np.errstate(divide="ignore", invalid="ignore"):
        log_peak = np.log2(np.where(peak > 0, peak, np.nan))
    finite = log_peak[np.isfinite(log_peak)]
    span = max(1.0, float(np.abs(finite).max()) if finite.size else 1.0)
    fig = Figure(figsize=(1.6 * len(variants) + 3.4, 0.5 * len(cells) + 2.0))
    ax = fig.subplots()
    image = ax.imshow(
        np.ma.masked_invalid(log_peak),
        cmap=_cmap(),
        aspect="auto",
        norm=TwoSlopeNorm(vmin=-span, vcenter=0.0, vmax=span),
    )
    for i, cell in enumerate(cells):
        for j, variant in enumerate(variants):
            if (cell, variant) not in by.index:
                continue
            row = by.loc[(cell, variant)]
            if not np.isfinite(peak[i, j]):
                text = "failed"
            else:
                stop = "*" if row["stop"] else ""
                text = f"{int(row['accel_limit_violations'])}{stop}\n{peak[i, j]:.2f}"
            dark = np.isfinite(log_peak[i, j]) and abs(log_peak[i, j]) > 0.6 * span
            ax.text(
                j, i, text, ha="center", va="center", fontsize=8, color="white" if dark else "black"
            )
    ax.set_xticks(range(len(variants)), variants, rotation=20, ha="right", fontsize=9)
    ax.set_yticks(range(len(cells)), cells, fontsize=9)
    bar = fig.colorbar(image, ax=ax)
    ticks = [float(k) for k in range(-math.floor(span), math.floor(span) + 1)]
    bar.set_ticks(ticks, labels=[f"{2.0**k:g}" for k in ticks])
    bar.set_label("peak executed |a| / a_max (1 = the limit)")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def _cmap() -> Any:
    """The heat map's colour map: diverging blue-white-red, failed runs grey."""
    return colormaps["RdBu_r"].with_extremes(bad="0.75")


def _notes(outcomes: Sequence[StressOutcome]) -> list[str]:
    """Per variant: in how many cells it exceeds a_max, its worst, how many it completed."""
    notes = []
    for variant in dict.fromkeys(o.variant for o in outcomes):
        mine = [o for o in outcomes if o.variant == variant]
        over = sum(o.violations > 0 for o in mine)
        done = sum(o.completed for o in mine)
        text = f"{variant}: |a| > a_max in {over} of {len(mine)} cells"
        ran = [o for o in mine if math.isfinite(o.peak_ratio)]
        if ran:
            worst = max(ran, key=lambda o: o.peak_ratio)
            text += f", worst {num(worst.peak_ratio)} a_max ({worst.cell})"
        base = next((o for o in mine if o.cell == BASELINE), None)
        if base is not None and base.violations > 0:
            text += f", {int(base.violations)} samples over with no disturbance"
        text += f"; completed {done} of {len(mine)}"
        reasons = pd.Series([o.stop_reason for o in mine if o.stop_reason], dtype=object)
        if len(reasons):
            text += " (" + ", ".join(f"{r} x{k}" for r, k in reasons.value_counts().items()) + ")"
        notes.append(text + ".")
    return notes


def experiment_e5(outcomes: Sequence[StressOutcome], grasp: str = "weld") -> ExperimentOutput:
    """E5: the stress suite's table (long form), heat map, summary and notes.

    ``grasp="friction"``: the friction-grasp grid, named "E5 friction" (its table and figure
    ``e5_friction_stress``), with each cell's slip and drop in the table and the summary.
    """
    friction = grasp == "friction"
    out = ExperimentOutput(
        "E5 friction: stress suite, friction grasp" if friction else "E5: stress suite"
    )
    stem = "e5_friction_stress" if friction else "e5_stress"
    table = _table(outcomes, grasp)
    out.tables[stem] = table
    which = " with the friction grasp" if friction else ""
    out.figures[stem] = stress_figure(
        table,
        f"E5 stress suite on {E5_SCENARIO}{which}: colour = peak executed |a| / a_max "
        "over every joint;\nnumbers = samples over a_max (* a safety-stop condition was met) "
        "and the peak ratio",
    )
    out.summary = {
        variant: {
            "cells": len(mine),
            "cells_over_a_max": sum(o.violations > 0 for o in mine),
            "completed": sum(o.completed for o in mine),
            "worst_peak_ratio": max(
                (o.peak_ratio for o in mine if math.isfinite(o.peak_ratio)), default=math.nan
            ),
        }
        for variant in dict.fromkeys(o.variant for o in outcomes)
        for mine in [[o for o in outcomes if o.variant == variant]]
    }
    if friction:
        for variant, values in out.summary.items():
            mine = [o for o in outcomes if o.variant == variant]
            values["dropped"] = sum(o.dropped == 1 for o in mine)
            values["slip_over_1mm"] = sum(o.slip_mm > 1.0 for o in mine)
            values["failed"] = sum(not math.isfinite(o.peak_ratio) for o in mine)
    out.notes.extend(_notes(outcomes))
    return out


def stress_rows(
    outcomes: Sequence[StressOutcome], experiment: str, seed: int
) -> list[dict[str, Any]]:
    """One ``results.parquet`` row per variant and cell."""
    return [
        {
            "experiment": experiment,
            "variant": c.variant,
            "scenario": E5_SCENARIO,
            "controller": c.controller,
            "seed": seed,
            "trial": -1,
            "cell": c.cell,
            "completed": c.completed,
            "accel_limit_violations": c.violations,
            "accel_peak_ratio": c.peak_ratio,
            "tracking_error_mean_rad": c.error_mean_rad,
            "tracking_error_max_rad": c.error_max_rad,
            "stop_reason": c.stop_reason,
            "slip_max_mm": c.slip_mm,
            "box_dropped": c.dropped,
        }
        for c in outcomes
    ]


class E5(Experiment):
    """E5: the stress suite, every controller variant in every cell (the quick run's: fewer)."""

    name = "E5"
    stage = "E5 trials"

    def run(self, ctx: Context) -> tuple[list[StressOutcome], TrialRun]:
        """Every variant in every cell of the grid."""
        s = ctx.settings
        return run_e5(ctx.store, s.quick, s.seed, ctx.backend, ctx.progress)

    def outputs(self, results: list[StressOutcome], settings: Settings) -> list[ExperimentOutput]:
        """The heat maps and the table."""
        return [experiment_e5(results)]

    def rows(self, results: list[StressOutcome], settings: Settings) -> list[dict[str, Any]]:
        """One row per variant and cell."""
        return stress_rows(results, "E5", settings.seed)

    def config(self, settings: Settings) -> dict[str, Any]:
        """Which grid ran."""
        return {"e5_grid": "quick" if settings.quick else "full"}


class E5Friction(Experiment):
    """E5 with the friction grasp (full run)."""

    name = "E5 friction"
    stage = "E5 friction trials"

    def included(self, settings: Settings) -> bool:
        """Not in the quick run."""
        return not settings.quick

    def run(self, ctx: Context) -> tuple[list[StressOutcome], TrialRun]:
        """The full grid for :data:`E5_FRICTION_VARIANTS`."""
        s = ctx.settings
        return run_e5(
            ctx.store,
            False,
            s.seed,
            ctx.backend,
            ctx.progress,
            E5_FRICTION_VARIANTS,
            grasp="friction",
        )

    def outputs(self, results: list[StressOutcome], settings: Settings) -> list[ExperimentOutput]:
        """The friction grasp's heat maps and table."""
        return [experiment_e5(results, grasp="friction")]

    def rows(self, results: list[StressOutcome], settings: Settings) -> list[dict[str, Any]]:
        """One row per variant and cell, experiment "E5 friction"."""
        return stress_rows(results, "E5 friction", settings.seed)
