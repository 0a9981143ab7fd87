"""The ablation: every controller variant on both paper scenarios, key metrics and a chart.

The three composites differ only in the dynamics they believe in and whether it adapts:
:data:`PAPER_VARIANT` (the fuzzy model, adapted online: the paper's method as written),
:data:`RIGID_VARIANT` (Pinocchio's rigid-body model without the box) and
:data:`FIXED_VARIANT` (the fuzzy model as fitted offline). All three use the gains file's
composite table, left/right coupling included.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from dualarm.config.gains import tuned_variant_params
from dualarm.errors import ConfigError
from dualarm.experiments.base import Context, Experiment, Settings
from dualarm.experiments.labels import (
    COMPUTED_TORQUE,
    FIXED_VARIANT,
    NO_COUPLING,
    NO_GOVERNOR,
    PAPER_VARIANT,
    PID,
    SLOTINE_LI,
    SMC_ALONE,
)
from dualarm.experiments.paper import OURS, SCENARIOS, ExperimentOutput
from dualarm.experiments.scorecard import measured_values
from dualarm.scenario import Scenario, load_scenario
from dualarm.sim.result import SimResult
from dualarm.trials.engine import Trial, TrialOptions, TrialRun, run_trials

__all__ = [
    "Ablation",
    "BindingRuns",
    "binding_runs",
    "ABLATION",
    "COMPOSITE_VARIANTS",
    "FIXED_VARIANT",
    "PAPER_PARAMS",
    "PAPER_VARIANT",
    "RIGID_VARIANT",
    "Variant",
    "ablation",
    "ablation_trials",
    "variant_params",
]


class Variant(NamedTuple):
    """One ablation row: a controller, its parameters and the dynamics model it believes in.

    Attributes:
        controller: the controller's registry name.
        params: parameters on top of the scenario's ``[controllers.NAME]`` table.
        model: the controller's dynamics, the ``model`` of ``simulate``: "nominal" (Pinocchio
            on the robot, without the box) or "fuzzy" (a FuzzyDynamics fitted to it).
    """

    controller: str
    params: dict[str, Any]
    model: str = "nominal"


RIGID_VARIANT = OURS
"""The composite on Pinocchio's rigid-body model of the robot (without the box), not adapted."""
COMPOSITE_VARIANTS = (RIGID_VARIANT, PAPER_VARIANT, FIXED_VARIANT)
"""The three composites E1-E3 set side by side: the headline "ours" first (the method this
project recommends, :data:`~dualarm.experiments.paper.OURS`), then the paper's as written."""

PAPER_PARAMS: dict[str, Any] = {
    "model_adaptation": True,
    "sigma": 4e-4,
    "sync_gain": 10.0,
    # the paper's governor and compensation: none of this project's additions
    "compensator_bias": False,
    "observer_bandwidth": 0.0,
    "governor_margin": 0.0,
    "governor_reserve": 0.0,
    "prediction_weight_s": 0.0,
}
"""The paper variant's parameters on top of the gains file's composite table (which holds the
model adaptation's gains): the paper's method as written. The fuzzy model adapts online
(paper section 3 (1)); the compensation leaks (sigma) so that the persistent part of the
uncertainty moves into the adapted model instead of staying in the faster compensation; the
left/right coupling is on (10 1/s, tuned; docs/tuning.md); the governor bounds the sliding
law's acceleration as the paper says, without the observer, the constant basis and the
composite adaptation this project adds to bound the executed acceleration (the other
composites have them, as the gains file does; docs/paper-mapping.md)."""

#: Ablation variants: label -> Variant.
ABLATION: dict[str, Variant] = {
    PAPER_VARIANT: Variant("composite", PAPER_PARAMS, "fuzzy"),
    RIGID_VARIANT: Variant("composite", {}),
    FIXED_VARIANT: Variant("composite", {}, "fuzzy"),
    NO_COUPLING: Variant("composite", {**PAPER_PARAMS, "sync_gain": 0.0}, "fuzzy"),
    NO_GOVERNOR: Variant("composite", {"governor": "off"}),
    SMC_ALONE: Variant("smc", {}),
    COMPUTED_TORQUE: Variant("computed_torque", {}),
    SLOTINE_LI: Variant("slotine_li", {}),
    PID: Variant("pid", {}),
}


def ablation(results: dict[tuple[str, str], SimResult]) -> ExperimentOutput:
    """Every ablation variant on both scenarios: key metrics and a bar chart."""
    out = ExperimentOutput("Ablation")
    keys = (
        "tracking_error_mean_rad",
        "tracking_error_max_rad",
        "accel_limit_violations",
        "accel_peak_ratio",
        "lr_accel_mismatch_rms",
        "lr_sync_error_rms_rad",
        "internal_force_max_n",
        "torque_saturation_fraction",
        "chattering_index",
        "object_position_error_final_m",
    )
    rows = []
    for (label, scenario), res in results.items():
        rows.append({"variant": label, "scenario": scenario, **{k: res.metrics[k] for k in keys}})
    # a count stays a whole number in the CSV and the report (metrics are stored as floats)
    table = pd.DataFrame(rows).astype({"accel_limit_violations": "Int64"})
    out.tables["ablation"] = table
    fig = Figure(figsize=(13, 8))
    axes = fig.subplots(2, 2)
    shown = (
        ("tracking_error_max_rad", "max tracking error [rad]", True),
        ("accel_peak_ratio", "peak |a| / a_max", False),
        ("lr_accel_mismatch_rms", "left/right accel mismatch (RMS / a_max)", False),
        ("internal_force_max_n", "max internal (squeeze) force [N]", False),
    )
    labels = list(dict.fromkeys(table["variant"]))
    x = np.arange(len(labels))
    for ax, (key, ylabel, log) in zip(axes.ravel(), shown):
        for k, scenario in enumerate(SCENARIOS):
            sub = table[table["scenario"] == scenario].set_index("variant").reindex(labels)
            ax.bar(
                x + (k - 0.5) * 0.38,
                sub[key].to_numpy(),
                width=0.38,
                label=scenario.replace("paper-", ""),
            )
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


def variant_params(label: str) -> dict[str, Any]:
    """A variant's parameters: its own, and its tuned ones if the SDA10's tuned file has them.

    The tuned ones are a ``[variants."LABEL"]`` table, written by the tuning protocol.
    """
    return {**ABLATION[label].params, **tuned_variant_params("sda10", label)}


def ablation_trials(
    seed: int = 0, scenarios: Mapping[str, Scenario] | None = None
) -> list[tuple[tuple[str, str], Trial]]:
    """The engine trials of every :data:`ABLATION` variant on both :data:`SCENARIOS`.

    A variant's extra parameters become overrides of its scenario's ``[controllers.NAME]``
    table (what ``controller_params`` on top of that table would give), with its tuned
    parameters when the SDA10's tuned file holds a ``[variants."LABEL"]`` table (written by
    the tuning protocol, :mod:`dualarm.tuning.protocol`); its model is the
    trial's (and part of its id).

    Args:
        seed: every run's seed.
        scenarios: the loaded :data:`SCENARIOS` by name (default: loaded here).

    Returns:
        ((variant label, scenario name), trial) pairs, variant by variant.
    """
    scns = dict(scenarios) if scenarios is not None else {s: load_scenario(s) for s in SCENARIOS}
    out = []
    for label, (controller, _, model) in ABLATION.items():
        params = variant_params(label)
        overrides = {f"controllers.{controller}.{k}": v for k, v in sorted(params.items())}
        for name in SCENARIOS:
            scn = scns[name].with_overrides(overrides)
            trial = Trial.for_scenario(controller, seed, scn, overrides, name, model=model)
            out.append(((label, name), trial))
    return out


BindingRuns = dict[tuple[str, str], SimResult]
"""(variant label, scenario) -> the run's result: the runs of E1-E3 and the ablation."""

WALL_CLOCK = ("control_compute_us_p50", "control_compute_us_p99")
"""Metrics that are wall time, not results: left out of ``results.parquet``."""


def binding_runs(
    ctx: Context, keys: Sequence[tuple[str, str]] | None = None
) -> tuple[BindingRuns, TrialRun]:
    """The runs of :func:`ablation_trials` named by ``keys`` (all: None), with time series.

    E1-E3 and the ablation ask for theirs; a run two of them share runs once (same trial id).

    Raises:
        ConfigError: a run has no result in the store (any failure ends the reproduction).
    """
    scenarios = {name: load_scenario(name) for name in SCENARIOS}
    pairs = [
        (key, trial)
        for key, trial in ablation_trials(ctx.settings.seed, scenarios)
        if keys is None or key in keys
    ]
    trials = [t for _, t in pairs]
    ran = run_trials(
        ctx.store, trials, scenarios, ctx.backend, TrialOptions(errors=()), ctx.progress
    )
    runs = {}
    for key, trial in pairs:
        rec = ctx.store.record(trial.trial_id)
        if rec is None or rec.status != "ok":
            raise ConfigError(
                f"run {key[0]!r} on {key[1]} ({trial.trial_id}) has no result in "
                f"{str(ctx.store.root)!r}: {rec.error_type if rec else 'unfinished'}; remove its "
                "trial folder and run again"
            )
        runs[key] = SimResult.read(ctx.store.path(trial.trial_id))
    return runs, ran


class Ablation(Experiment):
    """Every variant of :data:`ABLATION` on both binding scenarios (its rows are E1-E3's too)."""

    name = "Ablation"
    stage = "ablation runs"

    def run(self, ctx: Context) -> tuple[BindingRuns, TrialRun]:
        """Every variant on both scenarios."""
        return binding_runs(ctx)

    def outputs(self, results: BindingRuns, settings: Settings) -> list[ExperimentOutput]:
        """The ablation's table and chart."""
        return [ablation(results)]

    def measured(self, results: BindingRuns, outputs: list[ExperimentOutput]) -> dict[str, Any]:
        """Every run's metrics, ``{scenario: {variant: metrics}}``."""
        return measured_values(results)

    def rows(self, results: BindingRuns, settings: Settings) -> list[dict[str, Any]]:
        """One row per run, experiment "E1-E3+ablation" (the wall-clock metrics left out)."""
        rows = []
        for (label, scenario), res in results.items():
            metrics = {k: v for k, v in res.metrics.items() if k not in WALL_CLOCK}
            rows.append(
                {
                    "experiment": "E1-E3+ablation",
                    "variant": label,
                    "scenario": scenario,
                    "controller": res.controller,
                    "seed": res.seed,
                    "trial": -1,
                    **metrics,
                }
            )
        return rows
