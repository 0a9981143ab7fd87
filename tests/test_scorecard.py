"""The scorecard: each target judged on known values (met, missed, not run)."""

import math

import pytest

from dualarm.experiments.paper import NOMINAL, OURS, PAPER, SCENARIOS, TARGETS, VIBRATION, Target
from dualarm.experiments.scorecard import score, scorecard, scorecard_json, scorecard_table

AT_MOST = Target("fast-nominal", "max error [rad]", ("s", "composite", "e_max"), "<=", 0.005, 0.08)
AT_LEAST = Target("E4", "success [%]", ("E4", "composite", "success_pct"), ">=", 99.5, 95.8)
NONE = Target("s", "samples |a| > a_max", ("s", "composite", "violations"), "==", 0, count=True)


@pytest.mark.parametrize(
    ("target", "value", "status"),
    [
        (AT_MOST, 0.004, "met"),
        (AT_MOST, 0.005, "met"),  # the bound itself meets "<="
        (AT_MOST, 0.0051, "missed"),
        (AT_MOST, math.inf, "missed"),
        (AT_MOST, math.nan, "not run"),
        (AT_LEAST, 100.0, "met"),
        (AT_LEAST, 99.5, "met"),
        (AT_LEAST, 99.0, "missed"),
        (NONE, 0.0, "met"),
        (NONE, 1.0, "missed"),
    ],
)
def test_met_missed_and_not_run_on_known_values(target, value, status):
    values = {target.path[0]: {target.path[1]: {target.path[2]: value}}}
    judged = score(target, values)
    assert judged.status == status
    assert judged.met == (status == "met")


def test_a_missing_run_or_a_non_number_is_not_run_and_missed():
    for values in (
        {},
        {"s": {}},
        {"s": {"PID": {"e_max": 0.0}}},
        {"s": {"composite": {}}},
        {"s": {"composite": {"e_max": "0.001"}}},
        {"s": "x"},
    ):
        judged = score(AT_MOST, values)
        assert judged.status == "not run" and not judged.met and math.isnan(judged.value)


def test_the_scorecard_judges_every_target_in_order_and_writes_it():
    values = {"s": {"composite": {"e_max": 0.00123456, "violations": 3.0}}}
    scores = scorecard(values, [AT_MOST, NONE, AT_LEAST])
    assert [s.status for s in scores] == ["met", "missed", "not run"]
    table = scorecard_table(scores)
    assert list(table.columns) == ["scope", "measure", "ours", "target", "paper", "result"]
    assert table["ours"].tolist() == ["0.00123", "3", "-"]  # a count as an integer
    assert table["target"].tolist() == ["<= 0.00500", "= 0", ">= 99.5"]
    assert table["paper"].tolist() == ["0.0800", "-", "95.8"]
    data = scorecard_json(scores)
    assert data[0]["value"] == 0.00123456 and data[0]["met"]
    assert data[0]["path"] == list(AT_MOST.path)
    assert data[2]["value"] is None and data[2]["status"] == "not run" and not data[2]["met"]


def test_the_targets_are_the_composites_on_the_binding_scenarios_and_e4():
    assert SCENARIOS == (NOMINAL, VIBRATION) == ("paper-fast-nominal", "paper-fast-vibration")
    run_targets = [t for t in TARGETS if t.path[0] != "Grasp"]
    bounds = {(t.path[0], t.path[2]): (t.op, t.bound) for t in run_targets}
    assert bounds == {
        (NOMINAL, "tracking_error_mean_rad"): ("<=", 0.001),
        (NOMINAL, "tracking_error_max_rad"): ("<=", 0.005),
        (NOMINAL, "accel_limit_violations"): ("==", 0),
        (NOMINAL, "lr_accel_mismatch_rms"): ("<=", 0.05),
        (VIBRATION, "tracking_error_mean_rad"): ("<=", 0.002),
        (VIBRATION, "tracking_error_max_rad"): ("<=", 0.01),
        (VIBRATION, "accel_limit_violations"): ("==", 0),
        (VIBRATION, "lr_accel_mismatch_rms"): ("<=", 0.05),
        ("E4", "success_pct"): (">=", 99.5),
    }
    # ours on the binding scenarios; E4 runs the composite controller with the shipped gains
    assert all(t.path[1] == (OURS if t.path[0] != "E4" else "composite") for t in run_targets)
    # the grasp targets: the regulated composite with the friction grasp under vibration
    grasp = {t.path[3]: (t.op, t.bound) for t in TARGETS if t.path[0] == "Grasp"}
    assert grasp == {
        "box_dropped": ("==", 0),
        "slip_max_mm": ("<=", 1.0),
        "squeeze_error_rms_over_setpoint": ("<=", 0.10),
        "squeeze_peak_over_setpoint": ("<=", 1.5),
        "accel_limit_violations": ("==", 0),
        "tracking_error_mean_rad_over_weld": ("<=", 2.0),
        "tracking_error_rms_rad_over_weld": ("<=", 2.0),
        "tracking_error_max_rad_over_weld": ("<=", 2.0),
    }
    papers = {(t.path[0], t.path[2]): t.paper for t in TARGETS if t.paper is not None}
    assert papers == {
        (NOMINAL, "tracking_error_mean_rad"): PAPER["e2_mean_rad"],
        (NOMINAL, "tracking_error_max_rad"): PAPER["e2_max_rad"],
        (VIBRATION, "tracking_error_mean_rad"): PAPER["e3_mean_rad"],
        (VIBRATION, "tracking_error_max_rad"): PAPER["e3_max_rad"],
        ("E4", "success_pct"): PAPER["table3"]["composite"][1],  # recall: the success rate
    }
