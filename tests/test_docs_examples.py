"""The examples of docs/architecture.md run: a new task and a new controller, one file each."""

import re
from pathlib import Path

import numpy as np
import pytest

import dualarm as da
from dualarm.run import build_plant
from dualarm.sim import Episode, Sensor, Timing, run
from dualarm.tasks import Task

DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


def _example(first_line):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    (code,) = [b for b in blocks if b.startswith(first_line)]
    namespace = {}
    exec(compile(code, f"{DOC.name}:{first_line}", "exec"), namespace)
    return namespace


@pytest.fixture(scope="module")
def scenario():
    return da.load_scenario("sda10-free-tracking", overrides={"timing.settle_s": 0.0})


def test_the_documented_task_and_controller_run_in_the_loop(scenario):
    task_file = _example("# tasks/hold_still.py")
    ctrl_file = _example("# control/pd_gravity.py")
    robot = scenario.load_robot()
    task = task_file["HoldStillTask"](robot, robot.pose("ready"), 1.0)
    assert isinstance(task, Task)
    section = task_file["HoldStillSection"](pose="home", hold_s=2.0)
    assert section.kind == "hold_still" and section.hold_s == 2.0
    params = ctrl_file["PDGravityParams"](kp=2000.0, kd=200.0)
    ctrl = ctrl_file["PDGravity"](robot, 1e-3, da.Dynamics(robot), params)
    timing = Timing.from_section(scenario.timing)
    sensor = Sensor.from_section(
        scenario.sensing, robot.nv, timing.control_dt_s, np.random.default_rng(0)
    )
    episode = Episode(build_plant(scenario, task), ctrl, task, sensor, timing)
    res = run(episode)
    assert res.n_steps == 1000 and res.controller == "pd_gravity"
    # PD plus exact gravity compensation holds the pose: the error is the friction and mass
    # mismatch the integral-free law leaves, a few milliradians at most
    err = task.metrics(res)["final_joint_error_max_rad"]
    assert 0.0 < err < 0.02
    assert not res.tau_saturated.any()


def test_the_documented_controller_registers_and_runs_by_name(scenario):
    ctrl_cls = _example("# control/pd_gravity.py")["PDGravity"]
    da.register_controller(ctrl_cls)  # the one registry line
    try:
        scn = scenario.with_overrides({"controllers.pd_gravity.kp": 2000.0})
        assert scn.controller_params("pd_gravity") == {"kp": 2000.0}
        res = da.simulate(scn, "pd_gravity", seed=0, controller_params={"kd": 200.0})
        assert res.controller == "pd_gravity" and res.n_steps > 0
        # PD with exact gravity, no integral: the plant's friction and mass factors leave about
        # 1e-2 rad (9.4e-3 measured at seed 0); 3x that is far below an untracked path's error
        assert 1e-4 < res.metrics["tracking_error_max_rad"] < 0.03
    finally:
        da.CONTROLLERS.pop("pd_gravity")  # leave the registry as the package has it
