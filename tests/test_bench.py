"""The benchmark suite runs and reports every section; no timing is asserted."""

import importlib.util
import json
import math

import numpy as np
import pytest
from rich.console import Console

import dualarm as da
from dualarm import bench
from dualarm.bench import suite
from dualarm.bench.simulation import StepProbe
from dualarm.cli.bench import bench_main

SECTIONS = ("machine", "controllers", "planner", "simulation", "sweep", "env", "ratios", "targets")


@pytest.fixture(scope="module")
def results():
    seen = []
    out = bench.run_benchmarks(quick=True, progress=seen.append)
    assert seen == ["controllers", "planner", "simulation", "sweep", "env"] == list(bench.SECTIONS)
    return out


def _positive(value):
    return isinstance(value, (int, float)) and math.isfinite(value) and value > 0


def test_every_section_is_there_and_json_safe(results):
    for key in SECTIONS:
        assert key in results
    assert results["quick"] is True
    json.dumps(results, allow_nan=False)


def test_machine_is_recorded(results):
    machine = results["machine"]
    assert machine["cpu_count"] >= 1 and machine["python"] and machine["numpy"]
    assert machine["mujoco"] and machine["pinocchio"]
    assert machine["platform"]


def test_controllers_have_times_and_rnea_ratios(results):
    rows = results["controllers"]["rows"]
    assert rows[0]["case"] == "pinocchio.rnea" and rows[0]["ratio_to_rnea"] == 1.0
    cases = {row["case"] for row in rows}
    assert {"pid (nominal)", "composite (nominal)"} <= cases
    for row in rows:
        for key in ("median_us", "p99_us", "cpu_mean_us", "ratio_to_rnea"):
            assert _positive(row[key]), key
        assert row["p99_us"] >= row["median_us"]


def test_planner_has_times_and_the_ruckig_ratio(results):
    planner = results["planner"]
    assert _positive(planner[bench.PLAN_CASE]["median_us"])
    assert _positive(planner["Trajectory.sample (20000 times x 15 joints)"]["median_us"])
    for case, row in planner.items():
        assert all(_positive(v) for v in row.values()), case
    if importlib.util.find_spec("ruckig") is not None:
        assert _positive(planner[bench.RUCKIG_CASE]["median_us"])
        assert _positive(planner[bench.RUCKIG_RATIO]["ratio"])


def test_simulation_has_rtf_and_the_mj_step_ratio(results):
    sim = results["simulation"]
    assert _positive(sim["mj_step"]["median_us"]) and sim["substeps"] == 2
    assert _positive(sim["mj_step"]["cpu_mean_us"])
    assert len(sim["rows"]) == 2
    assert [row["case"] for row in sim["rows"]] == ["pid (nominal)", "composite (nominal)"]
    for row in sim["rows"]:
        for key in (
            "rtf",
            "rtf_end_to_end",
            "step_us",
            "step_mean_us",
            "step_p99_us",
            "ratio_to_physics_and_control",
            "ratio_to_mj_step",
            "cpu_step_us",
            "cpu_ratio_to_physics_and_control",
            "run_s",
            "controller_median_us",
            "mj_step_adjacent_median_us",
            "wall_s",
        ):
            assert _positive(row[key]), key
        assert row["completed"]
        # a control step holds two physics steps and the controller call
        assert row["step_us"] > sim["mj_step"]["median_us"]
        assert row["step_us"] > row["controller_median_us"]
        assert _positive(row["physics_replay_us"]) and _positive(row["physics_replay_cpu_us"])


@pytest.mark.parametrize("scenario", ["paper-nominal", "paper-vibration"])
def test_the_physics_baseline_replays_the_runs_own_motion(scenario):
    # the baseline must be the run's physics: the same states, step for step (vibration too)
    scn = da.load_scenario(scenario)
    scn = scn.with_overrides(bench.tiny_run_overrides(scn))
    probe = StepProbe()
    res = da.simulate(scn, "pid", seed=0, hooks=[probe])
    n_sub = scn.timing.substeps
    times, cpu_us, end = probe.replay(res.tau[1:], n_sub)
    assert len(times) == len(res.t) - 1 and _positive(cpu_us)
    qadr = [probe.model.joint(name).qposadr[0] for name in res.joint_names]
    np.testing.assert_array_equal(end.qpos[qadr], res.q[-1])
    # the copy it starts from is left as it was: a second replay gives the same end state
    np.testing.assert_array_equal(probe.replay(res.tau[1:], n_sub)[2].qpos, end.qpos)


def test_sweep_has_throughput_for_one_and_two_workers(results):
    rows = results["sweep"]["rows"]
    assert [r["workers"] for r in rows] == [1, 2]
    assert rows[0]["ratio_to_1_worker"] == 1.0
    for row in rows:
        assert row["trials"] == 2
        for key in ("trials_per_s", "pool_s", "wall_s", "mean_trial_s", "ratio_to_1_worker"):
            assert _positive(row[key]), key


def test_env_has_steps_per_second_against_the_plain_loop_and_per_process(results):
    env = results["env"]
    rows = {r["case"]: r for r in env["rows"]}
    assert list(rows) == ["plain loop (run)", "env, zero action", "env, random residual"]
    assert rows["plain loop (run)"]["ratio_to_plain"] == 1.0
    for row in rows.values():
        for key in ("control_steps_per_s", "cpu_control_steps_per_s", "ratio_to_plain"):
            assert _positive(row[key]), key
    for case in ("env, zero action", "env, random residual"):  # env steps = control / repeat
        row = rows[case]
        assert row["env_steps_per_s"] * env["action_repeat"] == pytest.approx(
            row["control_steps_per_s"]
        )
    assert [r["workers"] for r in env["vector"]] == [1, 2]
    assert env["vector"][0]["ratio_to_first"] == 1.0
    assert all(_positive(r["env_steps_per_s"]) for r in env["vector"])
    targets = {t["target"]: t for t in results["targets"]}
    assert isinstance(targets["env 2-process / 1-process steps/s"]["met"], bool)


def test_ratios_and_targets(results):
    ratios = results["ratios"]
    assert any(k.startswith("controller composite") for k in ratios)
    assert any(k.startswith("control step") for k in ratios)
    assert "real-time factor composite (nominal), end to end" in ratios
    assert "sweep 2-worker / 1-worker" in ratios
    assert all(_positive(v) for v in ratios.values())
    targets = {t["target"]: t for t in results["targets"]}
    assert set(targets) == {t[0] for t in bench.TARGETS}
    assert targets["composite (fuzzy) median"]["met"] is None  # quick: no fuzzy fit
    assert isinstance(targets["composite (nominal) median"]["met"], bool)
    for case in ("pid (nominal)", "composite (nominal)"):
        assert isinstance(targets[f"{case} step / (physics + control)"]["met"], bool)


def test_bench_main_prints_the_tables_and_writes_json(results, tmp_path, monkeypatch):
    monkeypatch.setattr(suite, "run_benchmarks", lambda quick, progress=None: results)
    console = Console(record=True, width=80)
    path = tmp_path / "out" / "bench.json"
    out = bench_main(quick=True, json_path=path, terminal=console)
    assert out is results
    assert json.loads(path.read_text()) == json.loads(json.dumps(results))
    text = console.export_text()
    for word in ("pinocchio.rnea", "mj_step", "2 workers", "target"):
        assert word in text
    assert max(len(line) for line in text.splitlines()) <= 80


def test_results_tables_hold_every_row(results):
    tables = bench.results_tables(results)
    assert len(tables) == 6
    controllers, planner, simulation, sweep, env, targets = tables.values()
    assert len(controllers) == len(results["controllers"]["rows"])
    assert list(controllers["case"])[0] == "pinocchio.rnea"
    assert len(planner) == sum("ratio" not in row for row in results["planner"].values())
    assert len(simulation) == 1 + len(results["simulation"]["rows"])
    assert list(sweep["workers"]) == ["1 worker", "2 workers"]
    assert list(env["case"])[-2:] == ["AsyncVectorEnv, 1 process", "AsyncVectorEnv, 2 processes"]
    assert len(targets) == len(bench.TARGETS)


def test_short_run_overrides_keep_the_first_move():
    scn = da.load_scenario("paper-nominal")
    short = scn.with_overrides(bench.short_run_overrides(scn))
    assert short.duration_s == pytest.approx(5.0)
    assert short.task.waypoints == scn.task.waypoints[:2]
    tiny = scn.with_overrides(bench.tiny_run_overrides(scn, 0.3))
    assert tiny.duration_s == pytest.approx(0.3) and tiny.timing.settle_s == 0.0


@pytest.mark.parametrize("n", [0, 4, 1.5])
def test_short_run_overrides_reject_bad_segment_counts(n):
    with pytest.raises(da.ConfigError, match="n_segments"):
        bench.short_run_overrides("paper-nominal", n)


def test_bad_counts_are_config_errors():
    with pytest.raises(da.ConfigError, match="n_calls"):
        bench.bench_controllers(10)
    with pytest.raises(da.ConfigError, match="workers"):
        bench.bench_sweep((0,), 1)
