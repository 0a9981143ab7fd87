"""A new task is one file plus one registry line: a task only this test defines runs end to end.

The task holds one pose under base vibration. It subclasses :class:`dualarm.tasks.Task`, so it
gets the optional capabilities' defaults (no held object, no derived gains), and registers
with :func:`dualarm.register_task`; nothing in :mod:`dualarm.run` knows it.
"""

from typing import ClassVar, Literal

import numpy as np
import pytest
from pydantic import Field

import dualarm as da
from dualarm.dynamics import Dynamics
from dualarm.planning.path import plan_path
from dualarm.run import prepare_run
from dualarm.tasks import registry
from dualarm.tasks.base import JointValues, Task, TaskSection, joint_configuration
from dualarm.tasks.handling import HandlingSection, HandlingTask


class HoldPoseSection(TaskSection):
    """[task] kind = "hold_pose": hold one pose for hold_s seconds."""

    kind: Literal["hold_pose"] = "hold_pose"
    pose: JointValues = "ready"
    hold_s: float = Field(1.0, gt=0)


class HoldPoseTask(Task):
    kind: ClassVar[str] = "hold_pose"
    Section: ClassVar[type[HoldPoseSection]] = HoldPoseSection
    channels: ClassVar[dict] = {}

    def __init__(self, robot, q, hold_s):
        self.robot = robot
        self._q = np.asarray(q, dtype=float)
        self._reference = plan_path([q, q], robot.limits, dwell=0.0, durations=[hold_s])

    @classmethod
    def from_scenario(cls, scenario, robot=None):
        robot = robot or scenario.load_robot()
        section = scenario.task
        return cls(robot, joint_configuration(section.pose, robot, "task.pose"), section.hold_s)

    @property
    def reference(self):
        return self._reference

    @property
    def q0(self):
        return self._q

    def controller_model(self, payload_known):
        return Dynamics(self.robot)

    def build(self, spec):
        pass

    def initialize(self, plant, rng):
        pass

    def after_step(self, plant, t_s):
        return {}

    def should_stop(self, plant, t_s):
        return None

    def info(self):
        return {"kind": self.kind}

    def metrics(self, result):
        return {"pose_error_max_rad": float(np.abs(result.q - self._q).max())}


SCENARIO = """
name = "hold-pose"
gains = "sda10"
[task]
kind = "hold_pose"
pose = "ready"
hold_s = 1.0
[disturbance.vibration]
amplitude_mps2 = {amplitude}
frequency_hz = 5.0
"""


@pytest.fixture
def hold_pose():
    da.register_task(HoldPoseTask)  # the one registry line
    yield HoldPoseTask
    registry._REGISTERED.pop(HoldPoseTask.kind)  # leave the registry as the package has it


def _scenario(tmp_path, amplitude):
    path = tmp_path / f"hold-{amplitude}.toml"
    path.write_text(SCENARIO.format(amplitude=amplitude))
    return da.load_scenario(path)


def test_a_task_the_test_defines_runs_through_simulate(hold_pose, tmp_path):
    shaken = _scenario(tmp_path, 0.5)
    assert isinstance(shaken.task, HoldPoseSection) and shaken.task.hold_s == 1.0
    res = da.simulate(shaken, "composite", seed=0)
    still = da.simulate(_scenario(tmp_path, 0.0), "composite", seed=0)
    assert res.n_steps == still.n_steps == 1000
    # the composite holds the pose within a milliradian-scale error, and the vibration is
    # felt: a 0.5 m/s^2 base shake leaves more error than none
    assert 0.0 < still.metrics["pose_error_max_rad"] < res.metrics["pose_error_max_rad"] < 5e-3
    assert res.metrics["accel_limit_violations"] >= 0  # the joint metrics come along


def test_the_capabilities_default_to_none(hold_pose, tmp_path):
    setup = prepare_run(_scenario(tmp_path, 0.5), "composite")
    task = setup.task
    assert isinstance(task, HoldPoseTask) and isinstance(task, Task)
    assert task.held_object() is None and task.object_pose(setup.plant) is None
    assert task.gains_path is None and task.controller_gains("composite", None) == {}
    # no object: no grasp layer around the controller
    assert type(setup.controller).__name__ == "Composite"


def test_its_section_validates_and_overrides_like_a_shipped_one(hold_pose, tmp_path):
    scn = _scenario(tmp_path, 0.5)
    assert scn.with_overrides({"task.hold_s": 2.0}).task.hold_s == 2.0
    with pytest.raises(da.ConfigError, match=r"valid keys of \[task\]: kind, pose, hold_s"):
        scn.with_overrides({"task.hold_seconds": 2.0})
    with pytest.raises(da.ConfigError, match=r"task.hold_s: Input should be greater than 0"):
        scn.with_overrides({"task.hold_s": -1.0})


def test_unregistered_it_is_an_unknown_kind(tmp_path):
    path = tmp_path / "hold.toml"
    path.write_text(SCENARIO.format(amplitude=0.0))
    with pytest.raises(da.ConfigError, match=r"task.kind: unknown kind 'hold_pose'; valid: "):
        da.load_scenario(path)


def test_bad_registrations_are_config_errors():
    class NotATask:
        kind = "nope"

    with pytest.raises(da.ConfigError, match="needs a subclass of dualarm.tasks.Task"):
        da.register_task(NotATask)

    class WrongSection(HoldPoseTask):
        kind: ClassVar[str] = "other_kind"

    with pytest.raises(da.ConfigError, match="Section must be a TaskSection whose kind"):
        da.register_task(WrongSection)

    class Taken(HoldPoseTask):
        kind: ClassVar[str] = "handling"
        Section = HandlingSection

    with pytest.raises(da.ConfigError, match="'handling' is already registered by HandlingTask"):
        da.register_task(Taken)
    da.register_task(HandlingTask)  # the same class again: nothing happens
