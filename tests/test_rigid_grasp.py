"""The rigid grasp's velocity constraint and its projection (dualarm.control.rigid_grasp).

Known answers: ``A(q) v`` against finite differences of Pinocchio's tool poses; the
projection's algebra (``A v_c = 0``, idempotent, the change in the row space of A, its trace
``nv - 6``); a velocity that moves both tools as one body keeps their relative pose to second
order. In MuJoCo, the welded box's true joint velocities satisfy the constraint and the
encoder-noisy ones do not; with the projection on, the left/right acceleration mismatch falls.
"""

import numpy as np
import pinocchio as pin
import pytest

import dualarm as da
from dualarm.control.base import Controller, ControllerParams
from dualarm.control.rigid_grasp import (
    RigidGraspLayer,
    project_velocity,
    relative_twist_jacobian,
)
from dualarm.dynamics import Dynamics
from dualarm.errors import ConfigError
from dualarm.scenario import load_scenario
from dualarm.tasks import build_handling_task


@pytest.fixture(scope="module")
def dynamics(sda10):
    return Dynamics(sda10)


@pytest.fixture(scope="module")
def pick_pose():
    return build_handling_task(load_scenario("paper-fast-nominal")).q0


def _relative_pose(dynamics, q):
    poses = dynamics.tool_poses(q)
    return np.linalg.inv(poses["left"]) @ poses["right"]


def test_the_constraint_jacobian_matches_finite_differences(dynamics, pick_pose, rng):
    h = 1e-6
    for _ in range(3):
        q = pick_pose + rng.uniform(-0.2, 0.2, pick_pose.size)
        v = rng.normal(size=q.size)
        plus, minus = dynamics.tool_poses(q + h * v), dynamics.tool_poses(q - h * v)
        lin = {s: (plus[s][:3, 3] - minus[s][:3, 3]) / (2 * h) for s in plus}
        ang = {s: pin.log3(plus[s][:3, :3] @ minus[s][:3, :3].T) / (2 * h) for s in plus}
        r = dynamics.tool_poses(q)["left"][:3, 3] - dynamics.tool_poses(q)["right"][:3, 3]
        expected = np.r_[
            lin["left"] - (lin["right"] + np.cross(ang["right"], r)), ang["left"] - ang["right"]
        ]
        np.testing.assert_allclose(relative_twist_jacobian(dynamics, q) @ v, expected, atol=1e-7)


def test_the_projection_is_the_nearest_velocity_on_the_constraint(dynamics, pick_pose, rng):
    a = relative_twist_jacobian(dynamics, pick_pose)
    v = rng.normal(size=pick_pose.size)
    v_c = project_velocity(a, v)
    np.testing.assert_allclose(a @ v_c, 0.0, atol=1e-12)
    np.testing.assert_allclose(project_velocity(a, v_c), v_c, atol=1e-12)  # idempotent
    # the change lies in the row space of A: orthogonal to every velocity on the constraint
    w = project_velocity(a, rng.normal(size=pick_pose.size))
    assert abs((v - v_c) @ w) < 1e-12
    # rank nv - 6: white noise keeps (nv - 6) / nv of its variance
    projector = np.column_stack([project_velocity(a, e) for e in np.eye(pick_pose.size)])
    assert np.trace(projector) == pytest.approx(pick_pose.size - 6, abs=1e-9)
    np.testing.assert_allclose(projector, projector.T, atol=1e-12)  # an orthogonal projector


def test_a_projected_velocity_moves_the_tools_as_one_body(dynamics, pick_pose, rng):
    h = 1e-4
    v = rng.normal(size=pick_pose.size)
    v_c = project_velocity(relative_twist_jacobian(dynamics, pick_pose), v)
    start = _relative_pose(dynamics, pick_pose)
    moved = np.linalg.norm(_relative_pose(dynamics, pick_pose + h * v) - start)
    kept = np.linalg.norm(_relative_pose(dynamics, pick_pose + h * v_c) - start)
    assert moved > 0.1 * h  # the raw velocity changes the relative pose to first order
    assert kept < 10 * h**2  # the projected one only to second order


def test_a_rank_deficient_constraint_is_an_error():
    with pytest.raises(ConfigError, match="rank-deficient"):
        project_velocity(np.zeros((6, 15)), np.ones(15))


class _Recorder(Controller):
    name = "recorder"

    def __init__(self, robot):
        super().__init__(robot, 0.001, None, ControllerParams())
        self.seen = []

    def _reset(self):
        self.seen = []

    def _compute(self, q, v, q_d, v_d, a_d):
        self.seen.append(v.copy())
        return self._limited(np.zeros(self.nv))


def test_the_layer_projects_from_the_grasp_on(sda10, dynamics, pick_pose, rng):
    inner = _Recorder(sda10)
    layer = RigidGraspLayer(inner, dynamics, closed_from_s=0.0)
    v = rng.normal(size=sda10.nv)
    zero = np.zeros(sda10.nv)
    layer.compute(-0.001, pick_pose, v, pick_pose, zero, zero)
    assert not layer.projected
    np.testing.assert_array_equal(inner.seen[-1], v)
    layer.compute(0.0, pick_pose, v, pick_pose, zero, zero)
    assert layer.projected
    expected = project_velocity(relative_twist_jacobian(dynamics, pick_pose), v)
    np.testing.assert_allclose(inner.seen[-1], expected, atol=1e-12)
    assert layer.info is inner.info
    layer.reset()
    assert inner.seen == [] and not layer.projected
    assert layer.describe()["velocity_projection"] == {"closed_from_s": 0.0}


def test_the_projection_needs_the_weld():
    with pytest.raises(ConfigError, match="velocity_projection"):
        load_scenario(
            "paper-fast-nominal",
            overrides={"task.grasp.velocity_projection": True, "task.grasp.mode": "friction"},
        )
    with pytest.raises(ConfigError, match="velocity_projection"):
        load_scenario("paper-fast-nominal", overrides={"task.grasp.velocity_projection": 1})


def test_the_task_says_when_the_grasp_closes():
    on = {"task.grasp.velocity_projection": True}
    assert (
        build_handling_task(load_scenario("paper-fast-nominal")).velocity_projection_from_s is None
    )
    table = build_handling_task(load_scenario("paper-fast-nominal", overrides=on))
    assert table.velocity_projection_from_s == 0.0
    held = build_handling_task(
        load_scenario("paper-fast-nominal", overrides={**on, "task.table": False})
    )
    assert held.velocity_projection_from_s == -np.inf


def _held_rms(res, twist):
    """RMS of ``|twist(q, v)|`` over the held part of a run (every 25th period)."""
    rows = np.flatnonzero(res.t >= 0.01)[::25]  # the grippers close at t = 0
    return np.sqrt(np.mean([np.sum(twist(res.q[k], k) ** 2) for k in rows]))


@pytest.mark.slow
def test_in_the_plant_the_welded_arms_keep_the_constraint_and_the_projection_helps(dynamics):
    def relative(v):
        return lambda q, k: relative_twist_jacobian(dynamics, q) @ v[k]

    exact = da.load_scenario("paper-fast-nominal", overrides={"sensing.encoder_noise_rad": 0.0})
    clean = da.simulate(exact, "composite", seed=0)
    tool_rms = _held_rms(clean, lambda q, k: dynamics.frame_jacobian(q) @ clean.v[k])
    # MuJoCo's welds (2 ms time constant) hold the tools together: the relative twist is a
    # small fraction of the tools' own
    assert _held_rms(clean, relative(clean.v)) < 0.02 * tool_rms
    # the encoder noise puts the measured velocity well off the constraint
    off = da.simulate("paper-fast-nominal", "composite", seed=0)
    assert _held_rms(off, relative(off.v_meas)) > 3 * _held_rms(off, relative(off.v))
    on = da.simulate(
        da.load_scenario("paper-fast-nominal", overrides={"task.grasp.velocity_projection": True}),
        "composite",
        seed=0,
    )
    assert on.info["controller"]["velocity_projection"] == {"closed_from_s": 0.0}
    mismatch_off = off.metrics["lr_accel_mismatch_rms"]
    assert on.metrics["lr_accel_mismatch_rms"] < 0.85 * mismatch_off


def test_the_one_pass_tool_frames_equal_the_single_queries(dynamics, pick_pose):
    poses, jacobians = dynamics.tool_frames(pick_pose)
    for side in ("left", "right"):
        np.testing.assert_allclose(poses[side], dynamics.tool_poses(pick_pose)[side], atol=1e-12)
        expected = dynamics.frame_jacobian(pick_pose, side)
        np.testing.assert_allclose(jacobians[side], expected, atol=1e-12)
