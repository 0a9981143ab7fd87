"""The reaching-law comparison: its trials, and its tables from a known set of runs."""

import math

import numpy as np
import pandas as pd
import pytest

from dualarm.experiments.paper import SCENARIOS
from dualarm.experiments.reaching import (
    REACHING_CONTROLLERS,
    REACHING_GAINS,
    REACHING_LAWS,
    REACHING_METRICS,
    reaching_comparison,
    reaching_trials,
)


def test_trials_cover_every_controller_law_scenario_and_seed():
    pairs = reaching_trials((0, 1))
    keys = [key for key, _ in pairs]
    assert len(keys) == len(set(keys)) == 2 * 4 * 2 * 2
    assert {k[0] for k in keys} == set(REACHING_CONTROLLERS)
    assert {k[1] for k in keys} == set(REACHING_LAWS)
    assert {k[2] for k in keys} == set(SCENARIOS)
    ids = [t.trial_id for _, t in pairs]
    assert len(set(ids)) == len(ids)
    for (controller, law, scenario, seed), trial in pairs:
        assert trial.controller == controller and trial.seed == seed
        assert trial.scenario == scenario and trial.model == "nominal"
        assert trial.overrides[f"controllers.{controller}.switching"] == law
        for key, value in REACHING_GAINS[controller][law].items():
            assert trial.overrides[f"controllers.{controller}.{key}"] == value


def test_comparison_tables_aggregate_over_seeds():
    rng = np.random.default_rng(0)
    rows = []
    for controller in REACHING_CONTROLLERS:
        for law in REACHING_LAWS:
            for scenario in SCENARIOS:
                for seed in (0, 1):
                    rows.append(
                        {
                            "controller": controller,
                            "switching": law,
                            "scenario": scenario,
                            "seed": seed,
                            **{k: float(rng.uniform(0, 10)) for k in REACHING_METRICS},
                            "safety_condition": "",
                        }
                    )
    runs = pd.DataFrame(rows)
    runs["accel_limit_violations"] = runs["accel_limit_violations"].round()
    out = reaching_comparison(runs)
    summary, every = out.tables.values()
    assert len(summary) == 2 * 4 * 2 and len(every) == len(runs)
    assert set(summary["scenario"]) == {s.replace("paper-", "") for s in SCENARIOS}
    pick = runs[
        (runs.controller == "composite")
        & (runs.switching == "super_twisting")
        & (runs.scenario == SCENARIOS[1])
    ]
    row = summary[
        (summary.controller == "composite")
        & (summary.switching == "super_twisting")
        & (summary.scenario == "fast-vibration")
    ].iloc[0]
    assert row.chattering_index == pytest.approx(pick.chattering_index.mean())
    assert row.tracking_error_mean_rad == pytest.approx(pick.tracking_error_mean_rad.mean())
    assert row.tracking_error_max_rad == pick.tracking_error_max_rad.max()
    assert row.accel_limit_violations == pick.accel_limit_violations.sum()
    assert row.accel_peak_ratio == pick.accel_peak_ratio.max()
    assert row.torque_saturation_fraction == pytest.approx(pick.torque_saturation_fraction.mean())
    assert row.internal_force_max_n == pick.internal_force_max_n.max()
    assert str(summary["accel_limit_violations"].dtype) == "Int64"
    assert list(out.figures) == ["reaching_laws"]
    key = "composite/super_twisting/fast-vibration"
    assert math.isclose(out.summary[key]["chattering_index"], row.chattering_index)
