"""What ``dualarm reproduce`` shows, on a synthetic reproduction: terminal, report, figures."""

import io
import json
import re

import numpy as np
import pandas as pd
import pytest
from rich.console import Console

import dualarm.metrics as m
from dualarm.cli.reproduce import print_reproduction
from dualarm.experiments.ablation import Ablation, ablation
from dualarm.experiments.base import Settings
from dualarm.experiments.grasp_section import experiment_grasp
from dualarm.experiments.paper import NOMINAL, OURS, PAPER, SCENARIOS, VIBRATION
from dualarm.experiments.randomised_handling import TrialOutcome, experiment_e4, outcome_rows
from dualarm.experiments.scorecard import measured_values, scorecard
from dualarm.experiments.stress import BASELINE, StressOutcome, experiment_e5, stress_rows
from dualarm.experiments.tracking import (
    _accel_figure,
    experiment_e1,
    experiment_e2,
    experiment_e3,
    over_a_max,
    table2_times_s,
)
from dualarm.report.outputs import write_reproduction
from dualarm.reproduce import Reproduction
from dualarm.tuning.protocol import PROTOCOL_VARIANTS
from dualarm.tuning.record import RECORD_COLUMNS, tuning_output
from grasp_fakes import outcomes_and_welds
from synthetic_run import A_MAX, DT_S, four_joint_result

STEPS = 970  # a 9.7 s run, as the binding ones
# the task's own metrics the ablation table reads, at small values (3 significant digits)
TASK_METRICS = {"internal_force_max_n": 12.3456, "object_position_error_final_m": 4.567e-5}


def synthetic_run(controller, scenario, seed=0, spikes=()):
    """A 9.7 s run: a small sinusoidal error, accelerations below a_max but for ``spikes``.

    ``spikes``: (joint index, sample index, acceleration [rad/s^2]) written into ``a``.
    """
    rng = np.random.default_rng(seed)
    t = (np.arange(STEPS) + 1) * DT_S
    q_ref = np.outer(np.sin(t), [0.1, 0.2, -0.1, -0.2])
    q = q_ref + 1e-4 * rng.standard_normal(q_ref.shape)
    a = 0.5 * np.outer(np.cos(3 * t), A_MAX)
    for joint, k, value in spikes:
        a[k, joint] = value
    res = four_joint_result(
        q, q_ref, a, controller=controller, seed=seed, scenario={"name": scenario}
    )
    return res.with_metrics({**m.compute_all(res), **TASK_METRICS})


PID_SPIKES = ((1, 100, 4.5), (1, 101, -4.2), (1, 500, 6.0), (3, 700, -5.0), (0, 50, 9.0))


@pytest.fixture(scope="module")
def reproduction():
    runs = {}
    for label, controller in (
        (OURS, "composite"),
        ("PID", "pid"),
        ("composite, fuzzy model (paper)", "composite"),
    ):
        for k, scenario in enumerate(SCENARIOS):
            spikes = PID_SPIKES if controller == "pid" else ()
            runs[(label, scenario)] = synthetic_run(controller, scenario, k, spikes)
    params = {"box_mass_kg": 5.0, "vibration": False}
    outcomes = [
        TrialOutcome(k, c, True, k != 3 or c == "composite", 1e-4 * (k + 1), 0.01, "", params)
        for k in range(10)
        for c in ("composite", "pid")
    ]
    cells = ((BASELINE, 0, 0.81), ("noise x10", 7, 1.2))
    stress = [
        StressOutcome(v, v.lower(), cell, True, n, peak, 1e-4, 2e-3, "")
        for v in ("composite", "PID")
        for cell, n, peak in cells
    ]
    e4 = experiment_e4(outcomes)
    grasp = experiment_grasp(*outcomes_and_welds(slip_steps=(40, 41), excess=(39,)))
    experiments = [
        experiment_e1(runs[("PID", NOMINAL)], {OURS: runs[(OURS, NOMINAL)]}),
        experiment_e2({OURS: runs[(OURS, NOMINAL)]}),
        experiment_e3(runs[("PID", VIBRATION)], {OURS: runs[(OURS, VIBRATION)]}),
        grasp,
        e4,
        ablation(runs),
        experiment_e5(stress),
        tuning_output(_protocol_record(), "a test"),
    ]
    scores = scorecard(measured_values(runs, e4.summary, grasp.summary))
    config = {"quick": True, "seed": 0, "scenarios": list(SCENARIOS)}
    results = {"Ablation": runs, "E4": outcomes, "E5": stress}
    rows = [
        *Ablation().rows(runs, Settings()),
        *outcome_rows(outcomes, "E4"),
        *stress_rows(stress, "E5", 0),
    ]
    return Reproduction(experiments, results, config, 12.3, {}, scores, rows)


def _protocol_record():
    """Every protocol variant (the long labels), 3 studies of 3 trials, none feasible."""
    rows = []
    for k, variant in enumerate(PROTOCOL_VARIANTS):
        for study in range(3):
            for n in range(3):
                stopped = k >= 4 or (k == 3 and n != 1)  # the last three: none ran to the end
                rows.append(
                    {
                        "variant": variant,
                        "study": f"s{k}-{study}",
                        "study_seed": study,
                        "number": n,
                        "state": "COMPLETE",
                        "error_mean_rad": 1.2345e-4 * (n + 1),
                        "peak_ratio": 1.1 + n,
                        "violations": 5.0 + 100 * k + n,
                        "feasible": False,
                        "stopped": stopped,
                        "trial_s": 12.5,
                        "commit": "c0ffee",
                        "params": "{}",
                    }
                )
    return pd.DataFrame(rows, columns=list(RECORD_COLUMNS))


def _terminal(rep, width=80):
    buffer = io.StringIO()
    print_reproduction(Console(file=buffer, width=width), rep, "results/reproduce")
    return buffer.getvalue()


ZEROS = re.compile(r"(?<![\d.])-?0\.0+(?![\d.e])")  # a number rounded away: "0.00", "0.000"


def test_the_terminal_summary_fits_80_columns_and_shows_no_rounded_zeros(reproduction):
    text = _terminal(reproduction)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 80
    assert not ZEROS.search(text), ZEROS.search(text)
    # the scorecard first, then the experiments, then where the full tables are
    assert lines[0].strip().startswith("Scorecard:")
    assert (
        text.index("Scorecard")
        < text.index("E1:")
        < text.index("E5: stress suite")
        < text.index("Tuning: 63 trials, 0 feasible")
    )
    # a variant none of whose trials ran to the end, and whose start a safety stop ended
    assert re.search(r"\n PID\s+0\s+-\s+-\s+stopped", text)
    assert re.search(r"composite, rigid-body model\s+9\s+5\s+0.000123\s+5", text)
    assert (
        text.index("E3:")
        < text.index("Grasp: E1-E3 with the friction grasp, hold")
        < (text.index("Grasp: E1-E3 with the friction grasp, motion"))
        < text.index("E4:")
    )
    assert "results/reproduce/tables/*.csv" in text and "report.html" in text
    assert "96.4" in text and "paper" in text


def test_every_terminal_table_has_at_most_6_columns(reproduction):
    text = _terminal(reproduction, width=200)  # wide: no table is split
    headers = [line for line in text.splitlines() if re.match(r"^\s*─", line)]
    assert headers  # every table has a rule under its header
    lines = text.splitlines()
    for k, line in enumerate(lines):
        if re.match(r"^\s*─", line):
            assert "(1/" not in lines[k - 2], lines[k - 2]
            assert len(re.split(r"\s{2,}", lines[k - 1].strip())) <= 6, lines[k - 1]


def test_the_scorecard_on_the_synthetic_runs(reproduction):
    status = {(s.target.scope, s.target.measure): s.status for s in reproduction.scores}
    assert status[("fast-nominal", "mean error [rad]")] == "met"  # ~8e-5 rad
    assert status[("fast-nominal", "samples |a| > a_max")] == "met"
    assert status[("E4", "success 5 mm/1 deg [%]")] == "met"  # 10 of 10 within 5 mm
    # the mismatch of the synthetic runs: the right arm is not the left's mirror image
    mismatch = reproduction.runs[(OURS, NOMINAL)].metrics["lr_accel_mismatch_rms"]
    assert status[("fast-nominal", "L/R accel mismatch")] == (
        "met" if mismatch <= 0.05 else "missed"
    )


def test_the_report_opens_with_the_scorecard_and_metrics_json_holds_it(reproduction, tmp_path):
    paths = write_reproduction(reproduction, tmp_path)
    html = paths["report.html"].read_text()
    first_section = html.index("<h2>")
    assert html[first_section:].startswith("<h2>Scorecard:")
    assert html.index("Scorecard") < html.index("E1:")
    assert re.search(r'<td class="text met">met</td>', html) and "not comparable" in html
    assert str(PAPER["e2_mean_rad"]).rstrip("0") in html  # 0.0620
    card = json.loads(paths["metrics.json"].read_text())["scorecard"]
    assert [c["status"] for c in card] == [s.status for s in reproduction.scores]
    # every table of every experiment is a file
    n_tables = sum(len(e.tables) for e in reproduction.experiments) + 1
    assert len([p for p in paths if p.startswith("tables/")]) == n_tables
    assert (tmp_path / "tables" / "scorecard.csv").is_file()
    # the grasp section's figures and tables are files too, and in the report
    for stem in ("grasp_squeeze", "grasp_slip"):
        assert (tmp_path / "figures" / f"{stem}.png").stat().st_size > 20_000, stem
        assert f'alt="{stem}"' in html
    hold = pd.read_csv(tmp_path / "tables" / "grasp_hold.csv")
    assert len(hold) == 6 and np.allclose(hold["slip_max_mm"], 2.0)
    # the report's cells: 3 significant digits, no rounded zeros
    cells = re.findall(r"<td[^>]*>([^<]*)</td>", html)
    assert "1.23e+04" not in cells and not any(ZEROS.fullmatch(c) for c in cells)
    assert "12.3" in cells and "4.57e-05" in cells  # the task metrics of the ablation
    ablation_csv = pd.read_csv(tmp_path / "tables" / "ablation.csv", dtype=str)
    counts = ablation_csv["accel_limit_violations"].tolist()
    assert counts and all(c.isdigit() for c in counts), counts  # whole numbers, no "58.0"


def test_table2_samples_the_papers_times_scaled_to_the_run(reproduction):
    e3 = next(e for e in reproduction.experiments if e.name.startswith("E3"))
    table = e3.tables["table2_vibration_errors"]
    assert table["paper_time_s"].tolist() == sorted(PAPER["table2"])
    run = reproduction.runs[(OURS, VIBRATION)]
    scaled = np.array(sorted(PAPER["table2"]), dtype=float) * 9.7 / 20.0
    np.testing.assert_allclose(table2_times_s(run), scaled)
    np.testing.assert_allclose(table["time_s"], scaled, atol=DT_S)
    assert (table["time_s"].to_numpy() >= scaled - 1e-12).all()
    assert table["paper_left_upper_rad"].iloc[0] == PAPER["table2"][2][0]
    assert any("scaled" in n or "fractions" in n for n in e3.notes)


def _legend(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_fig4_marks_every_excursion_and_counts_it_in_the_legend():
    pid = synthetic_run("pid", NOMINAL, 0, PID_SPIKES)
    ours = synthetic_run("composite", NOMINAL, 1, ((1, 300, -4.01),))
    fig = _accel_figure({"before: PID": pid, "after: composite (ours)": ours}, "Fig. 4")
    axes = fig.axes[0::2]  # each arm's whole run (the zoom beside it)
    for ax, joint in zip(axes, ("arm_left_joint_4_u", "arm_right_joint_4_u")):
        legend = _legend(ax)
        for label, res in (("before: PID", pid), ("after: composite (ours)", ours)):
            n = m.accel_limit_violations(res, joint)
            assert f"{label}: {n} samples over a_max" in legend, legend
            j = res.joint_names.index(joint)
            markers = [
                line
                for line in ax.get_lines()
                if line.get_label() == f"{label}: {n} samples over a_max"
            ]
            assert len(markers) == 1
            np.testing.assert_array_equal(markers[0].get_xdata(), res.t[over_a_max(res, j)])
            assert len(markers[0].get_xdata()) == n
        assert any("a_{max}" in text for text in legend)
    # the spikes: 3 on the left lower joint of PID, 1 on the right one; 1 of ours
    assert "before: PID: 3 samples over a_max" in _legend(axes[0])
    assert "before: PID: 1 samples over a_max" in _legend(axes[1])
    assert "after: composite (ours): 1 samples over a_max" in _legend(axes[0])
    assert NOMINAL in fig.get_suptitle()


def test_fig4_draws_any_number_of_labelled_runs():
    runs = {f"run {k}": synthetic_run("pid", NOMINAL, k, PID_SPIKES[: k + 1]) for k in range(4)}
    fig = _accel_figure(runs, "Fig. 4")
    legend = _legend(fig.axes[0])
    counted = [text.rsplit(": ", 1)[0] for text in legend if text.endswith("samples over a_max")]
    assert counted == list(runs)  # one entry per run (its line and its markers), in order


def test_the_html_tables_name_their_columns_for_people():
    from dualarm.report.html import _table

    frame = pd.DataFrame(
        {
            "paper_left_upper_rad": [0.11],
            "variant": ["composite"],
            "tracking_error_max_rad_over_weld": [1.5],
            "accel_limit_violations": [8.0],
            "accel_peak_ratio": [8.0],
        }
    )
    html = _table(frame)
    heads = re.findall(r"<th(?: [^>]*)?>(.*?)</th>", html)
    assert heads == [
        "paper left upper [rad]",
        "variant",
        "max error / weld&#x27;s",
        "samples |a| &gt; a_max",
        "peak |a| / a_max",
    ]
    assert '<td class="text">composite</td>' in html and "<td>0.110</td>" in html
    # a count held as a float is an integer; a ratio that happens to be whole is not
    assert "<td>8</td>" in html and "<td>8.00</td>" in html


SNAKE = re.compile(r"[A-Za-z0-9]+(?:_[A-Za-z0-9]+)+")
SYMBOLS = {"a_max", "v_max", "tau_max", "q_min", "q_max"}
"""Symbols a header may write with their underscore ("samples |a| > a_max")."""


def test_no_report_header_is_a_snake_case_name(reproduction, tmp_path):
    paths = write_reproduction(reproduction, tmp_path)
    html = paths["report.html"].read_text()
    heads = re.findall(r"<th(?: [^>]*)?>(.*?)</th>", html)
    assert len(heads) > 50
    metrics = {name for run in reproduction.runs.values() for name in run.metrics}
    tables = [f for e in reproduction.experiments for f in e.tables.values()]
    columns = {str(c) for f in tables for c in f.columns}
    names = {n for n in metrics | columns if "_" in n and n not in SYMBOLS}
    assert "tracking_error_max_rad_over_weld" in names
    for head in heads:
        snake = set(SNAKE.findall(head)) - SYMBOLS
        assert not snake, f"header {head!r} holds {snake}"
        assert not [n for n in names if n in head], head
    assert "max error / weld&#x27;s" in heads and "slip max [mm]" in heads
    # the CSV files keep the machine names, which scripts parse
    motion = pd.read_csv(tmp_path / "tables" / "grasp_motion.csv")
    assert "tracking_error_max_rad_over_weld" in motion.columns


def test_counts_are_integers_in_the_report_and_the_terminal(reproduction, tmp_path):
    paths = write_reproduction(reproduction, tmp_path)
    html = paths["report.html"].read_text()
    # tuning_nearest holds its counts as floats (NaN where no trial ran to the end)
    table = html[html.index("<h3>tuning_nearest</h3>") :].split("</table>", 1)[0]
    rows = [re.findall(r"<td[^>]*>([^<]*)</td>", row) for row in table.split("<tr>")[2:]]
    fewest = [r[1] for r in rows]
    assert fewest[:4] == ["5", "105", "205", "306"] and set(fewest[4:]) == {"-"}, fewest
    # the terminal: every cell under a count's header is an integer (or "-", "stopped")
    cells = _cells_under(_terminal(reproduction, width=200), COUNT_HEADERS)
    assert len(cells) > 30
    assert all(re.fullmatch(r"\d+|-|stopped", c) for c in cells), cells


COUNT_HEADERS = (
    "n > a_max",
    "dropped",
    "cells",
    "cells > a_max",
    "done",
    "min n>a_max",
    "to end",
    "start n",
)


def _cells_under(text, names):
    """The terminal's cells in the columns headed by one of ``names``."""
    cells, lines = [], text.splitlines()
    for k, line in enumerate(lines):
        if not re.match(r"^\s*─", line):
            continue
        header = lines[k - 1]
        for match in re.finditer(r"\S+(?: \S+)*", header):  # headers are 2+ spaces apart
            if match.group() not in names:
                continue
            for row in lines[k + 1 :]:
                if not row.strip():
                    break
                # numbers are right-aligned to the header's end, text left-aligned at its start
                cell = row[: match.end()].split("  ")[-1].strip() or row[match.start() :].split()[0]
                cells.append(cell)
    return cells


@pytest.mark.parametrize(
    ("column", "long", "short"),
    [
        ("tracking_error_max_rad_over_weld", "max error / weld's", "e max/weld"),
        ("accel_limit_violations", "samples |a| > a_max", "n > a_max"),
        ("accel_limit_violations_torso", "samples |a| > a_max (torso)", "n > a_max (torso)"),
        ("slip_max_mm", "slip max [mm]", "slip [mm]"),
        ("paper_left_upper_rad", "paper left upper [rad]", "paper L up [rad]"),
        ("a_max_rad_s2", "a_max [rad/s^2]", "a_max [rad/s^2]"),
        ("position_error_p95_mm", "position error p95 [mm]", "position error p95 [mm]"),
        ("composite_pct", "composite [%]", "composite [%]"),
        ("setpoint_n", "squeeze set-point [N]", "set [N]"),
        ("composite, rigid-body model", "composite, rigid-body model", None),  # a label
        ("e max [rad]", "e max [rad]", None),  # a header already
    ],
)
def test_column_headers_are_names_for_people_with_units(column, long, short):
    from dualarm.report.brief import column_header

    assert column_header(column) == long
    assert column_header(column, short=True) == (long if short is None else short)
    assert column_header(column_header(column)) == column_header(column)  # applied twice: same
