"""What a run says of the trials it did not run again (shared or resumed), and its progress lines.

Cheap: the ~1 s handling trials of ``short_trial`` (metrics only, one worker), or a pose out
of reach (an IK error at once); the progress printer on synthetic updates.
"""

import io
import json
import re

from rich.console import Console

from dualarm.cli._output import ProgressLines, stage_bars
from dualarm.cli.reproduce import stage_lines
from dualarm.cli.sweep import sweep_main
from dualarm.scenario import load_scenario
from dualarm.trials.engine import Backend, Trial, TrialOptions, open_store, run_trials
from short_trial import PICK, SHORT

ANSI = re.compile(r"\x1b\[")
SCENARIO = "paper-vibration"
FAR = [PICK, [3.0, 0.0, 0.9, 0.0, 0.0, 0.0]]  # out of reach: the trial fails in its IK


def _trials(seeds):
    scn = load_scenario(SCENARIO).with_overrides(SHORT)
    return [Trial.for_scenario("pid", seed, scn, dict(SHORT), SCENARIO) for seed in seeds]


def _stages(out_dir):
    """Two stages into one store, as ``dualarm reproduce`` runs them: seeds 0-1, then 1-2."""
    scenarios = {SCENARIO: load_scenario(SCENARIO)}
    local, options = Backend("local", workers=1), TrialOptions(timeseries=False)
    first, second = _trials((0, 1)), _trials((1, 2))
    with open_store(out_dir) as (store, _):
        return {
            "stage A": run_trials(store, first, scenarios, local, options),
            "stage B": run_trials(store, second, scenarios, local, options),
        }


def test_a_trial_two_stages_share_is_shared_and_a_rerun_resumes(tmp_path):
    fresh = _stages(tmp_path)
    a, b = fresh["stage A"], fresh["stage B"]
    assert (a.n_run, a.n_skipped, a.n_shared, a.n_resumed) == (2, 0, 0, 0)
    # seed 1 is stage A's trial too (the same id): the store ran it once, in stage A
    assert (b.n_run, b.n_skipped, b.n_shared, b.n_resumed) == (1, 1, 1, 0)
    assert b.shared_ids == {_trials((1,))[0].trial_id} <= a.ran_ids
    assert stage_lines(fresh) == [
        "stage A: 2 run, 0 failed, 0 retried",
        "stage B: 1 run, 1 shared with stage A, 0 failed, 0 retried",
    ]
    # a second run into the same folder: every trial finished in the first one (resumed),
    # none shared (this run ran none)
    again = _stages(tmp_path)
    a, b = again["stage A"], again["stage B"]
    assert (a.n_run, a.n_shared, a.n_resumed) == (0, 0, 2)
    assert (b.n_run, b.n_shared, b.n_resumed) == (0, 0, 2)
    assert stage_lines(again) == [
        "stage A: 0 run, 2 finished in an earlier run (resumed), 0 failed, 0 retried",
        "stage B: 0 run, 2 finished in an earlier run (resumed), 0 failed, 0 retried",
    ]


def test_shared_trials_name_every_stage_that_ran_them(tmp_path):
    scenarios = {SCENARIO: load_scenario(SCENARIO)}
    local, options = Backend("local", workers=1), TrialOptions(timeseries=False)
    t0, t1, t2 = _trials((0, 1, 2))
    with open_store(tmp_path) as (store, _):
        runs = {
            "A": run_trials(store, [t0], scenarios, local, options),
            "B": run_trials(store, [t1], scenarios, local, options),
            "C": run_trials(store, [t0, t1, t2], scenarios, local, options),
        }
    assert stage_lines(runs)[2] == (
        "C: 1 run, 2 shared with earlier stages (A 1, B 1), 0 failed, 0 retried"
    )


def _far_sweep(path):
    """A sweep of 2 trials (seeds 0, 1) that fail at once: their pose is out of reach."""
    base = {k: v for k, v in SHORT.items() if k != "task.waypoints"}
    lines = ['name = "far"', f'scenario = "{SCENARIO}"', 'controllers = ["pid"]', "seeds = 2"]
    lines += ["[base]", *(f'"{k}" = {json.dumps(v)}' for k, v in base.items())]
    lines += ["[grid]", f'"task.waypoints" = [{json.dumps(FAR)}]']
    path.write_text("\n".join(lines) + "\n")
    return path


def _feed(update, total, failed_every=0):
    for done in range(total + 1):
        update("E4 trials", done, total, done // failed_every if failed_every else 0)


def test_without_a_terminal_progress_is_a_line_per_tenth():
    buffer = io.StringIO()
    out = Console(file=buffer, force_terminal=False, width=80)
    with stage_bars(out) as update:
        _feed(update, 40, failed_every=8)
    lines = buffer.getvalue().splitlines()
    assert not ANSI.search(buffer.getvalue())
    assert lines[0] == "E4 trials: start, 40 trials"
    tenths = [line for line in lines if "/40 trials" in line]
    assert len(tenths) == 10 and len(lines) == 11  # the start, then one per tenth
    assert re.fullmatch(r"E4 trials: 4/40 trials \(0 failed\), \d+ s", tenths[0])
    assert re.fullmatch(r"E4 trials: 20/40 trials \(2 failed\), \d+ s", tenths[4])
    assert re.fullmatch(r"E4 trials: end, 40/40 trials \(5 failed\), \d+ s", lines[-1])


def test_progress_lines_of_a_resumed_stage_and_without_failure_counts():
    buffer = io.StringIO()
    ticks = iter(range(100))
    lines = ProgressLines(Console(file=buffer, force_terminal=False), clock=lambda: next(ticks))
    lines("E5 trials", 36, 36, 0)  # every trial finished already: the start and the end
    lines("E5 trials", 36, 36, 0)  # nothing after the end
    lines("tune", 3, 7)  # a caller that does not count failures
    for done in range(4, 8):
        lines("tune", done, 7)
    assert buffer.getvalue().splitlines() == [
        "E5 trials: start, 36 trials, 36 of them finished before this stage",
        "E5 trials: end, 36/36 trials (0 failed), 1 s",
        "tune: start, 7 trials, 3 of them finished before this stage",
        "tune: 4/7 trials, 1 s",
        "tune: 5/7 trials, 2 s",
        "tune: 6/7 trials, 3 s",
        "tune: end, 7/7 trials, 4 s",
    ]


def test_with_a_terminal_the_progress_bar_and_no_lines():
    buffer = io.StringIO()
    out = Console(file=buffer, force_terminal=True, width=80)
    with stage_bars(out, transient=False) as update:
        _feed(update, 40, failed_every=8)
    text = buffer.getvalue()
    assert "E4 trials" in text and ANSI.search(text)  # the bar, drawn with escape codes
    assert "/40 trials" not in text and "start," not in text and "end," not in text


def test_a_sweep_logged_to_a_file_prints_progress_lines(tmp_path):
    """The sweep's progress reaches the lines with its failures (an IK error: at once)."""
    path = _far_sweep(tmp_path / "far.toml")
    buffer = io.StringIO()
    out = Console(file=buffer, force_terminal=False, width=200)
    sweep_main(path, tmp_path / "out", Backend("local", workers=1), terminal=out)
    text = buffer.getvalue()
    assert not ANSI.search(text)
    assert "trials: start, 2 trials\n" in text
    assert re.search(r"^trials: 1/2 trials \(1 failed\), \d+ s$", text, re.M)
    assert re.search(r"^trials: end, 2/2 trials \(2 failed\), \d+ s$", text, re.M)
    # a rerun: both finished already, failed ones counted from their records
    buffer.truncate(0)
    buffer.seek(0)
    sweep_main(path, tmp_path / "out", Backend("local", workers=1), terminal=out)
    text = buffer.getvalue()
    assert "trials: start, 2 trials, 2 of them finished before this stage\n" in text
    assert re.search(r"^trials: end, 2/2 trials \(2 failed\), \d+ s$", text, re.M)
