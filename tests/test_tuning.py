"""dualarm tune: search spaces, constraints, resume after SIGKILL, failures, gains files."""

import dataclasses
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import ClassVar

import numpy as np
import optuna
import pandas as pd
import pytest
from typer.testing import CliRunner

import dualarm as da
import dualarm.tuning.spec as tuning_spec
from dualarm.cli.app import app
from dualarm.config.gains import GAINS_DIR
from dualarm.control import CONTROLLERS
from dualarm.control.base import ControllerParams, SearchRange
from dualarm.errors import ConfigError, SimulationDiverged
from dualarm.scenario import load_scenario, read_tuned
from dualarm.trials.store import TrialStore
from dualarm.tuning.protocol import (
    ProtocolResult,
    protocol_table,
    run_protocol,
    study_name,
)
from dualarm.tuning.record import (
    RECORD_COLUMNS,
    TrialPoint,
    pareto_figure,
    read_record,
    record_table,
    trial_points,
    tuning_output,
    write_record,
)
from dualarm.tuning.spec import evaluation_of, planned_samples
from dualarm.tuning.study import (
    RunOutcome,
    TuneSpec,
    count_finished,
    evaluate,
    open_study,
    pareto_front,
    run_study,
    search_space,
)
from dualarm.tuning.tuned_file import gains_output, write_best_gains

runner = CliRunner()
SRC = Path(da.__file__).resolve().parents[1]

# The cheap task: free tracking on the SDA10, the arms 0.3 rad out and the torso still, 1 s,
# 0.2 s dwells and settle (about 0.1-0.3 s of CPU a run). Its PID at 30 rad/s breaks the
# acceleration limit (4 samples), at 15 rad/s it does not; computed torque at 25 rad/s holds
# it with a mean error of 0.012 rad.
_ARM_READY = [0.8495, 1.1028, -0.4999, -1.2963, -0.913, 0.7107, 1.8235]  # either arm
_READY = [0.0, *_ARM_READY, *_ARM_READY]
_GOAL = [_READY[0]] + [x + 0.3 for x in _READY[1:]]
CHEAP = {
    "task.waypoints": ["ready", _GOAL],
    "task.segment_duration_s": [1.0],
    "task.dwell_s": 0.2,
    "timing.settle_s": 0.2,
}
SCENARIO = "sda10-free-tracking"
SET_ARGS = [
    "--set", f"task.waypoints={['ready', _GOAL]!r}".replace("'", '"'),
    "--set", "task.segment_duration_s=[1.0]",
    "--set", "task.dwell_s=0.2",
    "--set", "timing.settle_s=0.2",
]  # fmt: skip


def cheap_spec(tmp_path, controller="computed_torque", trials=8, **kw):
    kw.setdefault("storage", f"sqlite:///{tmp_path / 'tune.db'}")
    return TuneSpec(
        controller,
        (SCENARIO,),
        trials,
        1,
        kw.pop("study", controller),
        overrides={**CHEAP, **kw.pop("overrides", {})},
        **kw,
    )


def env():
    return {**os.environ, "PYTHONPATH": str(SRC)}


def trials_of(spec):
    return open_study(spec).get_trials(deepcopy=False)


# ------------------------------------------------------------------ search spaces


def test_every_controller_declares_a_valid_search_space():
    expected = {
        "pid": {"omega_n", "zeta", "t_i"},
        "computed_torque": {"omega_n", "zeta", "ki"},
        "smc": {"lam", "k", "boundary_layer"},
        "composite": {"lam", "k", "boundary_layer", "gamma"},
        "slotine_li": {"lam", "kd_omega", "gamma"},
    }
    assert set(CONTROLLERS) == set(expected)
    for name, cls in CONTROLLERS.items():
        space = cls.Params.search_space()
        assert set(space) == expected[name], name
        for key, rng in space.items():
            assert key in cls.Params.field_names()
            assert rng.low < rng.high and (not rng.log or rng.low > 0)
    # sliding mode may exceed the ~100 rad/s^2 the wrists need to hold the box
    assert CONTROLLERS["smc"].Params.search_space()["k"].high > 100.0
    assert CONTROLLERS["slotine_li"].Params.search_space()["gamma"].high >= 0.5


def test_a_malformed_search_space_is_a_config_error():
    @dataclasses.dataclass(frozen=True)
    class Bad(ControllerParams):
        SEARCH_SPACE: ClassVar[dict[str, SearchRange]] = {"gain": SearchRange(0.0, 1.0, True)}
        gain: float = 1.0

    @dataclasses.dataclass(frozen=True)
    class Unknown(ControllerParams):
        SEARCH_SPACE: ClassVar[dict[str, SearchRange]] = {"nope": SearchRange(1.0, 2.0)}

    with pytest.raises(ConfigError, match=r"Bad.SEARCH_SPACE\['gain'\].*low > 0"):
        Bad.search_space()
    with pytest.raises(ConfigError, match="'nope', which is not a parameter"):
        Unknown.search_space()


def test_search_space_less_fixed_and_unknown_parameters(tmp_path):
    spec = cheap_spec(tmp_path, "pid", overrides={"controllers.pid.zeta": 1.0})
    assert set(search_space(spec)) == {"omega_n", "t_i"}
    assert spec.fixed() == {"zeta": 1.0}
    with pytest.raises(
        ConfigError,
        match=r"'kp' of controller 'pid' has no search space; searchable: omega_n, zeta, t_i",
    ):
        cheap_spec(tmp_path, "pid", params=("omega_n", "kp"))
    with pytest.raises(ConfigError, match="both searched and fixed"):
        cheap_spec(tmp_path, "pid", params=("zeta",), overrides={"controllers.pid.zeta": 1.0})


def test_super_twisting_gains_are_searched_only_on_request(tmp_path):
    # not in the default space (a stored composite or smc study keeps its settings) ...
    assert "st_k1" not in search_space(cheap_spec(tmp_path, "composite"))
    # ... but a study may name them, with their declared ranges, k2 free of k1
    spec = cheap_spec(
        tmp_path,
        "composite",
        params=("st_k1", "st_k2"),
        overrides={"controllers.composite.switching": "super_twisting"},
    )
    space = search_space(spec)
    assert space == {
        "st_k1": SearchRange(0.5, 100.0, True),
        "st_k2": SearchRange(0.05, 2000.0, True),
    }
    with pytest.raises(ConfigError, match=r"searchable: lam, k, boundary_layer, st_k1, st_k2"):
        cheap_spec(tmp_path, "smc", params=("gamma",))


# ------------------------------------------------------------------ computed torque, integral


def _ct_torques(robot, steps, **params):
    ctrl = da.make_controller("computed_torque", robot, dt=0.001, **params)
    pose = robot.poses["ready"]
    q_d = pose.copy()
    q = pose + 0.01  # a constant error of 0.01 rad on every joint
    v = np.zeros(robot.nv)
    return [ctrl.compute(0.0, q, v, q_d, v, v) for _ in range(steps)], ctrl, q


def test_computed_torque_without_ki_is_the_plain_law_bit_for_bit(sda10):
    taus, ctrl, q = _ct_torques(sda10, 3)
    dyn = da.Dynamics(sda10)
    zero = np.zeros(sda10.nv)
    # the law before integral action, as it was written: a_d - kd (v - v_d) - kp (q - q_d)
    a_cmd = zero - 2.0 * 25.0 * (zero - zero) - 25.0**2 * (q - sda10.poses["ready"])
    expected = np.clip(dyn.rnea(q, zero, a_cmd), -ctrl.tau_max, ctrl.tau_max)
    for tau in taus:
        np.testing.assert_array_equal(tau, expected)


def test_computed_torque_integral_grows_with_the_error_and_is_clamped(sda10):
    dyn = da.Dynamics(sda10)
    m = dyn.mass_matrix(sda10.poses["ready"] + 0.01)
    (t0, t1, t2), _, _ = _ct_torques(sda10, 3, ki=1000.0, integral_limit=1e6)
    # a_cmd gains -ki * sum(e dt) per step: (t2 - t1) = M (-ki * 0.01 * dt) on every joint
    step = m @ np.full(sda10.nv, -1000.0 * 0.01 * 0.001)
    unsaturated = np.abs(t2) < np.asarray(sda10.limits.tau_max)
    np.testing.assert_allclose((t2 - t1)[unsaturated], step[unsaturated], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose((t1 - t0)[unsaturated], step[unsaturated], rtol=1e-9, atol=1e-9)
    # clamped at 0.015 rad/s^2: after the second step the integral action is at its limit
    taus, _, _ = _ct_torques(sda10, 4, ki=1000.0, integral_limit=0.015)
    np.testing.assert_allclose(taus[3], taus[2], rtol=0, atol=1e-12)
    assert not np.allclose(taus[1], taus[0])
    with pytest.raises(ConfigError, match="integral_limit must be > 0"):
        da.make_controller("computed_torque", sda10, dt=0.001, integral_limit=-1.0)
    with pytest.raises(ConfigError, match="integral_limit must be a number"):
        da.make_controller("computed_torque", sda10, dt=0.001, integral_limit="big")


# ------------------------------------------------------------------ the objective


def _run(
    errors=0.01, violations=0.0, saturation=0.0, squeeze=50.0, stop=None, peak=0.9, planned=15000.0
):
    metrics = {
        "tracking_error_mean_rad": errors,
        "accel_limit_violations": violations,
        "torque_saturation_fraction": saturation,
        "internal_force_max_n": squeeze,
        "accel_peak_ratio": peak,
    }
    return RunOutcome("s", 0, metrics, stop, 200.0, planned)


def test_evaluation_constraints_from_the_runs():
    ev = evaluation_of(
        [_run(0.01, 0, 0.002, 150.0), _run(0.03, 3, 0.02, 250.0, "acceleration", 1.7)]
    )
    assert ev.error_mean_rad == pytest.approx(0.02)
    assert ev.peak_ratio == 1.7
    # the stopped run counts as violating every joint for its whole planned length
    assert ev.constraints == pytest.approx(
        {"accel_violations": 3.0, "saturation": 0.01, "squeeze": 50.0, "safety_stop": 15000.0}
    )
    assert not ev.feasible
    ok = evaluation_of([_run(squeeze=math.nan)])  # no object: the squeeze does not apply
    assert ok.constraints["squeeze"] == 0.0 and ok.feasible
    # a trial stopped at its first run, the other run skipped, is more infeasible than any
    # trial whose runs finished, even one with violations throughout
    stopped = evaluation_of([_run(violations=2, stop="acceleration")], 1, 15000.0)
    finished = evaluation_of([_run(violations=15000), _run(violations=15000)])
    assert stopped.constraints["safety_stop"] == 30000.0 and stopped.skipped == 1

    def score(e):  # Optuna's (TPE's) infeasibility: the sum of the positive values
        return sum(v for v in e.constraints.values() if v > 0)

    assert score(stopped) > score(finished)


def test_planned_samples_are_joints_times_periods():
    scn = load_scenario(SCENARIO, overrides=CHEAP)
    # two waypoints, one 1.0 s segment (no intermediate dwell) at 1 kHz, 15 joints
    assert planned_samples({"cheap": scn}) == {"cheap": 15.0 * 1000}


def test_eight_trials_beat_the_starting_gains(tmp_path):
    spec = cheap_spec(tmp_path, "computed_torque", trials=8)
    result = run_study(spec)
    trials = trials_of(spec)
    start = trials[0]
    assert start.user_attrs["start"] and start.params == {"omega_n": 25.0, "zeta": 1.0, "ki": 1.0}
    # the study's record of the start is the objective of an independent evaluation
    again = evaluate(spec, start.params)
    assert start.value == again.error_mean_rad
    assert result.n_finished == 8 and result.best_number != 0
    assert result.best_value is not None and result.best_value < 0.5 * start.value
    assert trials[result.best_number].user_attrs["feasible"]


def test_the_constraint_is_honoured_and_an_infeasible_trial_is_never_best(tmp_path):
    spec = cheap_spec(tmp_path, "pid", trials=8)
    result = run_study(spec)
    complete = [t for t in trials_of(spec) if t.state.name == "COMPLETE"]
    feasible = [t for t in complete if t.user_attrs["feasible"]]
    infeasible = [t for t in complete if not t.user_attrs["feasible"]]
    assert feasible and infeasible
    best = trials_of(spec)[result.best_number]
    assert all(v <= 0 for v in best.constraints.values())
    assert best.value == min(t.value for t in feasible) == result.best_value
    # an infeasible trial tracks better: ignoring the constraint would have picked it
    assert min(t.value for t in infeasible) < best.value
    for t in complete:  # the constraint values are the runs' metrics
        runs = t.user_attrs["runs"]
        assert t.constraints["accel_violations"] == sum(r["accel_limit_violations"] for r in runs)
        stopped = sum(r["planned_samples"] for r in runs if r["safety_stop"] is not None)
        assert t.constraints["safety_stop"] == stopped + t.user_attrs["skipped_samples"]
        assert t.user_attrs["feasible"] == all(v <= 0 for v in t.constraints.values())


def test_multi_objective_front_is_feasible_and_non_dominated(tmp_path):
    spec = cheap_spec(tmp_path, "pid", trials=6, multi_objective=True, study="mo")
    result = run_study(spec)
    trials = {t.number: t for t in trials_of(spec) if t.state.name == "COMPLETE"}
    assert result.pareto and result.best_params is None
    front = [trials[n] for n in result.pareto]
    for t in front:
        assert t.user_attrs["feasible"] and "accel_violations" not in t.constraints
        for other in trials.values():
            if other.user_attrs["feasible"] and other.number != t.number:
                assert not (
                    other.values[0] <= t.values[0]
                    and other.values[1] <= t.values[1]
                    and other.values != t.values
                )


def test_pareto_front_known_answer():
    points = [(1.0, 5.0), (2.0, 3.0), (3.0, 4.0), (4.0, 1.0), (2.5, 3.0)]
    assert pareto_front(points) == [0, 1, 3]


# ------------------------------------------------------------------ failures


def test_a_failing_trial_is_recorded_as_fail_and_the_study_goes_on(tmp_path, monkeypatch):
    real = tuning_spec.simulate

    def diverging(scenario, controller, **kw):
        if kw["controller_params"]["omega_n"] > 30.0:
            raise SimulationDiverged("joint arm_left_joint_2_l diverged at t = 0.1 s")
        return real(scenario, controller, **kw)

    monkeypatch.setattr(tuning_spec, "simulate", diverging)
    spec = cheap_spec(tmp_path, "computed_torque", trials=6)
    result = run_study(spec)
    trials = trials_of(spec)
    failed = [t for t in trials if t.state.name == "FAIL"]
    assert failed and result.n_failed == len(failed) and result.n_finished == 6
    assert len(trials) == 6 and result.n_complete == 6 - len(failed)
    for t in failed:
        assert t.params["omega_n"] > 30.0
        assert t.user_attrs["error_type"] == "SimulationDiverged"
        assert "diverged at t = 0.1 s" in t.user_attrs["error"]


def test_an_infeasible_gain_fails_every_trial_with_its_error(tmp_path):
    spec = cheap_spec(
        tmp_path,
        "computed_torque",
        trials=3,
        overrides={"controllers.computed_torque.integral_limit": -1.0},
    )
    result = run_study(spec)
    assert (result.n_finished, result.n_failed, result.best_params) == (3, 3, None)
    for t in trials_of(spec):
        assert t.user_attrs["error_type"] == "ConfigError"
        assert "integral_limit must be > 0" in t.user_attrs["error"]
    assert write_best_gains(result, tmp_path / "x-tuned.toml") is None
    assert not (tmp_path / "x-tuned.toml").exists()


# ------------------------------------------------------------------ resume


def _tune_cmd(storage, trials, *extra):
    tune = [sys.executable, "-m", "dualarm", "tune", SCENARIO, "--controller", "pid"]
    options = ["--trials", str(trials), "--seeds", "2", "--storage", storage, "--study", "k"]
    return [*tune, *options, "--no-write", *SET_ARGS, *extra]


@pytest.mark.slow
def test_resume_after_sigkill_gives_the_exact_trial_count(tmp_path):
    storage = f"sqlite:///{tmp_path / 'kill.db'}"
    log = tmp_path / "killed.log"
    with log.open("wb") as sink:
        proc = subprocess.Popen(
            _tune_cmd(storage, 40), env=env(), cwd=tmp_path, stdout=sink, stderr=subprocess.STDOUT
        )
    states = optuna.trial.TrialState
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            time.sleep(0.05)
            assert proc.poll() is None, log.read_text()
            try:
                study = optuna.load_study(study_name="k", storage=storage)
            except KeyError:  # not created yet
                continue
            trials = study.get_trials(deepcopy=False)
            done = [t for t in trials if t.state == states.COMPLETE]
            # killed while a trial runs with its parameters drawn (not in the instant between
            # the trial's creation and its draw: that one has nothing to retry as it was)
            if len(done) >= 3 and any(t.state == states.RUNNING and t.params for t in trials):
                break
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    killed = optuna.load_study(study_name="k", storage=storage).get_trials(deepcopy=False)
    running = {t.number: t.params for t in killed if t.state == states.RUNNING}
    n_done = sum(t.state == states.COMPLETE for t in killed)
    assert running and 3 <= n_done < 40
    subprocess.run(
        _tune_cmd(storage, n_done + 3), env=env(), cwd=tmp_path, check=True, capture_output=True
    )
    study = optuna.load_study(study_name="k", storage=storage)
    trials = study.get_trials(deepcopy=False)
    assert count_finished(study) == n_done + 3
    assert not [t for t in trials if t.state in (states.RUNNING, states.WAITING)]
    for number, params in running.items():  # interrupted, not counted, retried as it was
        assert trials[number].state == states.FAIL and trials[number].user_attrs["interrupted"]
        retry = [t for t in trials if t.user_attrs.get("retry_of") == number]
        assert len(retry) == 1 and retry[0].params == params
    counted = [t for t in trials if not t.user_attrs.get("interrupted")]
    assert len(counted) == n_done + 3  # nothing duplicated: every counted trial is one trial


@pytest.mark.slow
def test_jobs_share_a_journal_storage_and_stop_at_the_count(tmp_path):
    journal = str(tmp_path / "tune.log")
    tune = ["tune", SCENARIO, "--controller", "pid", "--trials", "5", "--seeds", "1"]
    study_args = ["--storage", journal, "--study", "j"]
    result = runner.invoke(app, [*tune, *study_args, "--jobs", "2", "--no-write", *SET_ARGS])
    assert result.exit_code == 0, result.output
    study = optuna.load_study(
        study_name="j",
        storage=optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(journal)),
    )
    trials = study.get_trials(deepcopy=False)
    assert len(trials) == 5 and count_finished(study) == 5
    assert len({t.user_attrs["worker"] for t in trials}) == 2  # two processes ran them
    again = runner.invoke(app, [*tune, *study_args, "--no-write", *SET_ARGS])
    assert again.exit_code == 0 and "run now                   0" in again.output
    assert len(study.get_trials(deepcopy=False)) == 5


def test_a_rerun_with_other_settings_is_refused(tmp_path):
    run_study(cheap_spec(tmp_path, "pid", trials=1))
    with pytest.raises(ConfigError, match=r"study 'pid' .* created with other settings \(seeds"):
        run_study(dataclasses.replace(cheap_spec(tmp_path, "pid", trials=2), seeds=2))


# ------------------------------------------------------------------ bad input (CLI)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--controller", "lqr"], "unknown controller 'lqr'; valid: pid, computed_torque"),
        (
            ["--controller", "pid", "--params", "omega_n,kp"],
            "parameter 'kp' of controller 'pid' has no search space",
        ),
        (
            ["--controller", "pid", "--storage", "sqlite:////no/such/folder/tune.db"],
            "cannot open the storage 'sqlite:////no/such/folder/tune.db'",
        ),
        (
            ["--controller", "pid", "--storage", "/no/such/folder/tune.log"],
            "the journal file's folder '/no/such/folder' does not exist",
        ),
        (["--controller", "pid", "--storage", "tune.db"], "neither an RDB URL"),
        (["--controller", "pid", "--trials", "0"], "trials must be an integer >= 1, got 0"),
        (["--controller", "pid", "--sampler", "grid"], "unknown sampler 'grid'; valid: tpe, cmaes"),
    ],
)
def test_bad_input_is_a_clear_error(tmp_path, args, message):
    cli = ["tune", SCENARIO, "--storage", f"sqlite:///{tmp_path / 'b.db'}", *args, "--no-write"]
    result = runner.invoke(app, cli)
    assert result.exit_code == 2, result.output
    flat = " ".join(result.output.split())
    assert "error:" in flat and message in flat, flat
    assert "Traceback" not in result.output


# ------------------------------------------------------------------ gains files


def test_best_gains_go_to_the_tuned_file_that_scenarios_then_use(tmp_path):
    spec = cheap_spec(tmp_path, "computed_torque", trials=4, study="g")
    result = run_study(spec)
    gains = tmp_path / "robots" / "mine-gains.toml"
    gains.parent.mkdir()
    shutil.copy(GAINS_DIR / "sda10-gains.toml", gains)
    hand = gains.read_bytes()
    path = write_best_gains(result, gains.parent / "mine-tuned.toml")
    assert path == gains.parent / "mine-tuned.toml"
    assert gains.read_bytes() == hand  # the commented gains file is not rewritten
    tuned = read_tuned(path)
    assert tuned.controllers["computed_torque"] == result.best_params
    prov = tuned.provenance["computed_torque"]
    assert prov["study"] == "g" and prov["budget_trials"] == 4
    assert prov["scenarios"] == [SCENARIO] and prov["seeds"] == [0]
    assert prov["sampler"] == "tpe" and prov["optuna"] == optuna.__version__
    assert prov["objective_value"] == result.best_value and prov["dualarm_commit"]
    scenario = tmp_path / "mine.toml"
    scenario.write_text(
        f'extends = "{SCENARIO}"\nname = "mine"\ngains = "robots/mine-gains.toml"\n'
    )
    scn = load_scenario(scenario)
    params = scn.controller_params("computed_torque")
    assert {k: params[k] for k in result.best_params} == result.best_params
    assert scn.controller_params("pid") == load_scenario(SCENARIO).controller_params("pid")
    # a second study's table joins the file; the first stays
    pid = run_study(cheap_spec(tmp_path, "pid", trials=4, study="p"))
    write_best_gains(pid, path, variant="PID, my variant")
    again = read_tuned(path)
    assert again.controllers["computed_torque"] == result.best_params
    assert again.variants["PID, my variant"].params == pid.best_params
    assert again.provenance["PID, my variant"]["study"] == "p"
    # the report states which gains run, and how they were tuned
    stated = gains_output("mine", gains.parent)
    assert (
        "The gains are tuned (mine-tuned.toml: computed_torque, PID, my variant)"
        in (stated.notes[0])
    )
    assert list(stated.tables["gains"]["study"]) == ["g", "p"]
    assert "No tuned gains ship for the other" in gains_output("other", gains.parent).notes[0]


# ------------------------------------------------------------------ protocol and figure


@pytest.mark.slow
def test_protocol_on_a_cheap_task_writes_the_median_study_and_draws_the_front(tmp_path):
    storage = f"sqlite:///{tmp_path / 'p.db'}"
    out = run_protocol(
        storage,
        study_seeds=(0, 1, 2),
        trials=2,
        seeds=1,
        scenarios=(SCENARIO,),
        overrides=CHEAP,
        variants=("computed torque",),
        gains_out=tmp_path / "sda10-tuned.toml",
    )
    # the record: one row per finished trial, written beside the tuned file
    assert out.record_file == tmp_path / "sda10-protocol.csv"
    assert len(out.record) == 6 and list(out.record.columns) == list(RECORD_COLUMNS)
    shipped_record = read_record(out.record_file)
    pd.testing.assert_frame_equal(shipped_record, out.record)
    for row in out.record.itertuples():
        spec = next(r for _, r in out.studies if r.spec.study == row.study).spec
        trial = trials_of(spec)[row.number]
        assert row.error_mean_rad == trial.value
        assert row.violations == trial.user_attrs["constraints"][0]
        assert json.loads(row.params) == trial.params
    assert [s.spec.study for _, s in out.studies] == [
        study_name("computed torque", k) for k in range(3)
    ]
    assert (
        study_name("composite, fuzzy model (paper)", 1) == "protocol-composite-fuzzy-model-paper-s1"
    )
    table = protocol_table(out)
    bests = sorted(s.best_value for _, s in out.studies)
    row = table.iloc[0]
    assert row["trials"] == 6 and row["best_error_median_rad"] == bests[1]
    assert (row["best_error_min_rad"], row["best_error_max_rad"]) == (bests[0], bests[-1])
    shipped = next(s for _, s in out.studies if s.best_value == bests[1])
    assert out.shipped["computed torque"] == shipped.spec.study
    tuned = read_tuned(tmp_path / "sda10-tuned.toml")
    assert tuned.controllers["computed_torque"] == shipped.best_params
    assert row["compute_s"] > 0 and row["shipped_study"] == shipped.spec.study
    points = trial_points(out.studies[0][1].spec)
    assert len(points) == 2
    for point in points:
        trial = trials_of(out.studies[0][1].spec)[point.number]
        assert point.stopped == any(r["safety_stop"] for r in trial.user_attrs["runs"])
        assert point.error_mean_rad == trial.value
    fig = pareto_figure({"computed torque": points})
    ax = fig.axes[0]
    drawn = sum(len(c.get_offsets()) for c in ax.collections)
    assert drawn == 2 and ax.get_xlabel().startswith("peak executed |a| / a_max")
    # the report's section, from the record alone: the table, the figure and the compute
    section = tuning_output(shipped_record, "a test")
    parts = section.tables
    joined = parts["tuning"].merge(parts["tuning_nearest"], on="variant")
    assert joined.equals(table[list(joined.columns)]) and set(joined.columns) == set(table.columns)
    assert "tuning_pareto" in section.figures
    assert section.summary["tuning_compute_s"] == row["compute_s"]


def _record(rows):
    base = {
        "study_seed": 0,
        "state": "COMPLETE",
        "stopped": False,
        "trial_s": 2.0,
        "commit": "c0ffee",
        "params": "{}",
    }
    return pd.DataFrame([{**base, **r} for r in rows], columns=list(RECORD_COLUMNS))


def test_record_table_counts_by_hand_and_never_calls_an_infeasible_trial_best(tmp_path):
    # variant A: study a0 best feasible 2e-4, a1 best 1e-4, a2 best 3e-4 -> median a0 (2e-4);
    # variant B: nothing feasible; of the trials that ran to the end, the fewest violations
    # is 3 (error 5e-4), a stopped trial with 1 violation does not count; one failed trial
    rows = [
        {"variant": "A", "study": "a0", "number": 0, "error_mean_rad": 2e-4, "peak_ratio": 0.9,
         "violations": 0.0, "feasible": True},
        {"variant": "A", "study": "a0", "number": 1, "error_mean_rad": 1e-5, "peak_ratio": 1.3,
         "violations": 7.0, "feasible": False},
        {"variant": "A", "study": "a1", "number": 0, "error_mean_rad": 1e-4, "peak_ratio": 0.95,
         "violations": 0.0, "feasible": True},
        {"variant": "A", "study": "a2", "number": 0, "error_mean_rad": 3e-4, "peak_ratio": 0.8,
         "violations": 0.0, "feasible": True},
        {"variant": "B", "study": "b0", "number": 0, "error_mean_rad": 5e-4, "peak_ratio": 1.1,
         "violations": 3.0, "feasible": False},
        {"variant": "B", "study": "b0", "number": 1, "error_mean_rad": 4e-4, "peak_ratio": 1.2,
         "violations": 9.0, "feasible": False},
        {"variant": "B", "study": "b0", "number": 2, "error_mean_rad": 1e-6, "peak_ratio": 2.0,
         "violations": 1.0, "feasible": False, "stopped": True},
        {"variant": "B", "study": "b0", "number": 3, "state": "FAIL", "error_mean_rad": np.nan,
         "peak_ratio": np.nan, "violations": np.nan, "feasible": False},
    ]  # fmt: skip
    record = _record(rows)
    path = write_record(record, tmp_path / "r.csv")
    table = record_table(read_record(path)).set_index("variant")
    a, b = table.loc["A"], table.loc["B"]
    assert (a["studies"], a["trials"], a["feasible"], a["ran_to_end"]) == (3, 4, 3, 4)
    assert (a["best_error_median_rad"], a["best_error_min_rad"]) == (2e-4, 1e-4)
    assert a["best_error_max_rad"] == 3e-4 and a["shipped_study"] == "a0"
    assert (a["fewest_violations"], a["its_error_mean_rad"]) == (0.0, 1e-4)
    assert (b["trials"], b["failed"], b["feasible"], b["ran_to_end"]) == (4, 1, 0, 2)
    assert b["shipped_study"] == "none feasible" and np.isnan(b["best_error_median_rad"])
    closest = (b["fewest_violations"], b["its_error_mean_rad"], b["its_peak_ratio"])
    assert closest == (3.0, 5e-4, 1.1)
    assert a["compute_s"] == 8.0 and b["compute_s"] == 8.0
    # the untuned start: trial 0 of the variant's first study
    assert (a["start_violations"], a["start_error_mean_rad"], a["start_stopped"]) == (
        0.0,
        2e-4,
        False,
    )
    assert (b["start_violations"], b["start_error_mean_rad"]) == (3.0, 5e-4)
    section = tuning_output(read_record(path), "a test")
    assert "none feasible" not in section.notes[0] and "for: B." in section.notes[1]
    assert "commit c0ffee" in section.notes[0]


def test_read_record_rejects_a_missing_file_or_column(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        read_record(tmp_path / "none.csv")
    (tmp_path / "bad.csv").write_text("variant,study\nA,a0\n")
    with pytest.raises(ConfigError, match="lacks the columns study_seed"):
        read_record(tmp_path / "bad.csv")


def test_reproduce_retune_runs_the_protocol_first_and_reports_it(tmp_path, monkeypatch):
    import dualarm.cli.reproduce as cli_reproduce

    seen = {}
    protocol = ProtocolResult([])

    def fake_protocol(storage, jobs=None, progress=None):
        seen["storage"], seen["jobs"] = storage, jobs
        return protocol

    def fake_experiments(**kw):
        seen["tuning"] = kw["tuning"]
        raise ConfigError("stopped after the tuning")

    monkeypatch.setattr(cli_reproduce, "run_protocol", fake_protocol)
    monkeypatch.setattr(cli_reproduce, "run_paper_experiments", fake_experiments)
    out = tmp_path / "rep"
    result = runner.invoke(app, ["reproduce", "--retune", "--out", str(out), "--jobs", "2"])
    assert result.exit_code == 2 and "stopped after the tuning" in result.output
    assert seen == {"storage": f"sqlite:///{out / 'tuning.db'}", "jobs": 2, "tuning": protocol}
    seen.clear()
    runner.invoke(app, ["reproduce", "--out", str(out)])
    assert seen == {"tuning": None}  # without --retune: no tuning, the shipped gains


@pytest.mark.slow
def test_dask_backend_runs_trials_on_the_engine(tmp_path):
    store = tmp_path / "sims"
    tune = ["tune", SCENARIO, "--controller", "pid", "--trials", "3", "--seeds", "1"]
    study_args = ["--storage", f"sqlite:///{tmp_path / 'd.db'}", "--study", "d"]
    engine = ["--backend", "dask", "--jobs", "2", "--store", str(store)]
    cli = [*tune, *study_args, *engine, "--no-write", *SET_ARGS]
    result = runner.invoke(app, cli)
    assert result.exit_code == 0, result.output
    study = optuna.load_study(study_name="d", storage=f"sqlite:///{tmp_path / 'd.db'}")
    trials = study.get_trials(deepcopy=False)
    assert count_finished(study) == 3 and len(trials) == 3
    records = TrialStore(store).records()
    # every complete trial's runs are engine records, with the trial's gains as overrides
    for t in trials:
        mine = {f"controllers.pid.{k}": v for k, v in t.params.items()}
        ids = [r.trial_id for r in records if r.overrides == mine]
        assert len(ids) == 1, t.params
        metrics = TrialStore(store).metrics(ids[0])
        assert t.value == metrics["tracking_error_mean_rad"]


def test_pareto_figure_marks_feasible_infeasible_and_stopped_trials():
    pts = [
        TrialPoint(0, 1e-3, 0.9, True),
        TrialPoint(1, 5e-4, 1.2, False),
        TrialPoint(2, 2e-3, 0.95, True),
        TrialPoint(3, 1e-5, 3.0, False, stopped=True),
        TrialPoint(4, 2e-4, 2.0, False),
    ]
    ax = pareto_figure({"PID": pts, "empty": []}).axes[0]
    drawn = {c.get_label(): len(c.get_offsets()) for c in ax.collections}
    assert drawn == {"PID (feasible)": 2, "PID (infeasible)": 2, "PID (stopped)": 1}
    (front,) = [line for line in ax.get_lines() if line.get_label() != "$a_{max}$"]
    # the front of the trials that ran to the end: (0.9, 1e-3), (1.2, 5e-4), (2.0, 2e-4)
    assert list(front.get_xdata()) == [0.9, 1.2, 2.0]
    assert list(front.get_ydata()) == [1e-3, 5e-4, 2e-4]


def test_ctrl_c_interrupts_a_trial_that_is_retried_not_counted(tmp_path, monkeypatch):
    real = tuning_spec.simulate
    calls = []

    def interrupted(scenario, controller, **kw):
        calls.append(kw["controller_params"])
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(scenario, controller, **kw)

    monkeypatch.setattr(tuning_spec, "simulate", interrupted)
    spec = cheap_spec(tmp_path, "pid", trials=4)
    with pytest.raises(KeyboardInterrupt):
        run_study(spec)
    (stopped,) = [t for t in trials_of(spec) if t.state.name == "FAIL"]
    assert stopped.number == 2 and stopped.user_attrs["interrupted"]
    result = run_study(spec)
    trials = trials_of(spec)
    assert result.n_finished == 4 == count_finished(open_study(spec)) and len(trials) == 5
    (retry,) = [t for t in trials if t.user_attrs.get("retry_of") == 2]
    assert retry.state.name == "COMPLETE" and retry.params == stopped.params == calls[2]


def test_reproduce_shows_the_shipped_record_or_the_retune_it_just_ran(tmp_path):
    from dualarm.reproduce import tuning_section_of

    shipped = tmp_path / "sda10-protocol.csv"
    assert tuning_section_of(None, shipped) is None  # nothing ships: no section
    row = {
        "variant": "PID",
        "study": "p0",
        "number": 0,
        "error_mean_rad": 1e-3,
        "peak_ratio": 2.0,
        "violations": 9.0,
        "feasible": False,
    }
    record = _record([row])
    write_record(record, shipped)
    section = tuning_section_of(None, shipped)
    assert section is not None and "the shipped record sda10-protocol.csv" in section.notes[0]
    assert section.tables["tuning"]["shipped_study"].tolist() == ["none feasible"]
    fresh = ProtocolResult([], record=record, record_file=tmp_path / "x-protocol.csv")
    section = tuning_section_of(fresh, shipped)  # a --retune run wins over the shipped record
    assert section is not None and "run with --retune, record x-protocol.csv" in section.notes[0]


def test_the_shipped_protocol_record_is_complete_and_reruns_exactly():
    from dualarm.tuning.protocol import (
        PROTOCOL_STUDY_SEEDS,
        PROTOCOL_TRIALS,
        PROTOCOL_VARIANTS,
        protocol_specs,
    )
    from dualarm.tuning.record import default_record_file

    record = read_record(default_record_file("sda10"))
    # every variant x study seed, each with exactly the protocol's budget of finished trials
    counts = record.groupby(["variant", "study_seed"]).size()
    assert len(counts) == len(PROTOCOL_VARIANTS) * len(PROTOCOL_STUDY_SEEDS)
    assert (counts == PROTOCOL_TRIALS).all()
    specs = {(label, s.sampler_seed): s for label, s in protocol_specs("sqlite:///unused.db")}
    assert set(zip(record["variant"], record["study"], strict=True)) == {
        (label, s.study) for (label, _), s in specs.items()
    }
    # trial numbers are unique per study (an interrupted trial, queued again under a new
    # number, is not in the record: a study may skip a number)
    assert not record.duplicated(["study", "number"]).any()
    # trial 0 of every study is the shipped gains, the same in each study of a variant
    starts = record[record["number"] == 0].groupby("variant")["params"].nunique()
    assert (starts == 1).all()
    # two stored trials rerun at this commit give the stored measures (each stops at the lift
    # within its first run: cheap). The count is exact; the two floats agree to 1e-8 relative:
    # the record was written on a machine with another OpenBLAS kernel, and a kernel's last
    # digits reach these measures at 4e-11 relative (measured: Haswell against the native
    # AVX-512 kernel), where any change of the controller, the plant or the scenario moves them
    # by more than 1e-6
    for variant, seed, number in (("PID", 0, 3), ("computed torque", 1, 10)):
        row = record[
            (record["variant"] == variant)
            & (record["study_seed"] == seed)
            & (record["number"] == number)
        ].iloc[0]
        ev = evaluate(specs[(variant, seed)], json.loads(row["params"]))
        assert ev.error_mean_rad == pytest.approx(row["error_mean_rad"], rel=1e-8)
        assert ev.constraints["accel_violations"] == row["violations"]
        assert ev.peak_ratio == pytest.approx(row["peak_ratio"], rel=1e-8)
