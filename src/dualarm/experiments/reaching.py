"""Reaching laws compared: sign, sat, tanh and super-twisting, under sliding mode and the composite.

The paper names chattering as future work ("a new reaching law design method"). This
experiment runs plain sliding mode (``smc``) and the composite (the rigid-body model, the
shipped gains) with each of :data:`REACHING_LAWS` on both binding scenarios
(:data:`~dualarm.experiments.paper.SCENARIOS`) and seeds, each law with its own switching
gains (:data:`REACHING_GAINS`, chosen on an equal grid per law: docs/tuning.md), and tabulates
the chattering index, the tracking error and the executed acceleration-limit violations.

It runs in the full ``dualarm reproduce`` only (not ``--quick``), through the trial engine,
metrics only.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from dualarm.errors import DualArmError
from dualarm.experiments.base import Context, Experiment, Settings
from dualarm.experiments.paper import SCENARIOS, ExperimentOutput
from dualarm.scenario import Scenario, load_scenario
from dualarm.trials.engine import Backend, Trial, TrialOptions, TrialRun, run_trials
from dualarm.trials.store import TrialStore

__all__ = [
    "ReachingLaws",
    "REACHING_CONTROLLERS",
    "REACHING_GAINS",
    "REACHING_LAWS",
    "REACHING_METRICS",
    "reaching_comparison",
    "reaching_trials",
    "run_reaching",
]

REACHING_LAWS = ("sign", "sat", "tanh", "super_twisting")
"""The reaching laws compared (the ``switching`` parameter)."""

REACHING_CONTROLLERS = ("smc", "composite")
"""The controllers each law runs in: plain sliding mode and the composite."""

REACHING_GAINS: dict[str, dict[str, dict[str, Any]]] = {
    "smc": {
        "sign": {"switching": "sign", "k": 0.7},
        "sat": {"switching": "sat", "k": 8.0, "boundary_layer": 0.4},
        "tanh": {"switching": "tanh", "k": 8.0, "boundary_layer": 0.4},
        "super_twisting": {"switching": "super_twisting", "st_k1": 4.4721, "st_k2": 20.0},
    },
    "composite": {
        "sign": {"switching": "sign", "k": 0.5},
        "sat": {"switching": "sat", "k": 4.1427, "boundary_layer": 0.04632},
        "tanh": {"switching": "tanh", "k": 4.1427, "boundary_layer": 0.04632},
        "super_twisting": {"switching": "super_twisting", "st_k1": 7.2902, "st_k2": 0.42814},
    },
}
"""Controller -> law -> the law's switching parameters, on top of the gains file. Chosen per
controller and law on paper-fast-nominal and paper-fast-vibration, seeds 0 and 1, from twelve
settings per law (two rounds of six), by the fewest executed violations, then the smallest
max error (docs/tuning.md, "Reaching laws"). The composite's laws had 24 ``dualarm tune``
trials each besides (TPE, sampler seed 0, the law's own switching gains searched: k for sign,
k and Phi for sat and tanh, st_k1 and st_k2 for super-twisting): per law the better of the
grid's choice and the study's trial with the fewest violations among those that ran to the
end (then the smaller mean error). The studies' trials chose sat, tanh and super-twisting;
sign's stayed the grid's (k = 0.5, below the declared k range of 1-300 rad/s^2)."""

REACHING_METRICS = (
    "chattering_index",
    "tracking_error_mean_rad",
    "tracking_error_max_rad",
    "accel_limit_violations",
    "accel_peak_ratio",
    "torque_saturation_fraction",
    "internal_force_max_n",
)
"""The metrics tabulated per run (docs/metrics.md)."""

Key = tuple[str, str, str, int]
"""(controller, law, scenario, seed)."""


def reaching_trials(
    seeds: Sequence[int] = (0, 1),
    scenarios: Mapping[str, Scenario] | None = None,
    gains: Mapping[str, Mapping[str, Mapping[str, Any]]] | None = None,
) -> list[tuple[Key, Trial]]:
    """The engine trials: every controller x law x binding scenario x seed.

    A law's parameters become overrides of its controller's ``[controllers.NAME]`` table.

    Args:
        seeds: the seeds (plant mass factors and noise).
        scenarios: the loaded :data:`~dualarm.experiments.paper.SCENARIOS` by name (default:
            loaded here).
        gains: controller -> law (a label) -> switching parameters (default
            :data:`REACHING_GAINS`).

    Returns:
        ((controller, law, scenario, seed), trial) pairs.
    """
    scns = dict(scenarios) if scenarios is not None else {s: load_scenario(s) for s in SCENARIOS}
    out = []
    for controller, laws in (REACHING_GAINS if gains is None else gains).items():
        for law, params in laws.items():
            overrides = {f"controllers.{controller}.{k}": v for k, v in sorted(params.items())}
            for name in SCENARIOS:
                scn = scns[name].with_overrides(overrides)
                for seed in seeds:
                    trial = Trial.for_scenario(controller, seed, scn, overrides, name)
                    out.append(((controller, law, name, seed), trial))
    return out


def run_reaching(
    store: TrialStore,
    seeds: Sequence[int] = (0, 1),
    backend: Backend | None = None,
    progress: Callable[[int, int], None] | None = None,
    gains: Mapping[str, Mapping[str, Mapping[str, Any]]] | None = None,
) -> tuple[pd.DataFrame, TrialRun]:
    """Run the unfinished comparison trials into ``store`` (hold its lock); one row per run.

    A run that raises a library error (a diverged simulation) is a row with NaN metrics and
    its error's class in ``safety_condition``; otherwise that column is the first safety-stop
    condition the run met (``acceleration``, ``torque_saturation``, ``grip_force``; the run
    is not stopped) or "".

    Args:
        store: the trial store (``out_dir/trials`` of a reproduction).
        seeds: the seeds.
        backend: where the trials run (default: a local pool).
        progress: ``progress(done, total)`` over the trials.
        gains: controller -> law -> parameters (default :data:`REACHING_GAINS`).

    Returns:
        The runs' table (controller, switching, scenario, seed, :data:`REACHING_METRICS`,
        safety_condition) and what the engine ran.
    """
    scenarios = {s: load_scenario(s) for s in SCENARIOS}
    pairs = reaching_trials(seeds, scenarios, gains)
    options = TrialOptions(timeseries=False, errors=(DualArmError,))
    ran = run_trials(store, [t for _, t in pairs], scenarios, backend, options, progress)
    rows = []
    for (controller, law, scenario, seed), trial in pairs:
        rec = store.record(trial.trial_id)
        row: dict[str, Any] = {
            "controller": controller,
            "switching": law,
            "scenario": scenario,
            "seed": seed,
        }
        if rec is None or rec.status != "ok":
            row.update({k: float("nan") for k in REACHING_METRICS})
            row["safety_condition"] = "unfinished" if rec is None else str(rec.error_type)
        else:
            metrics = store.metrics(trial.trial_id)
            row.update({k: float(metrics[k]) for k in REACHING_METRICS})
            row["safety_condition"] = rec.safety_stop or ""
        rows.append(row)
    return pd.DataFrame(rows), ran


def reaching_comparison(runs: pd.DataFrame) -> ExperimentOutput:
    """The comparison's tables (the mean over seeds first, then every run) and a bar chart.

    Args:
        runs: the table of :func:`run_reaching`.
    """
    out = ExperimentOutput("Reaching laws: chattering, tracking and limits")
    keys = ["controller", "switching", "scenario"]
    summary = (
        runs.groupby(keys, sort=False)
        .agg(
            chattering_index=("chattering_index", "mean"),
            tracking_error_mean_rad=("tracking_error_mean_rad", "mean"),
            tracking_error_max_rad=("tracking_error_max_rad", "max"),
            accel_limit_violations=("accel_limit_violations", "sum"),
            accel_peak_ratio=("accel_peak_ratio", "max"),
            torque_saturation_fraction=("torque_saturation_fraction", "mean"),
            internal_force_max_n=("internal_force_max_n", "max"),
        )
        .reset_index()
    )
    summary["scenario"] = summary["scenario"].str.replace("paper-", "", regex=False)
    seeds = sorted(set(runs["seed"]))
    out.tables["reaching laws (over seeds)"] = summary.astype({"accel_limit_violations": "Int64"})
    out.tables["reaching laws (every run)"] = runs.astype({"accel_limit_violations": "Int64"})
    out.notes.append(
        f"Seeds {', '.join(map(str, seeds))}: chattering index, mean error and saturation "
        "fraction are means over the seeds, the max error, peak ratio and squeeze the "
        "largest, violations the sum. Each law "
        "has its own switching gains, chosen on an equal grid (docs/tuning.md); the surface "
        "(lam), the compensation and the governor are the shipped composite's."
    )
    out.summary = {
        f"{r.controller}/{r.switching}/{r.scenario}": {
            "chattering_index": r.chattering_index,
            "tracking_error_max_rad": r.tracking_error_max_rad,
            "accel_limit_violations": r.accel_limit_violations,
        }
        for r in summary.itertuples()
    }
    out.figures["reaching_laws"] = _figure(summary)
    return out


def _figure(summary: pd.DataFrame) -> Figure:
    """Chattering index, max error and violations per controller and law, both scenarios."""
    fig = Figure(figsize=(13, 4.2))
    axes = fig.subplots(1, 3)
    labels = list(dict.fromkeys(zip(summary["controller"], summary["switching"])))
    x = np.arange(len(labels))
    scenarios = list(dict.fromkeys(summary["scenario"]))
    width = 0.8 / max(len(scenarios), 1)
    shown = (
        ("chattering_index", "chattering index", "log"),
        ("tracking_error_max_rad", "max tracking error [rad]", "log"),
        ("accel_limit_violations", "executed |a| > a_max (samples)", "symlog"),
    )
    for ax, (key, ylabel, scale) in zip(axes, shown):
        for k, scenario in enumerate(scenarios):
            sub = summary[summary["scenario"] == scenario].set_index(["controller", "switching"])
            values = sub.reindex(labels)[key].to_numpy(dtype=float)
            ax.bar(x + (k - (len(scenarios) - 1) / 2) * width, values, width=width, label=scenario)
        if scale == "symlog":  # a count of 0 stays on the axis
            ax.set_yscale("symlog", linthresh=1.0)
        else:
            ax.set_yscale(scale)
        ax.set_xticks(
            x,
            [f"{c}: {law.replace('_', '-')}" for c, law in labels],
            rotation=40,
            ha="right",
            fontsize=8,
        )
        ax.set_ylabel(ylabel, fontsize=9)
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8)
    fig.suptitle("Reaching laws on the binding scenarios")
    fig.tight_layout()
    return fig


class ReachingLaws(Experiment):
    """The reaching laws compared, seeds ``seed`` and ``seed + 1`` (full run, metrics only)."""

    name = "Reaching laws"
    stage = "reaching-law trials"

    def included(self, settings: Settings) -> bool:
        """Not in the quick run."""
        return not settings.quick

    def run(self, ctx: Context) -> tuple[pd.DataFrame, TrialRun]:
        """Every law under sliding mode and the composite."""
        seed = ctx.settings.seed
        return run_reaching(ctx.store, (seed, seed + 1), ctx.backend, ctx.progress)

    def outputs(self, results: pd.DataFrame, settings: Settings) -> list[ExperimentOutput]:
        """The comparison's table and figure."""
        return [reaching_comparison(results)]

    def config(self, settings: Settings) -> dict[str, Any]:
        """Its seeds."""
        return {"reaching_seeds": [settings.seed, settings.seed + 1]}
