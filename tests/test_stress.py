"""E5, the stress suite: its grid, its trials, its outputs, and one cell end to end."""

import math

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

import dualarm as da
from dualarm.errors import ConfigError
from dualarm.experiments.ablation import Variant
from dualarm.experiments.stress import (
    BASELINE,
    E5_SCENARIO,
    E5_VARIANTS,
    StressOutcome,
    carry_midpoint_s,
    e5_cells,
    e5_trials,
    experiment_e5,
    run_e5,
)
from dualarm.tasks import build_task
from dualarm.trials.engine import Backend, open_store

NAMED = [
    *(f"vib {a:g} m/s^2 {f:g} Hz" for a in (0.5, 1, 2) for f in (2, 5, 10)),
    "payload +50 %",
    "shock 5 m/s^2 50 ms",
    "noise x10",
    "delay 2 ms",
]


@pytest.fixture(scope="module")
def base():
    return da.load_scenario(E5_SCENARIO)


@pytest.fixture(scope="module")
def mid_carry(base):
    return carry_midpoint_s(base)


def test_the_grid_has_the_named_cells_and_a_baseline(mid_carry):
    full = e5_cells(mid_carry)
    assert list(full) == [BASELINE, *NAMED]  # 9 vibration cells + 4, after the baseline
    assert full[BASELINE] == {}
    quick = e5_cells(mid_carry, quick=True)
    assert list(quick) == [BASELINE, "vib 1 m/s^2 5 Hz", *NAMED[9:]]


def test_the_carry_midpoint_is_the_middle_of_the_segment_from_waypoint_2_to_3(base, mid_carry):
    ref = build_task(base).reference
    dwell = base.task.dwell_s
    durations = ref.segment_durations
    # rest, move 1, rest, then the carry: its middle
    expected = dwell[0] + durations[0] + dwell[1] + 0.5 * durations[1]
    assert mid_carry == pytest.approx(expected, abs=1e-12)
    assert ref.segment_at(mid_carry) == 1
    # the binding reference moves there: the box is halfway along the carry
    assert np.abs(ref.sample(mid_carry).v).max() > 0.1


def test_every_cell_resolves_to_a_valid_scenario_with_its_disturbance(base, mid_carry):
    cells = e5_cells(mid_carry)
    pairs = e5_trials(cells, E5_VARIANTS, seed=0, base=base)
    assert len(pairs) == len(cells) * len(E5_VARIANTS)
    assert len({t.trial_id for _, t in pairs}) == len(pairs)
    assert {t.scenario for _, t in pairs} == {E5_SCENARIO}
    assert {t.seed for _, t in pairs} == {0}
    scn = {cell: base.with_overrides(overrides) for cell, overrides in cells.items()}
    assert scn[BASELINE] == base
    vib = scn["vib 2 m/s^2 10 Hz"].disturbance.vibration
    assert (vib.amplitude_mps2, vib.frequency_hz, vib.direction) == (2.0, 10.0, (0, 0, 1))
    step = scn["payload +50 %"].disturbance.payload_step
    assert (step.body, step.mass_factor, step.at_s) == ("box", 1.5, mid_carry)
    shock = scn["shock 5 m/s^2 50 ms"].disturbance.shock
    assert (shock.peak_mps2, shock.duration_s, shock.at_s) == (5.0, 0.05, mid_carry)
    assert shock.direction == (0.0, 0.0, 1.0)
    assert scn["noise x10"].sensing.encoder_noise_rad == pytest.approx(
        10 * base.sensing.encoder_noise_rad
    )
    assert scn["delay 2 ms"].sensing.delay_steps * scn["delay 2 ms"].timing.control_dt_s == (
        pytest.approx(0.002)
    )
    # the binding reference is the same in every cell
    assert {s.task for s in scn.values()} == {base.task}


def test_a_variant_is_a_controller_with_parameter_overrides(base, mid_carry):
    variants = {"composite, no governor": Variant("composite", {"governor": "off"})}
    pairs = e5_trials({"noise x10": e5_cells(mid_carry)["noise x10"]}, variants, base=base)
    [((label, cell), trial)] = pairs
    assert (label, cell, trial.controller) == ("composite, no governor", "noise x10", "composite")
    assert trial.overrides["controllers.composite.governor"] == "off"
    assert trial.overrides["sensing.encoder_noise_rad"] == 1e-4
    assert trial.model == "nominal"
    fuzzy = e5_trials({"noise x10": {}}, {"f": Variant("composite", {}, "fuzzy")}, base=base)
    assert fuzzy[0][1].model == "fuzzy" and fuzzy[0][1].trial_id != trial.trial_id
    bad = {"composite": Variant("composite", {"no_such_gain": 1.0})}
    with pytest.raises(ConfigError, match=r"E5 cell 'noise x10', variant 'composite'"):
        e5_trials({"noise x10": {}}, bad, base=base)
    with pytest.raises(ConfigError, match="at_s"):
        e5_cells(-1.0)


def _outcome(variant, cell, violations, peak, stop="", completed=True):
    return StressOutcome(
        variant, variant.lower(), cell, completed, violations, peak, 0.01, 0.1, stop
    )


def test_the_table_figure_and_notes_report_what_was_measured():
    outcomes = [
        _outcome("composite", BASELINE, 0, 0.7),
        _outcome("composite", "noise x10", 12, 1.4, "acceleration", False),
        _outcome("PID", BASELINE, 3, 1.1),
        StressOutcome(
            "PID",
            "pid",
            "noise x10",
            False,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            "SimulationDiverged",
        ),
    ]
    out = experiment_e5(outcomes)
    table = out.tables["e5_stress"]
    assert list(table.columns) == [
        "controller",
        "cell",
        "accel_limit_violations",
        "accel_peak_ratio",
        "tracking_error_mean_rad",
        "tracking_error_max_rad",
        "completed",
        "stop",
    ]
    assert table["completed"].tolist() == [True, False, True, False]
    assert table["accel_limit_violations"].tolist()[:3] == [0, 12, 3]
    assert pd.isna(table["accel_limit_violations"].iloc[3])
    fig = out.figures["e5_stress"]
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    texts = [t.get_text() for t in ax.texts]
    assert texts == ["0\n0.70", "3\n1.10", "12*\n1.40", "failed"]
    assert "peak executed |a| / a_max" in ax.get_title()
    assert [t.get_text() for t in ax.get_yticklabels()] == [BASELINE, "noise x10"]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["composite", "PID"]
    # the colour is diverging at the limit: log2(1) = 0 is the centre
    norm = ax.images[0].norm
    assert norm.vcenter == 0.0 and norm.vmin == -norm.vmax
    assert out.summary["composite"] == {
        "cells": 2,
        "cells_over_a_max": 1,
        "completed": 1,
        "worst_peak_ratio": 1.4,
    }
    assert out.notes[0].startswith("composite: |a| > a_max in 1 of 2 cells, worst 1.40 a_max")
    assert "3 samples over with no disturbance" in out.notes[1]
    assert "SimulationDiverged x1" in out.notes[1]


def test_one_cell_end_to_end_on_the_engine(tmp_path, mid_carry):
    """The payload step with PID on the engine; a cell that fails is recorded, not raised."""
    far = {
        "task.waypoints": [[0.85, 0.0, 0.8, 0, 0, 0], [3.0, 0.0, 1.05, 0, 0, 0]],
        "task.dwell_s": [0.5, 0.5],
        "task.segment_duration_s": ["min"],
    }
    cells = {"payload +50 %": e5_cells(mid_carry)["payload +50 %"], "unreachable": far}
    with open_store(tmp_path) as (store, _):
        outcomes, ran = run_e5(
            store,
            variants={"PID": Variant("pid", {})},
            cells=cells,
            backend=Backend("local", workers=1),
        )
        again, rerun = run_e5(
            store,
            variants={"PID": Variant("pid", {})},
            cells=cells,
            backend=Backend("local", workers=1),
        )
    assert (ran.n_run, rerun.n_run, rerun.n_skipped) == (2, 0, 2)
    assert again[0] == outcomes[0] and repr(again[1]) == repr(outcomes[1])  # NaN != NaN
    payload, unreachable = outcomes
    assert (payload.variant, payload.controller, payload.cell) == ("PID", "pid", "payload +50 %")
    assert payload.peak_ratio > 0.5 and payload.error_max_rad < 0.1
    assert payload.completed == (payload.stop_reason == "")
    assert unreachable.stop_reason == "UnreachablePose" and not unreachable.completed
    assert math.isnan(unreachable.peak_ratio)
    out = experiment_e5(outcomes)
    assert out.figures["e5_stress"].axes[0].texts[-1].get_text() == "failed"


def test_the_terminal_summary_fits_80_columns_one_row_per_variant(mid_carry):
    import io

    from rich.console import Console

    from dualarm.cli.reproduce import print_reproduction
    from dualarm.reproduce import Reproduction

    outcomes = [
        _outcome(label, cell, 21695, 10.3, "acceleration", False)
        for label in E5_VARIANTS
        for cell in e5_cells(mid_carry)
    ]
    rep = Reproduction([experiment_e5(outcomes)], {}, {})
    buffer = io.StringIO()
    print_reproduction(Console(file=buffer, width=80), rep)
    lines = buffer.getvalue().splitlines()
    assert max(len(line) for line in lines) <= 80
    header = next(line for line in lines if "cells > a_max" in line)
    assert header.split()[:2] == ["controller", "cells"] and "(1/" not in buffer.getvalue()
    n_cells = len(e5_cells(mid_carry))
    for label in E5_VARIANTS:  # every cell over a_max, none completed, worst 10.3 a_max
        row = next(line for line in lines if line.strip().startswith(label + "  "))
        assert row.split()[-4:] == [str(n_cells), str(n_cells), "0", "10.3"], row
