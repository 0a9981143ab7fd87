"""The ablation: every controller variant on both paper scenarios, key metrics and a chart."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from dualarm.experiments.engine import Trial
from dualarm.experiments.paper import SCENARIOS, ExperimentOutput
from dualarm.sim.result import SimResult
from dualarm.tasks.scenario import Scenario, load_scenario

__all__ = ["ABLATION", "ablation", "ablation_trials"]

#: Ablation variants: label -> (controller, extra parameters).
ABLATION: dict[str, tuple[str, dict[str, Any]]] = {
    "composite": ("composite", {}),
    "composite, no governor": ("composite", {"governor": "off"}),
    "sliding mode alone": ("smc", {}),
    "computed torque": ("computed_torque", {}),
    "Slotine-Li": ("slotine_li", {}),
    "PID": ("pid", {}),
}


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


def ablation_trials(
    seed: int = 0, scenarios: Mapping[str, Scenario] | None = None
) -> list[tuple[tuple[str, str], Trial]]:
    """The engine trials of every :data:`ABLATION` variant on both :data:`SCENARIOS`.

    A variant's extra parameters become overrides of its scenario's ``[controllers.NAME]``
    table (what ``controller_params`` on top of that table would give).

    Args:
        seed: every run's seed.
        scenarios: the loaded :data:`SCENARIOS` by name (default: loaded here).

    Returns:
        ((variant label, scenario name), trial) pairs, variant by variant.
    """
    scns = dict(scenarios) if scenarios is not None else {s: load_scenario(s) for s in SCENARIOS}
    out = []
    for label, (controller, params) in ABLATION.items():
        overrides = {f"controllers.{controller}.{k}": v for k, v in sorted(params.items())}
        for name in SCENARIOS:
            scn = scns[name].with_overrides(overrides)
            out.append(((label, name), Trial.for_scenario(controller, seed, scn, overrides, name)))
    return out
