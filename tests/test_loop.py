"""One loop for every task: Episode, run() and its hooks, and the Task contract."""

import ast
from pathlib import Path

import numpy as np
import pytest

import dualarm as da
from dualarm.errors import ConfigError, HookError
from dualarm.metrics import compute_all
from dualarm.run import prepare_run
from dualarm.scenario import load_scenario
from dualarm.sim import Hook, Stop, run
from dualarm.tasks import TASKS, FreeTrackingTask, HandlingTask, Task, build_task

SIM_DIR = Path(da.__file__).parent / "sim"
SHORT = {"task.segment_duration_s": [2.0], "timing.settle_s": 0.2}


@pytest.fixture(scope="module")
def short_handling():
    scn = load_scenario("paper-nominal").with_overrides(
        {
            "task.waypoints": [[0.85, 0.0, 0.80, 0, 0, 0], [0.85, 0.0, 0.90, 0, 0, 0]],
            "task.dwell_s": [0.2, 0.3],
            **SHORT,
        }
    )
    return scn, build_task(scn)


@pytest.fixture(scope="module")
def short_tracking():
    scn = load_scenario("sda10-free-tracking").with_overrides(
        {"task.waypoints": ["ready", "home"], "task.segment_duration_s": [3.0], "task.dwell_s": 0.0}
    )
    return scn, build_task(scn)


class Counter(Hook):
    def __init__(self):
        self.resets, self.ends, self.ks, self.phases = 0, 0, [], []

    def on_reset(self, episode):
        self.resets += 1

    def on_step(self, episode, step):
        self.ks.append(step.k)
        self.phases.append(step.phase)

    def on_end(self, episode):
        self.ends += 1


def test_both_tasks_run_through_the_same_loop(short_handling, short_tracking):
    for scn, task in (short_handling, short_tracking):
        counter = Counter()
        res = da.simulate(scn, "pid", task=task, hooks=[counter])
        assert res.info["task"]["kind"] == task.kind
        assert set(res.channels) == set(task.channels)
        for name, columns in task.channels.items():
            assert res.channel_columns[name] == tuple(columns)
            assert res.channels[name].shape == (res.n_steps, len(columns))
        assert counter.resets == counter.ends == 1
        assert set(task.metrics(res)) <= set(res.metrics)
    assert isinstance(short_handling[1], HandlingTask)
    assert isinstance(short_tracking[1], FreeTrackingTask)
    # the free-tracking tool channel is the plant's tool frame: it matches Pinocchio's forward
    # kinematics of the true joint positions. After mj_step, MuJoCo's body positions are those
    # of the last physics substep's start: at rest they agree exactly, in motion they lag by one
    # physics step of tool motion.
    scn, task = short_tracking
    res = da.simulate(scn, "composite", task=task)
    dyn = da.Dynamics(task.robot)
    tool = res.channels["tool_pos_left"]
    speed = np.linalg.norm(np.diff(tool, axis=0), axis=1) / res.control_dt_s
    physics_dt_s = res.info["physics_dt_s"]
    for k in (0, res.n_steps // 3, res.n_steps // 2, res.n_steps - 2):
        fk = dyn.tool_poses(res.q[k])["left"][:3, 3]
        lag = np.linalg.norm(tool[k] - fk)
        assert lag <= 1.2 * speed[k] * physics_dt_s + 1e-9, (k, lag, speed[k])
    assert speed[res.n_steps // 2] > 0.1  # the middle check is in motion
    assert res.metrics["tool_position_error_max_m"] < 0.005


def _identifiers(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            yield node.id
        elif isinstance(node, ast.Attribute):
            yield node.attr
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            yield node.name
        elif isinstance(node, ast.arg):
            yield node.arg


def test_sim_has_no_task_specific_code():
    """No name in sim/ speaks of a box, a weld, a grasp or a handling task; no task import."""
    for path in sorted(SIM_DIR.glob("*.py")):
        tree = ast.parse(path.read_text())
        names = {n.lower() for n in _identifiers(tree)}
        bad = sorted(n for n in names if any(w in n for w in ("box", "weld", "grasp", "handling")))
        assert not bad, f"{path.name}: {bad}"
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                assert not node.module.startswith(
                    ("dualarm.tasks", "dualarm.metrics", "dualarm.experiments", "dualarm.run")
                ), f"{path.name} imports {node.module}"


def test_hooks_see_every_step_in_order(short_handling):
    scn, task = short_handling
    setup = prepare_run(scn, "pid", task=task)
    counter = Counter()
    res = run(setup.episode, [counter])
    settle = setup.episode.timing.settle_steps
    assert settle == 200
    assert counter.ks == list(range(-settle, res.n_steps))
    assert counter.phases == ["settle"] * settle + ["run"] * res.n_steps
    assert res.n_steps == setup.episode.n_steps and res.info["completed"]


def test_run_returns_the_record_and_simulate_adds_the_metrics(short_handling):
    """``run`` is the loop alone: its result's metrics are {}, as its docstring says; the joint
    metrics and the task's own, added to it, are what ``dualarm.simulate`` returns."""
    scn, task = short_handling
    setup = prepare_run(scn, "pid", task=task, seed=1)
    res = run(setup.episode, seed=setup.seed, scenario=setup.scenario.to_dict())
    assert res.metrics == {}
    assert "metrics" in run.__doc__ and "{}" in run.__doc__ and "dualarm.simulate" in run.__doc__
    filled = res.with_metrics({**compute_all(res), **task.metrics(res)})
    simulated = da.simulate(scn, "pid", task=task, seed=1)
    assert set(filled.metrics) == set(simulated.metrics)
    assert "accel_limit_violations" in filled.metrics and "internal_force_max_n" in filled.metrics
    for name, value in simulated.metrics.items():
        if name.startswith("control_compute_us"):
            continue  # wall time
        assert filled.metrics[name] == pytest.approx(value, nan_ok=True), name
    np.testing.assert_array_equal(res.q, simulated.q)  # the same run


class Boom(Hook):
    def __init__(self, at):
        self.at = at

    def on_step(self, episode, step):
        if step.k == self.at:
            raise ZeroDivisionError("the probe broke")


def test_a_hook_that_raises_stops_the_run_naming_it(short_handling):
    scn, task = short_handling
    setup = prepare_run(scn, "pid", task=task)
    counter = Counter()
    with pytest.raises(HookError) as info:
        run(setup.episode, [counter, Boom(at=120)])
    msg = str(info.value)
    assert "hook Boom.on_step raised ZeroDivisionError at step 120" in msg
    assert "the probe broke" in msg
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    assert counter.ks[-1] == 120  # the run stopped at that step
    assert setup.episode.k == 121


def test_stepping_by_hand_is_the_same_loop(short_handling):
    scn, task = short_handling
    res = da.simulate(scn, "composite", task=task, seed=3)
    episode = prepare_run(scn, "composite", task=task).episode
    episode.reset(3)
    qs = []
    while not episode.done:
        step = episode.step()
        if step.phase == "run":
            qs.append(episode.plant.q)
    np.testing.assert_array_equal(np.array(qs), res.q)
    with pytest.raises(ConfigError, match="the episode is done"):
        episode.step()
    fresh = prepare_run(scn, "pid", task=task).episode
    with pytest.raises(ConfigError, match=r"call Episode.reset\(seed\) before Episode.step\(\)"):
        fresh.step()


class OddTask(FreeTrackingTask):
    """Free tracking whose should_stop answers with something that is not a reason."""

    answer = 3.5

    def should_stop(self, plant, t_s):
        return self.answer if t_s > 0.05 else None


def test_a_task_stop_of_an_unknown_type_is_a_config_error(short_tracking):
    scn, task = short_tracking
    odd = OddTask(task.robot, task.reference)
    with pytest.raises(
        ConfigError, match=r"should_stop must return None, a reason name .* float 3.5"
    ):
        da.simulate(scn, "pid", task=odd)


class NamedStop(FreeTrackingTask):
    def should_stop(self, plant, t_s):
        return "tired" if t_s >= 0.1 else None


def test_a_task_can_stop_the_run_with_a_named_reason(short_tracking):
    scn, task = short_tracking
    tired = NamedStop(task.robot, task.reference)
    res = da.simulate(scn, "pid", task=tired, stop_on_safety=True)
    assert res.info["safety_stop"]["reason"] == "tired"
    assert res.info["safety_stop"]["t"] == pytest.approx(0.1)
    # the step ending at t = 0.1 s is the last one recorded: rows end at 0.001 ... 0.1 s
    assert not res.info["completed"] and res.n_steps == 100 and res.t[-1] == pytest.approx(0.1)
    # recorded, not stopped, when the safety rules only record
    res = da.simulate(scn, "pid", task=tired)
    assert res.info["safety_stop"]["reason"] == "tired" and res.info["completed"]
    assert Stop("x").where == "" and np.isnan(Stop("x").value)


def test_every_registered_task_meets_the_protocol():
    for kind, cls in TASKS.items():
        assert cls.kind == kind
        assert cls.Section.model_fields["kind"].default == kind
    for name in ("paper-nominal", "sda10-free-tracking", "baxter-free-tracking"):
        task = build_task(load_scenario(name))
        assert isinstance(task, Task)
        assert task.q0.shape == (task.robot.nv,)
        np.testing.assert_allclose(task.reference.sample(0.0).q, task.q0, atol=1e-9)


class InfoLog(Hook):
    def __init__(self):
        self.limited = []

    def on_step(self, episode, step):
        if step.phase == "run":
            self.limited.append(episode.controller.info.accel_limited.copy())


def test_the_governors_activity_is_recorded_every_step():
    """res.accel_limited is ctrl.info.accel_limited of each step: here, at the limit, it acts."""
    scn = load_scenario("paper-nominal").with_overrides(
        {
            "task.waypoints": [[0.85, 0.0, 0.80, 0, 0, 0], [0.85, 0.0, 0.95, 0, 0, 0]],
            "task.dwell_s": [0.2, 0.3],
            "task.segment_duration_s": None,  # as fast as the planner allows
            "planner.accel_scale": 1.0,
            "timing.settle_s": 0.2,
        }
    )
    task = build_task(scn)
    log = InfoLog()
    res = da.simulate(scn, "composite", task=task, hooks=[log])
    np.testing.assert_array_equal(res.accel_limited, np.array(log.limited))
    assert res.accel_limited.any()  # the reference at a_max leaves no room: it acts
    assert not da.simulate(scn, "pid", task=task).accel_limited.any()  # PID has no governor


def test_a_task_built_from_another_kind_of_scenario_is_a_config_error():
    with pytest.raises(da.ConfigError, match=r"HandlingTask needs \[task\] kind = 'handling'"):
        HandlingTask.from_scenario(load_scenario("sda10-free-tracking"))
    with pytest.raises(da.ConfigError, match=r"needs \[task\] kind = 'free_tracking'"):
        FreeTrackingTask.from_scenario(load_scenario("paper-nominal"))
