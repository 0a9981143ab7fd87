import io
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import pytest
from rich.console import Console
from typer.testing import CliRunner

import dualarm.trials as trials
from dualarm.cli import app
from dualarm.cli.sweep import sweep_main
from dualarm.config import SCENARIO_DIR
from dualarm.errors import ConfigError
from dualarm.scenario import load_scenario
from dualarm.sim.result import TIMESERIES_FILE, SimResult
from dualarm.trials.engine import Backend, Trial, TrialOptions, open_store, run_trials
from dualarm.trials.store import TrialRecord, TrialStore, load_results
from dualarm.trials.sweep import run_sweep
from dualarm.trials.sweep_spec import Sweep
from short_trial import PICK, SHORT

FAR = [PICK, [3.0, 0.0, 0.9, 0.0, 0.0, 0.0]]  # 2 m beyond the arms' reach
AMPLITUDE = "disturbance.vibration.amplitude_mps2"
WALL_CLOCK = {"control_compute_us_p50", "control_compute_us_p99"}
MY_NAMES = (
    "Sweep",
    "SweepSummary",
    "Trial",
    "TrialRecord",
    "TrialStore",
    "load_results",
    "run_sweep",
    "run_trial",
    "run_trials",
    "Backend",
)


def toml_text(data):
    """A sweep table as TOML (json.dumps renders these values as valid TOML)."""
    lines = [f"{k} = {json.dumps(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for table, items in data.items():
        if isinstance(items, dict):
            lines.append(f"[{table}]")
            lines += [f"{json.dumps(k)} = {json.dumps(v)}" for k, v in items.items()]
    return "\n".join(lines) + "\n"


def write_sweep(path, **fields):
    data = {
        "name": "t",
        "scenario": "paper-vibration",
        "controllers": ["pid"],
        "seeds": 1,
        "base": dict(SHORT),
        **fields,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(toml_text(data))
    return path


def test_public_names():
    for name in MY_NAMES:
        assert name in trials.__all__
        assert getattr(trials, name) is not None


# ------------------------------------------------------------------ the sweep file


def test_sweep_file_trials_and_ids(tmp_path):
    path = tmp_path / "sweeps" / "grid.toml"
    path.parent.mkdir()
    path.write_text(
        textwrap.dedent(
            """
            name = "grid"
            scenario = "../scen/mine.toml"
            controllers = ["composite", "pid"]
            seeds = 2
            [base]
            "task.dwell_s" = 0.2
            [grid]
            "disturbance.vibration.amplitude_mps2" = [0.0, 0.5, 1.0]
            [grid.disturbance.vibration]
            frequency_hz = [1.0, 5.0]
            """
        )
    )
    (tmp_path / "scen").mkdir()
    shutil.copy(SCENARIO_DIR / "paper-vibration.toml", tmp_path / "scen" / "mine.toml")
    sweep = Sweep.from_toml(path)
    assert sweep.scenario == str((tmp_path / "scen" / "mine.toml").resolve())
    assert sweep.seeds == (0, 1)
    assert list(sweep.grid) == [AMPLITUDE, "disturbance.vibration.frequency_hz"]
    trials = sweep.trials()
    assert len(trials) == 3 * 2 * 2 * 2
    assert len({t.trial_id for t in trials}) == len(trials)
    first = trials[0]
    assert first.trial_id.startswith("composite-s0-")
    assert first.overrides == {
        "task.dwell_s": 0.2,
        AMPLITUDE: 0.0,
        "disturbance.vibration.frequency_hz": 1.0,
    }
    assert sweep.scenario_for(first).disturbance.vibration.frequency_hz == 1.0
    # content-derived ids: the same on a reread, with the grid keys reordered, with ints for
    # floats, and with the scenario given by its shipped name
    assert [t.trial_id for t in Sweep.from_toml(path).trials()] == [t.trial_id for t in trials]
    other = Sweep.from_dict(
        {
            "scenario": "paper-vibration",
            "controllers": ["pid", "composite"],
            "seeds": [1, 0],
            "base": {"task": {"dwell_s": 0.2}},
            "grid": {"disturbance.vibration.frequency_hz": [5, 1], AMPLITUDE: [1, 0.5, 0]},
        }
    )
    assert {t.trial_id for t in other.trials()} == {t.trial_id for t in trials}


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"repeats": 3}, r"grid\.toml: unknown field 'repeats'; valid fields: name, description"),
        ({"controllers": ["pid", "lqr"]}, r"unknown controller 'lqr'; valid: pid, "),
        ({"controllers": "pid"}, r"controllers must be a non-empty list"),
        ({"controllers": ["pid", "pid"]}, r"controllers: repeated 'pid'"),
        ({"seeds": 0}, r"seeds = 0: a count of seeds must be >= 1"),
        ({"seeds": [0, -1]}, r"seeds must be a count N >= 1 .* got \[0, -1\]"),
        ({"seeds": [1, 1]}, r"seeds: repeated 1"),
        (
            {"scenario": "paper-nope"},
            r"unknown scenario 'paper-nope'; shipped: auto-handling, baxter-free-tracking",
        ),
        ({"scenario": "nothere/s.toml"}, r"scenario: file not found"),
        (
            {"grid": {AMPLITUDE: 0.5}},
            r"\[grid\] 'disturbance.vibration.amplitude_mps2': must be a non-empty list",
        ),
        ({"grid": {AMPLITUDE: []}}, r"must be a non-empty list"),
        ({"grid": {AMPLITUDE: [0.5, 0.5]}}, r"value 0.5 appears more than once"),
        (
            {"grid": {"task.dwell": [0.1, 0.2]}},
            r"\[grid\] point \(task.dwell = 0.1\): .*unknown key 'dwell'; valid keys of \[task\]: "
            r"kind, .*box_size_m",
        ),
        (
            {"grid": {AMPLITUDE: [0.5, -1.0]}},
            r"\[grid\] point \(disturbance.vibration."
            r"amplitude_mps2 = -1.0\): .*amplitude_mps2: Input "
            r"should be greater than or equal to 0",
        ),
        ({"grid": {"timing.settle_s": [0.2]}}, r"'timing.settle_s': the key is also set in"),
        ({"base": {"task.box_mass": 3.0}}, r"\[base\]: .*unknown key 'box_mass'"),
        (
            {"base": {"task.segment_duration_s": [1.0]}, "grid": {"task.waypoints": [[PICK] * 3]}},
            r"task.segment_duration_s has 1 entries; it needs one per segment",
        ),
    ],
)
def test_bad_sweep_file_names_the_field(tmp_path, fields, match):
    path = write_sweep(tmp_path / "grid.toml", **fields)
    with pytest.raises(ConfigError, match="(?s)" + match):
        Sweep.from_toml(path)


def test_bad_sweep_file_structure(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('scenario = "paper-vibration"\ncontrollers = ["pid"]]\n')
    with pytest.raises(ConfigError, match=r"broken\.toml: malformed TOML: .*line 2"):
        Sweep.from_toml(path)
    path.write_text('scenario = "paper-vibration"\n')
    with pytest.raises(ConfigError, match=r"broken\.toml: missing required field 'controllers'"):
        Sweep.from_toml(path)
    with pytest.raises(ConfigError, match="sweep file not found"):
        Sweep.from_toml(tmp_path / "absent.toml")


def test_bad_run_options(tmp_path):
    sweep = Sweep.from_toml(write_sweep(tmp_path / "s.toml"))
    with pytest.raises(ConfigError, match=r"unknown backend 'ray'; valid: local, dask"):
        run_sweep(sweep, tmp_path / "out", backend="ray")
    with pytest.raises(ConfigError, match=r"workers must be an int >= 1"):
        run_sweep(sweep, tmp_path / "out", workers=0)
    with pytest.raises(ConfigError, match=r"only used by the dask backend"):
        run_sweep(sweep, tmp_path / "out", address="tcp://localhost:8786")
    with pytest.raises(ConfigError, match=r"tcp://HOST:PORT"):
        run_sweep(sweep, tmp_path / "out", backend="dask", address="localhost")
    assert not (tmp_path / "out").exists()


def test_dask_missing_gives_install_hint(tmp_path, monkeypatch):
    sweep = Sweep.from_toml(write_sweep(tmp_path / "s.toml"))
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import now fails
    with pytest.raises(ConfigError, match=r'pip install "dualarm\[cluster\]"'):
        run_sweep(sweep, tmp_path / "out", backend="dask")


# ------------------------------------------------------------------ the store


def record(trial_id, status="ok", **kw):
    return TrialRecord(
        trial_id=trial_id,
        controller="pid",
        seed=0,
        overrides={"a.b": 1},
        status=status,
        wall_time_s=0.5,
        **kw,
    )


def test_store_commit_is_atomic_and_never_duplicates(tmp_path):
    store = TrialStore(tmp_path)
    assert store.commit(record("pid-s0-x", "error", error_type="E", error="boom"))
    assert store.record("pid-s0-x").status == "error"
    # a second writer of a finished trial discards its copy
    assert not store.commit(record("pid-s0-x", "error", error="again"))
    assert store.record("pid-s0-x").error == "boom"
    # a retry replaces an error record, never an ok one
    assert store.commit(record("pid-s0-x"), replace_error=True)
    assert store.record("pid-s0-x").status == "ok"
    assert not store.commit(record("pid-s0-x", "error"), replace_error=True)
    assert store.record("pid-s0-x").status == "ok"
    assert sorted(p.name for p in store.trials_dir.iterdir()) == ["pid-s0-x"]
    # leftovers of dead writers are cleaned; unfinished folders don't count
    (store.trials_dir / ".tmp-pid-s0-y-123-abcd").mkdir()
    (store.trials_dir / ".trash-pid-s0-z-abcd").mkdir()
    (store.trials_dir / "pid-s0-w").mkdir()
    assert store.finished_ids() == ["pid-s0-x"]
    assert store.clean_stale() == 2
    assert store.commit(record("pid-s0-w"))  # replaces the folder without trial.json
    assert store.finished_ids() == ["pid-s0-w", "pid-s0-x"]
    df = load_results(tmp_path)
    assert list(df.columns[:4]) == ["trial_id", "controller", "seed", "a.b"]
    assert list(df["trial_id"]) == ["pid-s0-w", "pid-s0-x"]


def test_store_lock_excludes_a_second_run(tmp_path):
    store = TrialStore(tmp_path)
    with store.lock():
        with pytest.raises(ConfigError, match="in use by another running sweep"):
            with store.lock():
                pass
    with store.lock():  # released
        pass


# ------------------------------------------------------------------ running


@pytest.mark.slow
def test_failure_is_recorded_and_the_sweep_goes_on(tmp_path):
    path = write_sweep(
        tmp_path / "fail.toml",
        controllers=["pid"],
        base={k: v for k, v in SHORT.items() if k != "task.waypoints"},
        grid={"task.waypoints": [SHORT["task.waypoints"], FAR]},
    )
    sweep = Sweep.from_toml(path)  # valid: the far pose only fails at run time (IK)
    out = tmp_path / "out"
    calls = []
    summary = run_sweep(sweep, out, workers=1, progress=lambda d, n: calls.append((d, n)))
    assert calls[0] == (0, 2) and calls[-1] == (2, 2)
    assert (summary.n_trials, summary.n_ok, summary.n_error, summary.n_run) == (2, 1, 1, 2)
    df = load_results(out).set_index("trial_id")
    bad = df.loc[list(summary.failed)].iloc[0]
    assert bad["status"] == "error" and bad["error_type"] == "UnreachablePose"
    assert "unreachable" in bad["error"]
    good = df[df["status"] == "ok"].iloc[0]
    assert good["tracking_error_max_rad"] > 0 and pd.isna(good["error"])
    folder = TrialStore(out).path(summary.failed[0])
    assert sorted(p.name for p in folder.iterdir()) == ["trial.json"]
    rec = json.loads((folder / "trial.json").read_text())
    assert rec["status"] == "error" and "Traceback" in rec["traceback"]
    table = summary.table
    assert list(table["n_error"]) == [0, 1]
    assert (out / "summary.csv").is_file() and (out / "plots" / "task.waypoints.png").is_file()
    # a rerun skips both; retry_failed runs the error trial again and replaces its record
    again = run_sweep(sweep, out)
    assert (again.n_run, again.n_skipped) == (0, 2)
    retried = run_sweep(sweep, out, workers=1, retry_failed=True)
    assert (retried.n_run, retried.n_error) == (1, 1)
    assert json.loads((folder / "trial.json").read_text())["finished_at"] != rec["finished_at"]
    # the CLI entry prints the table and the failures
    buffer = io.StringIO()
    sweep_main(path, out, terminal=Console(file=buffer, width=80))
    text = buffer.getvalue()
    assert "1 trial(s) failed" in text and "UnreachablePose" in text
    assert "0 run, 2 already finished, 1 ok, 1 failed" in text
    # the command: the summary is written, the last line says it failed, exit code 3
    (out / "summary.csv").unlink()
    result = CliRunner().invoke(
        app, ["sweep", str(path), "--out", str(out)], env={"COLUMNS": "400"}
    )
    assert result.exit_code == 3, result.output
    assert (out / "summary.csv").is_file()
    assert result.output.splitlines()[-1] == (
        f"failed: 1 of 2 trials ended in an error (listed above; their records are in "
        f"{out / 'trials'}); exit code 3. Fix the cause and run again with --retry-failed to "
        f"rerun them"
    )


@pytest.mark.parametrize(("n_error", "code"), [(0, 0), (2, 3)])
def test_the_sweep_command_exits_3_when_any_trial_failed(tmp_path, monkeypatch, n_error, code):
    """0: every trial ok; 3: the sweep ran to its end with failures (its summary written)."""
    out = tmp_path / "out"
    summary = SimpleNamespace(n_error=n_error, n_trials=3, out_dir=out)
    calls = []
    monkeypatch.setattr("dualarm.cli.sweep.sweep_main", lambda *args: calls.append(args) or summary)
    result = CliRunner().invoke(app, ["sweep", "s.toml", "--out", str(out)], env={"COLUMNS": "400"})
    assert len(calls) == 1 and result.exit_code == code, result.output
    if n_error:
        assert result.output == (
            f"failed: 2 of 3 trials ended in an error (listed above; their records are in "
            f"{out / 'trials'}); exit code 3. Fix the cause and run again with --retry-failed "
            f"to rerun them\n"
        )
    else:
        assert result.output == ""


def finished(trials_dir):
    """The final trial folders (not the hidden temp folders) that hold a trial.json."""
    if not trials_dir.is_dir():
        return []
    return [
        p
        for p in trials_dir.iterdir()
        if not p.name.startswith(".") and (p / "trial.json").is_file()
    ]


@pytest.mark.slow
def test_resume_after_kill_loses_nothing_and_duplicates_nothing(tmp_path):
    path = write_sweep(
        tmp_path / "resume.toml",
        controllers=["composite", "pid"],
        seeds=2,
        grid={AMPLITUDE: [0.0, 0.5, 1.0]},
    )
    sweep = Sweep.from_toml(path)
    ids = {t.trial_id for t in sweep.trials()}
    assert len(ids) == 12
    out = tmp_path / "out"
    trials_dir = out / "trials"
    code = (
        "from dualarm.trials import Sweep, run_sweep; "
        f"run_sweep(Sweep.from_toml({str(path)!r}), {str(out)!r}, workers=1)"
    )
    log = tmp_path / "stderr.txt"
    with open(log, "wb") as err:
        proc = subprocess.Popen(
            [sys.executable, "-c", code],
            start_new_session=True,
            stdout=subprocess.DEVNULL,
            stderr=err,
        )
    try:
        deadline = time.monotonic() + 120.0
        while not finished(trials_dir):
            assert proc.poll() is None, log.read_text()
            assert time.monotonic() < deadline, "no trial finished within 120 s"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its pool workers
        proc.wait()
    before = {
        p.name: ((p / "metrics.json").read_bytes(), (p / "trial.json").read_bytes())
        for p in finished(trials_dir)
    }
    assert 1 <= len(before) < 12, "the kill must land mid-sweep"
    (trials_dir / ".tmp-pid-s0-000000000000-999999-dead").mkdir()  # a dead writer's leftover
    summary = run_sweep(sweep, out, workers=2)
    assert (summary.n_skipped, summary.n_run, summary.n_ok) == (len(before), 12 - len(before), 12)
    assert summary.n_stale_cleaned >= 1
    entries = sorted(p.name for p in trials_dir.iterdir())
    assert set(entries) == ids and len(entries) == 12  # no temp folders, no extras
    for trial_id, (metrics, trial) in before.items():
        assert (trials_dir / trial_id / "metrics.json").read_bytes() == metrics
        assert (trials_dir / trial_id / "trial.json").read_bytes() == trial
    df = load_results(out)
    assert len(df) == 12 and df["trial_id"].is_unique and set(df["status"]) == {"ok"}
    assert not df.duplicated(["controller", "seed", AMPLITUDE]).any()
    assert len(summary.table) == 2 * 3 and set(summary.table["n_ok"]) == {2}


@pytest.mark.slow
def test_dask_matches_local(tmp_path):
    path = write_sweep(
        tmp_path / "d.toml", controllers=["composite", "pid"], grid={AMPLITUDE: [0.0, 1.0]}
    )
    sweep = Sweep.from_toml(path)
    local = run_sweep(sweep, tmp_path / "local", workers=2)
    dask = run_sweep(sweep, tmp_path / "dask", backend="dask", workers=2)
    assert local.n_ok == dask.n_ok == 4
    for trial in sweep.trials():
        a, b = (
            json.loads((d.out_dir / "trials" / trial.trial_id / "metrics.json").read_text())
            for d in (local, dask)
        )
        for key in WALL_CLOCK:
            a.pop(key), b.pop(key)
        assert a == b, trial.trial_id


def test_example_sweep_file_is_valid():
    example = Path(__file__).resolve().parents[1] / "examples" / "sweeps" / "vibration-grid.toml"
    sweep = Sweep.from_toml(example)
    assert sweep.name == "vibration-grid" and len(sweep.trials()) == 2 * 4 * 3 * 2


def test_a_trial_run_metrics_only_runs_again_when_its_time_series_are_wanted(tmp_path):
    """E5 stores metrics only; a stage that needs the same trial's time series reruns it."""
    scn = load_scenario("paper-vibration").with_overrides(SHORT)
    trial = Trial.for_scenario("pid", 0, scn, dict(SHORT), "paper-vibration")
    scenarios = {"paper-vibration": load_scenario("paper-vibration")}
    local = Backend("local", workers=1)
    with open_store(tmp_path) as (store, _):
        first = run_trials(store, [trial], scenarios, local, TrialOptions(timeseries=False))
        folder = store.path(trial.trial_id)
        assert first.n_run == 1 and not (folder / TIMESERIES_FILE).exists()
        metrics = store.metrics(trial.trial_id)
        # metrics only again: nothing to do
        again = run_trials(store, [trial], scenarios, local, TrialOptions(timeseries=False))
        assert (again.n_run, again.n_skipped) == (0, 1)
        wanted = run_trials(store, [trial], scenarios, local, TrialOptions())
        assert (wanted.n_run, wanted.n_skipped) == (1, 0)
        assert (folder / TIMESERIES_FILE).is_file() and store.record(trial.trial_id).status == "ok"
        res = SimResult.read(folder)
        assert res.metrics["tracking_error_max_rad"] == metrics["tracking_error_max_rad"]
        done = run_trials(store, [trial], scenarios, local, TrialOptions())
        assert (done.n_run, done.n_skipped) == (0, 1)
        assert sorted(p.name for p in store.trials_dir.iterdir()) == [trial.trial_id]
