"""E4's reporting: the rates on known outcomes, the error distributions, binding references."""

import json
import math

import numpy as np
import pytest
from matplotlib.figure import Figure

from dualarm.config import SuccessSection
from dualarm.experiments.randomised_handling import (
    E4_SCENARIO,
    E4_TIMING,
    STRICT_TOLERANCE,
    TrialOutcome,
    count_outcomes,
    e4_trials,
    error_percentiles,
    experiment_e4,
    make_trials,
    run_e4,
    trial_overrides,
)
from dualarm.scenario import load_scenario
from dualarm.tasks import build_task
from dualarm.trials.engine import Backend, open_store
from reference_peaks import at_limit, segment_peaks

PAPER_SENSE = SuccessSection(position_tol_m=0.005, orientation_tol_deg=1.0)
NAN = float("nan")


def outcome(trial, controller, placed, position_error_m, orientation_error_deg, stop=""):
    """A hand-made outcome, ``correct`` judged at 5 mm / 1 deg as :func:`run_e4` judges it."""
    correct = bool(placed and position_error_m <= 0.005 and orientation_error_deg <= 1.0)
    return TrialOutcome(
        trial, controller, placed, correct, position_error_m, orientation_error_deg, stop, {}
    )


# 10 trials: 8 placed, 6 of them within 5 mm / 1 deg, 3 of those within 1 mm / 0.2 deg
KNOWN = [
    outcome(0, "composite", True, 0.0002, 0.05),
    outcome(1, "composite", True, 0.0009, 0.19),
    outcome(2, "composite", True, 0.001, 0.2),  # on the strict tolerance: within it
    outcome(3, "composite", True, 0.0011, 0.1),  # strict: position just over
    outcome(4, "composite", True, 0.0005, 0.21),  # strict: orientation just over
    outcome(5, "composite", True, 0.005, 1.0),  # on the paper's tolerance: within it
    outcome(6, "composite", True, 0.0051, 0.5),  # placed, position over 5 mm
    outcome(7, "composite", True, 0.002, 1.01),  # placed, orientation over 1 deg
    outcome(8, "composite", False, 0.1, 2.0, "acceleration"),  # stopped: errors finite
    outcome(9, "composite", False, NAN, NAN, "UnreachablePose"),  # failed run: errors NaN
]


def test_rates_on_known_outcomes():
    row = count_outcomes(KNOWN).set_index("controller").loc["composite"]
    tallies = (row["n"], row["placed"], row["correct"], row["correct_strict"])
    assert tallies == (10, 8, 6, 3)
    assert row["completion_pct"] == pytest.approx(80.0)  # 8 / 10
    assert row["success_pct"] == pytest.approx(60.0)  # 6 / 10
    assert row["success_strict_pct"] == pytest.approx(30.0)  # 3 / 10
    assert row["precision_pct"] == pytest.approx(75.0)  # 6 / 8
    assert row["recall_pct"] == pytest.approx(60.0)  # 6 / 10
    assert row["f1_pct"] == pytest.approx(100 * 2 * 0.75 * 0.6 / 1.35)


def test_rates_per_controller_in_order_and_nothing_placed_is_zero():
    outcomes = [outcome(0, "pid", False, NAN, NAN, "SimulationDiverged"), *KNOWN]
    table = count_outcomes(outcomes)
    assert list(table["controller"]) == ["pid", "composite"]
    pid = table.set_index("controller").loc["pid"]
    for column in (
        "completion_pct",
        "success_pct",
        "success_strict_pct",
        "precision_pct",
        "recall_pct",
        "f1_pct",
    ):
        assert pid[column] == 0.0, column


def test_within_a_tolerance_and_nan_errors():
    assert KNOWN[2].within(STRICT_TOLERANCE) and not KNOWN[3].within(STRICT_TOLERANCE)
    assert KNOWN[5].within(PAPER_SENSE) and not KNOWN[6].within(PAPER_SENSE)
    # not placed: never within, however small the error
    assert not outcome(0, "x", False, 0.0, 0.0).within(STRICT_TOLERANCE)
    # a NaN error is within no tolerance, even on a trial marked placed
    for dp, dr in ((NAN, 0.0), (0.0, NAN)):
        odd = TrialOutcome(0, "x", True, True, dp, dr, "", {})
        assert not odd.within(PAPER_SENSE) and not odd.correct_strict
    # strict success implies success: a placed trial not correct is not strictly correct
    assert not TrialOutcome(0, "x", True, False, 0.0, 0.0, "", {}).correct_strict


def test_strict_tolerance_is_tighter_than_the_paper_sense():
    assert (STRICT_TOLERANCE.position_tol_m, STRICT_TOLERANCE.orientation_tol_deg) == (0.001, 0.2)
    e4 = load_scenario(E4_SCENARIO).success
    assert (e4.position_tol_m, e4.orientation_tol_deg) == (0.005, 1.0)


def test_percentiles_on_known_data():
    # 101 placed trials with errors 1, 2, ..., 101 mm and 0.01, ..., 1.01 deg
    outcomes = [outcome(k, "c", True, (k + 1) * 1e-3, (k + 1) * 0.01) for k in range(101)]
    row = error_percentiles(outcomes).iloc[0]
    assert row["n_placed"] == 101
    assert row["position_error_p50_mm"] == pytest.approx(51.0)
    assert row["position_error_p95_mm"] == pytest.approx(96.0)
    assert row["position_error_max_mm"] == pytest.approx(101.0)
    assert row["orientation_error_p50_deg"] == pytest.approx(0.51)
    assert row["orientation_error_p95_deg"] == pytest.approx(0.96)
    assert row["orientation_error_max_deg"] == pytest.approx(1.01)


def test_percentiles_match_numpy_over_the_placed_trials_only():
    rng = np.random.default_rng(7)
    dp_m, dr_deg = 10 ** rng.uniform(-6, -2, 40), 10 ** rng.uniform(-4, 0.5, 40)
    placed = rng.uniform(size=40) < 0.7
    outcomes = [outcome(k, "c", bool(placed[k]), dp_m[k], dr_deg[k]) for k in range(40)]
    outcomes += [outcome(40, "c", False, NAN, NAN, "UnreachablePose")]
    row = error_percentiles(outcomes).iloc[0]
    assert row["n_placed"] == placed.sum()
    expected_mm = np.percentile(1e3 * dp_m[placed], [50, 95])
    expected_deg = np.percentile(dr_deg[placed], [50, 95])
    assert row["position_error_p50_mm"] == pytest.approx(expected_mm[0], rel=1e-12)
    assert row["position_error_p95_mm"] == pytest.approx(expected_mm[1], rel=1e-12)
    assert row["position_error_max_mm"] == pytest.approx(1e3 * dp_m[placed].max(), rel=1e-12)
    assert row["orientation_error_p50_deg"] == pytest.approx(expected_deg[0], rel=1e-12)
    assert row["orientation_error_p95_deg"] == pytest.approx(expected_deg[1], rel=1e-12)
    assert row["orientation_error_max_deg"] == pytest.approx(dr_deg[placed].max(), rel=1e-12)


def test_unplaced_trials_are_left_out_of_the_distributions():
    row = error_percentiles(KNOWN).iloc[0]
    assert row["n_placed"] == 8  # the stopped trial's 100 mm and the failed trial's NaN: out
    assert row["position_error_max_mm"] == pytest.approx(5.1)
    assert row["orientation_error_max_deg"] == pytest.approx(1.01)
    none = error_percentiles([outcome(0, "pid", False, NAN, NAN, "UnreachablePose")]).iloc[0]
    assert none["n_placed"] == 0
    assert all(math.isnan(none[c]) for c in none.index if c.endswith(("_mm", "_deg")))


def test_experiment_e4_reports_rates_errors_and_a_histogram():
    outcomes = KNOWN + [outcome(k, "pid", k < 3, 0.002 * (k + 1), 0.3) for k in range(4)]
    out = experiment_e4(outcomes)
    comp = out.summary["composite"]
    assert comp["completion_pct"] == pytest.approx(80.0)
    assert comp["success_pct"] == pytest.approx(60.0)
    assert comp["success_strict_pct"] == pytest.approx(30.0)
    for key in (
        "precision_pct",
        "recall_pct",
        "f1_pct",
        "position_error_p50_mm",
        "position_error_p95_mm",
        "position_error_max_mm",
        "orientation_error_p50_deg",
        "orientation_error_p95_deg",
        "orientation_error_max_deg",
    ):
        assert key in comp, key
    assert out.summary["pid"]["placed"] == 3 and out.summary["pid"]["correct"] == 2
    assert out.summary["tolerances"]["success_strict"] == {
        "position_tol_m": 0.001,
        "orientation_tol_deg": 0.2,
    }
    json.dumps(out.summary)  # plain numbers only
    table3 = out.tables["table3_handling_accuracy"]
    assert table3["paper_composite_pct"].tolist() == [96.4, 95.8, 96.1]
    assert table3["ours_composite_pct"].tolist() == pytest.approx([75.0, 60.0, 66.6667], abs=1e-3)
    rates = out.tables["E4 rates"].set_index("measure")
    assert rates.loc["completion", "composite_pct"] == pytest.approx(80.0)
    assert rates.loc["success (1 mm, 0.2 deg)", "composite_pct"] == pytest.approx(30.0)
    assert rates["definition"].str.len().min() > 10
    errors = out.tables["E4 final box error (placed trials)"].set_index("controller")
    assert errors.loc["pid", "n_placed"] == 3
    assert errors.loc["pid", "position_error_max_mm"] == pytest.approx(6.0)
    # one note per rate's meaning, and the stops
    notes = " ".join(out.notes)
    for word in (
        "Completion = placed / N",
        "Success = correct / N",
        "correct / placed",
        "Recall = correct / N",
        "acceleration x1",
        "UnreachablePose x1",
    ):
        assert word in notes, word
    fig = out.figures["e4_final_errors"]
    assert isinstance(fig, Figure)
    axes = fig.get_axes()
    assert [ax.get_xscale() for ax in axes] == ["log", "log"]
    assert "[mm]" in axes[0].get_xlabel() and "[deg]" in axes[1].get_xlabel()
    assert all(ax.get_ylabel() == "placed trials" for ax in axes)


def test_experiment_e4_with_nothing_placed():
    outcomes = [
        outcome(0, "composite", False, 0.1, 2.0, "acceleration"),
        outcome(0, "pid", False, NAN, NAN, "SimulationDiverged"),
    ]
    out = experiment_e4(outcomes)
    assert out.summary["composite"]["completion_pct"] == 0.0
    assert math.isnan(out.summary["pid"]["position_error_p50_mm"])
    assert isinstance(out.figures["e4_final_errors"], Figure)


def test_every_e4_segment_is_planned_at_min_and_binds():
    assert E4_TIMING["task.segment_duration_s"] == "min"
    base = load_scenario(E4_SCENARIO)
    params = make_trials(30, seed=0)
    for trial, _, _ in e4_trials(params, controllers=("composite",), base=base):
        assert trial.overrides["task.segment_duration_s"] == "min"
        assert trial.scenario == E4_SCENARIO and trial.stop_on_safety
    scale = base.planner.accel_scale
    for p in params[:: len(params) // 3]:  # a few random place poses still plan, and bind
        scn = base.with_overrides(trial_overrides(p))
        assert scn.task.segment_duration_s == ("min", "min", "min")
        task = build_task(scn)
        ref, a_max = task.reference, np.asarray(task.robot.limits.a_max)
        for seg in ref.segments:
            accel, _ = segment_peaks(ref, seg, scale * a_max, task.robot.limits.v_max)
            # the limiting joint on its limit (the carry of trial 20 sits 2.2e-5 over it)
            assert at_limit(accel.max())


def test_one_e4_trial_end_to_end(tmp_path):
    with open_store(tmp_path) as (store, _):
        outcomes, ran = run_e4(
            store, 1, seed=0, backend=Backend("local", workers=1), controllers=("composite",)
        )
        again, rerun = run_e4(
            store, 1, seed=0, backend=Backend("local", workers=1), controllers=("composite",)
        )
    assert (ran.n_run, rerun.n_run, rerun.n_skipped) == (1, 0, 1)
    (o,) = outcomes
    assert again == outcomes
    assert (o.trial, o.controller) == (0, "composite")
    assert o.params == make_trials(1, seed=0)[0]
    assert math.isfinite(o.position_error_m) and math.isfinite(o.orientation_error_deg)
    assert o.placed == (o.stop_reason == "")
    assert o.correct == o.within(load_scenario(E4_SCENARIO).success)
    row = count_outcomes(outcomes).iloc[0]
    assert row["completion_pct"] == 100.0 * o.placed and row["success_pct"] == 100.0 * o.correct
    assert "composite" in experiment_e4(outcomes).summary
