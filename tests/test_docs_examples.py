"""The examples of docs/architecture.md run: a new task and a new controller, in one file each."""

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
