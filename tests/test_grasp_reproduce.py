"""The reproduction's friction grasp: the grasp section's tables and figures, E4's placement
rule with slip, the grasp targets of the scorecard, and the engine trials behind them."""

import math

import numpy as np
import pandas as pd
import pytest

from dualarm.errors import ConfigError
from dualarm.experiments.ablation import ablation_trials
from dualarm.experiments.grasp import (
    GRASP_ARMS,
    PID_ARM,
    REGULATED,
    UNREGULATED,
    GraspOutcome,
    grasp_trials,
    run_grasp,
    weld_trials,
)
from dualarm.experiments.grasp_section import (
    _notes,
    experiment_grasp,
    grasp_summary,
    hold_table,
    motion_table,
    pad_normal_forces_n,
    slip_in_excess,
    squeeze_figure,
)
from dualarm.experiments.paper import NOMINAL, OURS, SCENARIOS, TARGETS, VIBRATION
from dualarm.experiments.randomised_handling import (
    E4_FRICTION_CONTROLLERS,
    SLIP_TOLERANCE_MM,
    STRICT_TOLERANCE,
    TrialOutcome,
    count_outcomes,
    e4_trials,
    experiment_e4_friction,
    make_trials,
    placement_correct,
)
from dualarm.experiments.scorecard import measured_values, scorecard
from dualarm.experiments.stress import (
    BASELINE,
    E5_FRICTION_VARIANTS,
    StressOutcome,
    e5_cells,
    e5_trials,
    experiment_e5,
)
from dualarm.reproduce import Reproduction
from dualarm.run import prepare_run
from dualarm.scenario import load_scenario
from dualarm.trials.engine import open_store
from grasp_fakes import SETPOINT_N, STEPS, friction_run, outcomes_and_welds


def test_the_synthetic_run_has_the_metrics_it_was_built_with():
    res = friction_run(VIBRATION, slip_steps=(50, 51, 52), n_left=140.0, n_right=160.0)
    assert res.metrics["slip_max_mm"] == pytest.approx(3.0)
    assert res.metrics["box_dropped"] == 0.0
    assert res.metrics["internal_force_error_rms_n"] == pytest.approx(0.0, abs=1e-9)  # mean 150
    np.testing.assert_allclose(pad_normal_forces_n(res), [[140.0, 160.0]] * STEPS)


def test_slip_in_excess_counts_the_slip_that_grew_at_or_just_after_an_excess():
    # 4 mm of slip: 2 steps right after an excess at step 100 (within 20 ms), 2 far from any
    res = friction_run(VIBRATION, slip_steps=(101, 102, 150, 151), excess=(100,))
    share, time_share = slip_in_excess(res)
    assert share == pytest.approx(50.0)
    # the window: the excess step and the 2 control periods after it, of 199 step increments
    assert time_share == pytest.approx(100 * 3 / 199)
    # no slip at all: the share is undefined, not 0
    assert math.isnan(slip_in_excess(friction_run(VIBRATION, excess=(100,)))[0])


def test_the_tables_are_computed_from_the_runs():
    outcomes, weld = outcomes_and_welds(slip_steps=(50, 51), excess=(20, 21, 22))
    outcomes[-1] = GraspOutcome((PID_ARM, VIBRATION, 0), None, "SimulationDiverged: at 1.2 s")
    hold = hold_table(outcomes).set_index(["arm", "scenario"])
    assert len(hold) == 6
    row = hold.loc[(REGULATED, "fast-vibration")]
    assert row["slip_max_mm"] == pytest.approx(2.0) and row["box_dropped"] == 0
    assert row["setpoint_n"] == SETPOINT_N
    assert row["squeeze_error_rms_over_setpoint"] == pytest.approx(0.0, abs=1e-12)
    assert row["squeeze_peak_over_setpoint"] == pytest.approx(1.0)
    assert row["friction_margin_min"] == math.inf  # no tangential force at all
    assert row["first_event"] == "none"
    assert hold.loc[(PID_ARM, "fast-nominal"), "slip_in_excess_pct"] == pytest.approx(0.0)
    failed = hold.loc[(PID_ARM, "fast-vibration")]
    assert failed["first_event"] == "SimulationDiverged" and pd.isna(failed["slip_max_mm"])
    motion = motion_table(outcomes, weld).set_index(["arm", "scenario"])
    ours = motion.loc[(UNREGULATED, "fast-nominal")]
    assert ours["accel_limit_violations"] == 0
    assert ours["tracking_error_mean_rad_over_weld"] == pytest.approx(1.5)
    assert ours["tracking_error_max_rad_over_weld"] == pytest.approx(1.5)
    pid = motion.loc[(PID_ARM, "fast-nominal")]
    assert pid["accel_limit_violations"] == 3 and pid["accel_peak_ratio"] == pytest.approx(1.5)
    assert pid["tracking_error_rms_rad_over_weld"] == pytest.approx(4.0)
    assert pd.isna(motion.loc[(PID_ARM, "fast-vibration"), "accel_peak_ratio"])


def test_a_tracking_ratio_without_its_weld_run_is_nan():
    outcomes, _ = outcomes_and_welds()
    motion = motion_table(outcomes, {})
    assert motion["tracking_error_mean_rad_over_weld"].isna().all()


def test_the_figures_are_drawn_with_labelled_axes():
    outcomes, weld = outcomes_and_welds(slip_steps=(30, 31), excess=(29,))
    out = experiment_grasp(outcomes, weld, seed=0)
    assert set(out.figures) == {"grasp_squeeze", "grasp_slip"}
    squeeze = out.figures["grasp_squeeze"]
    assert len(squeeze.axes) == 6  # 3 arms x 2 scenarios
    for ax in squeeze.axes:
        assert ax.get_ylabel() == "pad normal force [N]"
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert labels[:2] == ["left pad", "right pad"]
        assert "set-point 150 N" in labels and "grip limit 200 N" in labels
    assert all(ax.get_xlabel() == "time [s]" for ax in squeeze.axes[-2:])
    slip = out.figures["grasp_slip"]
    assert len(slip.axes) == 12  # a slip and an acceleration panel per arm and scenario
    tops, lows = slip.axes[0::2], slip.axes[1::2]
    assert all(ax.get_ylabel() == "slip [mm]" and ax.get_yscale() == "log" for ax in tops)
    assert all(ax.get_ylabel() == "max |a| / a_max" for ax in lows)
    assert all(ax.get_xlabel() == "time [s]" for ax in lows)
    pid_top = tops[4]  # PID on fast-nominal: its one excess is shaded and in the legend
    assert "|a| > a_max" in [t.get_text() for t in pid_top.get_legend().get_texts()]
    assert "|a| > a_max" not in [t.get_text() for t in tops[0].get_legend().get_texts()]
    assert REGULATED in tops[0].get_title()


def test_the_figures_and_notes_show_a_failed_run_as_one():
    outcomes, weld = outcomes_and_welds()
    outcomes[0] = GraspOutcome((REGULATED, NOMINAL, 0), None, "ConfigError: too heavy")
    texts = [t.get_text() for t in squeeze_figure(outcomes, 0).axes[0].texts]
    assert texts == ["no run (failed)"]
    hold, motion = hold_table(outcomes), motion_table(outcomes, weld)
    notes = _notes(hold, motion)
    assert f"{REGULATED}, fast-nominal, seed 0: failed (ConfigError)." in notes


def grasp_values(**changes):
    """The grasp section's summary of the regulated composite on fast-vibration, as measured
    in docs/grasp.md (seed 0), with ``changes``."""
    values = {
        "box_dropped": 0.0,
        "slip_max_mm": 0.175,
        "squeeze_error_rms_over_setpoint": 0.021,
        "squeeze_peak_over_setpoint": 1.13,
        "accel_limit_violations": 4.0,
        "tracking_error_mean_rad_over_weld": 4.3,
        "tracking_error_rms_rad_over_weld": 1.97,
        "tracking_error_max_rad_over_weld": 1.03,
        **changes,
    }
    return {VIBRATION: {REGULATED: values}}


def _grasp_status(summary):
    scores = scorecard(measured_values({}, None, summary))
    return {s.target.measure: s.status for s in scores if s.target.scope.startswith("grasp")}


def test_the_grasp_targets_are_judged_on_the_given_numbers():
    status = _grasp_status(grasp_values())
    assert status == {
        "box dropped": "met",
        "slip max [mm]": "met",
        "squeeze RMS err / set": "met",
        "squeeze peak / set": "met",
        "samples |a| > a_max": "missed",  # 4
        "mean error / weld's": "missed",  # 4.3 x
        "RMS error / weld's": "met",
        "max error / weld's": "met",
    }
    worse = _grasp_status(
        grasp_values(
            box_dropped=1.0,
            slip_max_mm=1.01,
            squeeze_error_rms_over_setpoint=0.11,
            squeeze_peak_over_setpoint=1.6,
            accel_limit_violations=0.0,
            tracking_error_mean_rad_over_weld=2.0,
        )
    )
    assert worse["box dropped"] == worse["slip max [mm]"] == "missed"
    assert worse["squeeze RMS err / set"] == worse["squeeze peak / set"] == "missed"
    assert worse["samples |a| > a_max"] == worse["mean error / weld's"] == "met"
    assert set(_grasp_status(None).values()) == {"not run"}
    # the grasp targets judge the regulated composite on the vibration scenario
    grasp = [t for t in TARGETS if t.path[0] == "Grasp"]
    assert len(grasp) == 8 and {t.path[1:3] for t in grasp} == {(VIBRATION, REGULATED)}


def test_the_summary_of_the_section_is_what_the_scorecard_reads():
    outcomes, weld = outcomes_and_welds(slip_steps=(50, 51, 52))
    summary = grasp_summary(hold_table(outcomes), motion_table(outcomes, weld), 0)
    ours = summary[VIBRATION][REGULATED]
    assert ours["slip_max_mm"] == pytest.approx(3.0)
    assert ours["tracking_error_mean_rad_over_weld"] == pytest.approx(1.5)
    status = _grasp_status(summary)
    assert status["slip max [mm]"] == "missed" and status["box dropped"] == "met"
    assert status["mean error / weld's"] == "met"
    assert status["samples |a| > a_max"] == "met"  # the excess is PID's only


def placed(slip_mm, dropped=False, grasp="friction", error_m=1e-4):
    tolerance = load_scenario("paper-fast-nominal").success
    correct = placement_correct(True, error_m, 0.01, tolerance, grasp, slip_mm, dropped)
    return TrialOutcome(
        0, "composite", True, correct, error_m, 0.01, "", {}, grasp, slip_mm, dropped
    )


def test_e4_placement_with_the_friction_grasp_needs_the_slip_within_1_mm():
    assert SLIP_TOLERANCE_MM == 1.0
    assert placed(0.5).correct and placed(0.5).correct_strict
    assert not placed(2.0).correct and not placed(2.0).within(STRICT_TOLERANCE)
    assert placed(1.0).correct  # at the tolerance
    assert not placed(0.5, dropped=True).correct
    assert not placed(float("nan")).correct  # no slip measured: not a correct placement
    assert placed(float("nan"), grasp="weld").correct  # the weld has no slip
    assert not placed(0.5, error_m=0.006).correct  # the box error still counts
    counts = count_outcomes([placed(0.5), placed(2.0), placed(0.2)]).iloc[0]
    assert (counts["placed"], counts["correct"]) == (3, 2)


def test_e4_friction_reports_slips_and_drops():
    stopped = TrialOutcome(
        3,
        "composite",
        False,
        False,
        float("nan"),
        float("nan"),
        "dropped",
        {},
        "friction",
        25.0,
        True,
    )
    out = experiment_e4_friction([placed(0.5), placed(2.0), stopped])
    c = out.summary["composite"]
    assert (c["n"], c["placed"], c["correct"]) == (3, 2, 1)
    assert all(type(c[k]) is int for k in ("n", "placed", "correct", "correct_strict"))
    assert (c["dropped"], c["placed_but_slipped"]) == (1, 1)
    assert c["slip_max_mm"] == 25.0 and c["success_pct"] == pytest.approx(100 / 3)
    assert any("at most 1 mm" in n for n in out.notes)
    assert any("dropped x1" in n for n in out.notes)
    # the terminal's summary counts the trials as whole numbers
    from dualarm.report.brief import brief_tables

    rep = Reproduction([out], {}, {})
    rates, counts = brief_tables(rep)
    assert rates.title.endswith("trials: composite 3"), rates.title
    # the drops and slips are counts: an integer column, not rows of a float one ("1.00")
    assert str(counts.frame["composite"].dtype) == "Int64"
    assert counts.frame.set_index("measure")["composite"].tolist() == [1, 1]


def test_friction_trials_add_only_the_grasp_to_the_weld_ones():
    base = load_scenario("paper-fast-nominal")
    params = make_trials(2, seed=0)
    weld = e4_trials(params, 0, ("composite",), base)
    friction = e4_trials(params, 0, ("composite",), base, grasp="friction")
    for (w, _, _), (f, _, _) in zip(weld, friction):
        assert f.overrides == {**w.overrides, "task.grasp.mode": "friction"}
        assert f.trial_id != w.trial_id and f.stop_on_safety
    cells = e5_cells(4.0, quick=True)
    e5 = e5_trials(cells, E5_FRICTION_VARIANTS, 0, base, grasp="friction")
    assert [k for k, _ in e5][: len(cells)] == [(OURS, c) for c in cells]
    assert all(t.overrides["task.grasp.mode"] == "friction" for _, t in e5)
    assert {t.controller for _, t in e5} == {"composite", "pid"}


def test_e4_and_e5_with_the_friction_grasp_run_the_composite_without_the_layer_too():
    base = load_scenario("paper-fast-nominal")
    params = make_trials(2, seed=0)
    e4 = e4_trials(params, 0, E4_FRICTION_CONTROLLERS, base, grasp="friction")
    assert [label for _, _, label in e4[:3]] == ["composite", UNREGULATED, "pid"]
    (ours, _, _), (unregulated, _, _), (pid, _, _) = e4[:3]
    assert unregulated.controller == "composite" and unregulated.seed == ours.seed
    assert unregulated.overrides == {
        **ours.overrides,
        "controllers.composite.internal_force": False,
    }
    assert pid.controller == "pid" and "controllers.pid.internal_force" not in pid.overrides
    assert len({t.trial_id for t, _, _ in e4}) == len(e4) == 6
    with pytest.raises(ConfigError, match="friction-grasp variant"):
        e4_trials(params, 0, E4_FRICTION_CONTROLLERS, base)  # the weld has no layer to drop
    cells = e5_cells(4.0, quick=True)
    e5 = dict(e5_trials(cells, E5_FRICTION_VARIANTS, 0, base, grasp="friction"))
    for cell in cells:
        off = e5[(UNREGULATED, cell)]
        assert off.controller == "composite"
        assert off.overrides["controllers.composite.internal_force"] is False
        assert "controllers.composite.internal_force" not in e5[(OURS, cell)].overrides


def test_grasp_trials_set_the_grasp_and_the_layer_on_the_variant():
    pairs = dict(grasp_trials((0, 1)))
    assert len(pairs) == 3 * 2 * 2
    regulated = pairs[(REGULATED, VIBRATION, 1)]
    assert regulated.controller == "composite" and regulated.seed == 1
    assert regulated.overrides["task.grasp.mode"] == "friction"
    assert regulated.overrides["controllers.composite.internal_force"] is True
    assert (
        pairs[(UNREGULATED, VIBRATION, 1)].overrides["controllers.composite.internal_force"]
        is False
    )
    assert pairs[(PID_ARM, NOMINAL, 0)].overrides["controllers.pid.internal_force"] is True
    assert len({t.trial_id for t in pairs.values()}) == 12
    # the weld counterparts are the ablation's own trials (found in the store, not rerun)
    ablation = {t.trial_id for _, t in ablation_trials(1)}
    welds = weld_trials((1,))
    assert {k[0] for k, _ in welds} == {OURS, "PID"}
    assert {t.trial_id for _, t in welds} <= ablation


@pytest.mark.slow
def test_run_grasp_stores_and_reads_back_the_runs(tmp_path):
    # one arm, 0.6 s of each binding scenario: the engine's runs, stored with time series
    arms = {UNREGULATED: GRASP_ARMS[UNREGULATED]}
    short = {
        "task.waypoints": [[0.85, 0.0, 0.80, 0.0, 0.0, 0.0], [0.85, 0.0, 0.83, 0.0, 0.0, 0.0]],
        "task.dwell_s": [0.1, 0.1],
        "task.segment_duration_s": "min",
        "timing.settle_s": 0.2,
    }
    with open_store(tmp_path) as (store, _):
        runs, ran = run_grasp(store, (0,), arms=arms, overrides=short)
        again, ran_again = run_grasp(store, (0,), arms=arms, overrides=short)
    assert (ran.n_run, ran.n_failed) == (4, 0)  # 2 friction runs, 2 weld counterparts
    assert (ran_again.n_run, ran_again.n_skipped) == (0, 4)
    assert [o.key for o in runs.outcomes] == [(UNREGULATED, s, 0) for s in SCENARIOS]
    res = runs.outcomes[0].result
    assert res is not None and res.t[-1] < 1.5
    assert res.metrics["squeeze_setpoint_n"] > 0 and "slip_max_mm" in res.metrics
    assert set(runs.weld) == {(OURS, s, 0) for s in SCENARIOS}
    assert again.outcomes[1].result.metrics == runs.outcomes[1].result.metrics
    hold = hold_table(runs.outcomes)
    assert hold["slip_max_mm"].notna().all()


def test_the_scenario_controller_tables_take_the_layer_setting():
    scn = load_scenario("paper-fast-nominal", overrides={"controllers.pid.internal_force": False})
    assert scn.controller_params("pid")["internal_force"] is False
    # a bad value is the run's error, where the layer is composed
    with pytest.raises(ConfigError, match=r"internal_force = 1; valid: 'auto'"):
        bad = {"controllers.composite.internal_force": 1}
        prepare_run(load_scenario("paper-fast-nominal", overrides=bad))


def test_e5_with_the_friction_grasp_reports_slip_drops_and_failed_cells():
    nan = float("nan")
    cells = [
        StressOutcome(OURS, "composite", BASELINE, True, 0, 0.99, 1e-4, 4e-3, "", 0.2, 0.0),
        StressOutcome(OURS, "composite", "payload +50 %", False, nan, nan, nan, nan, "ConfigError"),
        StressOutcome(
            "PID", "pid", BASELINE, False, 3000, 33.0, 1e-2, 0.13, "acceleration", 25.0, 1.0
        ),
    ]
    out = experiment_e5(cells, grasp="friction")
    assert out.name.startswith("E5 friction:")
    table = out.tables["e5_friction_stress"]
    assert list(table["slip_max_mm"].iloc[[0, 2]]) == [0.2, 25.0]
    assert table["box_dropped"].tolist()[::2] == [0, 1]
    assert set(out.figures) == {"e5_friction_stress"}
    assert out.summary[OURS]["failed"] == 1 and out.summary[OURS]["dropped"] == 0
    assert out.summary["PID"]["dropped"] == 1 and out.summary["PID"]["slip_over_1mm"] == 1
    # the weld table is what it was: no friction columns
    assert "slip_max_mm" not in experiment_e5(cells[:1]).tables["e5_stress"].columns
