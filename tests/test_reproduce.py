"""`dualarm reproduce`: the paper's experiments end to end, their files, and E4's counting."""

import json
import re
import shutil

import pandas as pd
import pytest
from typer.testing import CliRunner

from dualarm.cli import app
from dualarm.experiments.paper import OURS
from dualarm.experiments.randomised_handling import TrialOutcome, count_outcomes, make_trials
from dualarm.report.outputs import FIGURES, TABLES

runner = CliRunner()
# every figure the report shows: report.outputs.FIGURES and E4's error histogram
SHOWN = (*FIGURES, "e4_final_errors", "tuning_pareto")  # the protocol's, from the shipped record


def _reproduce(out):
    result = runner.invoke(
        app, ["reproduce", "--quick", "--out", str(out), "--seed", "0"], env={"COLUMNS": "80"}
    )
    assert result.exit_code == 0, result.output
    return result


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    result = _reproduce(out)
    return out, result.output


@pytest.mark.slow
def test_quick_reproduce_writes_everything(quick_run):
    out, output = quick_run
    for stem in SHOWN:
        assert (out / "figures" / f"{stem}.png").stat().st_size > 20_000, stem
    html = (out / "report.html").read_text()
    for number in ("0.062", "0.078", "96.4"):
        assert number in html
    assert html.count('src="data:image/png;base64,') == len(SHOWN)
    assert "mujoco" in html and "Run time" in html
    table2 = pd.read_csv(out / "tables" / "table2_vibration_errors.csv")
    assert list(table2["paper_time_s"]) == [2, 4, 6, 8, 10, 12, 14, 16, 18]
    # the binding run lasts about 9.7 s: sampled at the same fractions of its duration
    ratio = table2["time_s"] / table2["paper_time_s"]
    assert ratio.between(0.45, 0.5).all() and ratio.max() - ratio.min() < 0.002
    assert {"paper_left_upper_rad", "ours_left_upper_rad", "ours_right_lower_rad"} <= set(table2)
    table3 = pd.read_csv(out / "tables" / "table3_handling_accuracy.csv")
    assert list(table3.columns) == [
        "measure",
        "paper_composite_pct",
        "ours_composite_pct",
        "paper_pid_pct",
        "ours_pid_pct",
    ]
    assert table3["paper_composite_pct"].tolist() == [96.4, 95.8, 96.1]
    ablation = pd.read_csv(out / "tables" / "ablation.csv")
    assert len(ablation) == 18  # 9 variants x 2 scenarios
    assert set(ablation["scenario"]) == {"paper-fast-nominal", "paper-fast-vibration"}
    results = pd.read_parquet(out / "results.parquet")
    assert (results["experiment"] == "E4").sum() == 40  # 20 trials x 2 controllers
    # the grasp section: 3 arms on paper-fast-vibration (quick), seed 0, every run ran
    grasp = results[results["experiment"] == "Grasp"]
    assert len(grasp) == 3 and (grasp["error"] == "").all()
    assert set(grasp["seed"]) == {0} and grasp["slip_max_mm"].notna().all()
    hold = pd.read_csv(out / "tables" / "grasp_hold.csv")
    assert len(hold) == 3 and set(hold["scenario"]) == {"fast-vibration"}
    assert set(hold["arm"]) == {
        "composite, regulation",
        "composite, no regulation",
        "PID, regulation",
    }
    motion = pd.read_csv(out / "tables" / "grasp_motion.csv")
    assert motion["tracking_error_mean_rad_over_weld"].notna().all()
    assert not (results["experiment"] == "E4 friction").any()  # the full run only
    # the tuning protocol's section, from the shipped record
    tuning = pd.read_csv(out / "tables" / "tuning.csv")
    assert tuning["trials"].sum() == 1008 and "Tuning: 1008 trials, 0 feasible" in output
    stress = pd.read_csv(out / "tables" / "e5_stress.csv")
    assert len(stress) == 36  # quick grid: 6 cells x 6 variants
    assert stress["cell"].iloc[0] == "no disturbance"
    assert (results["experiment"] == "E5").sum() == 36
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["E4"]["composite"]["n"] == 20
    card = metrics["scorecard"]
    assert len(card) == 17 and all(c["status"] in ("met", "missed") for c in card)
    # each experiment's targets in the registry's order: E2's, E3's, the grasp section's, E4's
    assert card[8]["path"] == [
        "Grasp",
        "paper-fast-vibration",
        "composite, regulation",
        "box_dropped",
    ]
    assert card[0]["path"] == ["paper-fast-nominal", OURS, "tracking_error_mean_rad"]
    assert card[16]["path"] == ["E4", "composite", "success_pct"]
    assert html.index("<h2>Scorecard:") < html.index("<h2>E1:")
    assert html.index("<h2>E3:") < html.index("<h2>Grasp:") < html.index("<h2>E4:")
    assert metrics["E5"][OURS]["cells"] == 6
    assert "E5: stress suite" in html and "E5: stress suite" in output
    # the terminal: no terminal here (CliRunner), so the stages' progress lines, then the
    # scorecard first, the paper's figure beside ours, in 80 columns
    progress, card = output.split("Scorecard:", 1)
    assert progress.splitlines()[0] == "E1 runs: start, 4 trials"
    assert "E4 trials: end, 40/40 trials (0 failed)" in progress
    assert all(
        re.fullmatch(r"[\w -]+: (start, \d+ trials.*|(end, )?\d+/\d+ trials.*, \d+ s)", line)
        for line in progress.splitlines()
    ), progress
    assert "paper" in output and "96.4" in output
    assert max(len(line) for line in output.splitlines()) <= 80
    assert f"{out / 'tables'}/*.csv" in output.replace("\n", "")


@pytest.mark.slow
def test_two_quick_runs_give_identical_tables(quick_run, tmp_path):
    # the second run, in another process, runs every other trial again (the rest resumed from
    # a copy of the first run's store): the same trials give the same bytes, whichever ran
    first, _ = quick_run
    second = tmp_path / "second"
    shutil.copytree(first / "trials", second / "trials")
    trials = sorted(p for p in (second / "trials").iterdir() if p.is_dir())
    for trial in trials[::2]:
        shutil.rmtree(trial)
    output = _reproduce(second).output
    ran = sum(int(n) for n in re.findall(r"^[\w -]+: (\d+) run,", output, flags=re.M))
    assert ran == len(trials[::2]) > 40
    for name in TABLES:
        a = (first / "tables" / f"{name}.csv").read_text()
        b = (second / "tables" / f"{name}.csv").read_text()
        assert a == b, name


@pytest.mark.slow
def test_rerun_into_the_same_folder_resumes(quick_run):
    out, first_output = quick_run
    # E1 and E3 run PID and the three composites on their scenarios; E2 reads E1's
    # composites, the ablation runs the rest of its 18
    assert "E1 runs: 4 run, 0 failed, 0 retried" in first_output
    assert "E2 runs: 0 run, 3 shared with E1 runs, 0 failed" in first_output
    assert "ablation runs: 10 run, 8 shared with earlier stages (E1 runs 4, E3 runs 4)" in (
        first_output
    )
    # the grasp section's weld counterparts are E3's runs of ours and PID: shared
    assert "grasp trials: 3 run, 2 shared with E3 runs, 0 failed" in first_output
    assert "E4 trials: 40 run, 0 failed" in first_output
    # E5's baseline cell of each of its 6 quick variants is a binding run on
    # paper-fast-nominal (the same trial)
    assert "E5 trials: 30 run, 6 shared with earlier stages (E1 runs 3, ablation runs 3)" in (
        first_output
    )
    assert "(resumed)" not in first_output and "already finished" not in first_output
    trials = sorted((out / "trials").iterdir())
    assert len(trials) == 18 + 3 + 40 + 30
    before = {p.name: (p / "trial.json").read_bytes() for p in trials}
    tables = {name: (out / "tables" / f"{name}.csv").read_text() for name in TABLES}
    output = _reproduce(out).output
    # every trial finished in the first run: resumed, none shared (this run ran none)
    assert "E1 runs: 0 run, 4 finished in an earlier run (resumed)" in output
    assert "ablation runs: 0 run, 18 finished in an earlier run (resumed)" in output
    assert "grasp trials: 0 run, 5 finished in an earlier run (resumed)" in output
    assert "E4 trials: 0 run, 40 finished in an earlier run (resumed)" in output
    assert "E5 trials: 0 run, 36 finished in an earlier run (resumed)" in output
    assert "shared with" not in output
    assert {p.name: (p / "trial.json").read_bytes() for p in (out / "trials").iterdir()} == before
    for name, text in tables.items():
        assert (out / "tables" / f"{name}.csv").read_text() == text, name


def outcome(trial, controller, placed, correct):
    return TrialOutcome(trial, controller, placed, correct, 0.0, 0.0, "", {})


def test_e4_counting_on_known_outcomes():
    # composite: 10 trials, 8 placed, 6 of them correct; pid: 4 trials, all placed, 1 correct
    outcomes = [outcome(k, "composite", k < 8, k < 6) for k in range(10)]
    outcomes += [outcome(k, "pid", True, k == 0) for k in range(4)]
    table = count_outcomes(outcomes).set_index("controller")
    comp = table.loc["composite"]
    assert (comp["n"], comp["placed"], comp["correct"]) == (10, 8, 6)
    assert comp["precision_pct"] == pytest.approx(75.0)  # 6 / 8
    assert comp["recall_pct"] == pytest.approx(60.0)  # 6 / 10
    assert comp["f1_pct"] == pytest.approx(100 * 2 * 0.75 * 0.6 / 1.35)
    pid = table.loc["pid"]
    assert pid["precision_pct"] == pytest.approx(25.0) and pid["recall_pct"] == pytest.approx(25.0)
    # nothing placed: precision and F1 are 0, not a division error
    none = count_outcomes([outcome(0, "x", False, False)]).iloc[0]
    assert none["precision_pct"] == 0.0 and none["f1_pct"] == 0.0


def test_trials_are_seeded_and_within_the_protocol():
    a, b, c = make_trials(50, seed=3), make_trials(50, seed=3), make_trials(50, seed=4)
    assert a == b and a != c
    for t in a:
        assert 2.0 <= t["box_mass_kg"] <= 18.0
        assert sum(x * x for x in t["box_com_offset_m"]) ** 0.5 <= 0.1
    assert sum(t["vibration"] for t in a) == 25


def _chrome():
    import os
    import shutil

    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if not (browser and driver):
        if os.environ.get("CI"):
            pytest.fail("CI must provide Debian's chromium and chromium-driver (see .ci/run)")
        pytest.skip(
            "needs Debian's chromium and chromium-driver: apt-get install chromium chromium-driver"
        )
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--window-size=1000,2000",
    ):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(driver), options=options)


@pytest.mark.slow
def test_report_opens_in_a_real_browser(quick_run):
    out, _ = quick_run
    from pathlib import Path

    shots = Path(__file__).resolve().parent.parent / "test-output"
    shots.mkdir(exist_ok=True)
    browser = _chrome()
    try:
        browser.get((out / "report.html").resolve().as_uri())
        widths = browser.execute_script(
            "return Array.from(document.images).map(i => i.complete ? i.naturalWidth : 0)"
        )
        assert len(widths) == len(SHOWN) and all(w > 0 for w in widths), widths
        n_tables = browser.execute_script("return document.querySelectorAll('table').length")
        assert n_tables >= 8
        # at 1000 px the page does not scroll sideways: every table fits
        scroll, client = browser.execute_script(
            "const d = document.documentElement; return [d.scrollWidth, d.clientWidth]"
        )
        assert scroll <= client, (scroll, client)
        wide = browser.execute_script(
            "const w = document.body.clientWidth; return Array.from(document.querySelectorAll("
            "'table')).filter(t => t.getBoundingClientRect().width > w).length"
        )
        assert wide == 0
        first = browser.execute_script("return document.querySelector('h2').innerText")
        assert first.startswith("Scorecard:")
        text = browser.execute_script("return document.body.innerText")
        assert "table3_handling_accuracy" in text and "96.4" in text
        errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
        assert errors == [], errors
        assert browser.save_screenshot(str(shots / "report.png"))
    finally:
        browser.quit()
    assert (shots / "report.png").stat().st_size > 10_000
