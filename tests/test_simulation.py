"""The MuJoCo plant and closed loop: vibration physics, the weld, determinism, the closed chain."""

import numpy as np
import pytest

import dualarm as da
from dualarm.control import make_controller
from dualarm.metrics import internal_force_series_n
from dualarm.planning.base import TrajectoryBase, TrajectorySample
from dualarm.planning.ik import DualArmIK, pose_error
from dualarm.sim import BoxSpec, Plant, Sensor, Vibration, n_substeps, run_closed_loop
from dualarm.tasks import build_handling_task, controller_model, load_scenario


@pytest.fixture(scope="module")
def nominal():
    return load_scenario("paper-nominal")


@pytest.fixture(scope="module")
def nominal_task(nominal):
    return build_handling_task(nominal)


@pytest.fixture(scope="module")
def nominal_runs(nominal, nominal_task):
    return {c: da.simulate(nominal, c, seed=0, task=nominal_task) for c in ("pid", "composite")}


def test_vibration_adds_m_box_times_a_to_the_weld_forces(nominal_task):
    """Held still, the welds carry m g + m A sin(2 pi f t): the vibration is a real base motion.

    "Still" needs a controller that cancels the vibration: computed torque on the exact model
    including the box, whose gravity vector follows the same g_eff(t) as the plant.
    """
    task = nominal_task
    amp, freq = 0.5, 5.0
    vib = Vibration(amp, freq, (0.0, 0.0, 1.0))
    plant = Plant(task.robot, task.box, task.grasp_left, task.grasp_right, task.q0, vibration=vib)
    model = controller_model(task, True)
    ctrl = make_controller("computed_torque", task.robot, 1e-3, model=model, omega_n=60.0)
    z = np.zeros(task.robot.nv)
    g = np.array([0.0, 0.0, -9.81])
    times, fz = [], []
    for k in range(3000):
        model.gravity_vector = g - vib.base_acceleration(plant.time_s + 0.5e-3)  # mid-period
        tau = ctrl.compute(plant.time_s, plant.q, plant.v, task.q0, z, z)
        plant.step(tau, 2)
        if k >= 1000:  # after the start transient: 10 whole periods at 5 Hz
            w = plant.weld_wrenches()
            times.append(plant.time_s)
            fz.append(w["left"][2] + w["right"][2])
    t, f = np.array(times), np.array(fz)
    basis = np.column_stack(
        [np.ones_like(t), np.sin(2 * np.pi * freq * t), np.cos(2 * np.pi * freq * t)]
    )
    c, s, co = np.linalg.lstsq(basis, f, rcond=None)[0]
    m = task.box.mass_kg
    assert c == pytest.approx(m * 9.81, rel=0.02)
    assert np.hypot(s, co) == pytest.approx(m * amp, rel=0.02)
    # in phase with the base acceleration: the box is pushed up when the base accelerates up
    assert s > 0 and abs(co) < 0.1 * abs(s)


def test_weld_holds_over_a_full_run(nominal, nominal_task):
    task = nominal_task
    timing = nominal.timing
    plant = Plant(task.robot, task.box, task.grasp_left, task.grasp_right, task.q0,
                  viscous_damping_nms=2.0, coulomb_friction_nm=1.0)  # fmt: skip
    ctrl = make_controller("composite", task.robot, timing.control_dt_s,
                           model=controller_model(task, False))  # fmt: skip
    sensor = Sensor(task.robot.nv, timing.control_dt_s, 1e-5, 50.0, 0, np.random.default_rng(0))
    worst = [0.0, 0.0]

    grasps = {"left": task.grasp_left, "right": task.grasp_right}

    def check(step, n_steps):
        box = plant.box_pose_matrix()
        for side, grasp in grasps.items():
            dp, dr = pose_error(box @ grasp, plant.tool_pose_matrix(side))
            worst[0], worst[1] = max(worst[0], dp), max(worst[1], dr)

    run_closed_loop(plant, ctrl, task.trajectory, sensor, timing.control_dt_s,
                    timing.physics_dt_s, progress=check, settle_s=1.0)  # fmt: skip
    assert worst[0] < 1e-3, f"{worst[0] * 1e3:.3f} mm"
    assert np.rad2deg(worst[1]) < 0.1, f"{np.rad2deg(worst[1]):.4f} deg"


def test_runs_are_deterministic(nominal, nominal_task, nominal_runs):
    again = da.simulate(nominal, "pid", seed=0, task=nominal_task)
    first = nominal_runs["pid"]
    for key, value in first.metrics.items():
        if key.startswith("control_compute"):
            continue  # wall-clock time
        assert again.metrics[key] == value, key
    assert np.array_equal(again.q, first.q)
    other = da.simulate(nominal, "pid", seed=1, task=nominal_task)
    assert other.info["mass_factors"] != first.info["mass_factors"]
    assert not np.array_equal(other.q, first.q)


class Hold(TrajectoryBase):
    """A constant joint reference."""

    def __init__(self, q, duration_s):
        self.q, self._duration, self.names = np.asarray(q, float), duration_s, ()

    @property
    def duration(self):
        return self._duration

    def sample(self, t):
        t = np.asarray(t, float)
        q = np.broadcast_to(self.q, t.shape + self.q.shape).copy()
        return TrajectorySample(q, np.zeros_like(q), np.zeros_like(q))


def squeeze_after_hold(task, q_ref, controller="pid"):
    plant = Plant(task.robot, task.box, task.grasp_left, task.grasp_right, task.q0)
    ctrl = make_controller(controller, task.robot, 1e-3, model=controller_model(task, False))
    sensor = Sensor(task.robot.nv, 1e-3, 0.0, 50.0, 0, np.random.default_rng(0))
    res = run_closed_loop(plant, ctrl, Hold(q_ref, 3.0), sensor, 1e-3, 5e-4, settle_s=0.0)
    return internal_force_series_n(res)[-500:].mean()


def test_the_closed_chain_is_real(nominal_task, nominal_runs):
    """The box couples the arms: references that disagree by 3 mm squeeze it measurably.

    The right arm's reference is solved for a right grasp 3 mm further into the box; tracking
    both references pushes the grippers together through the welded box.
    """
    task = nominal_task
    shifted = task.grasp_right.copy()
    shifted[:3, 3] += (
        0.003
        * (task.grasp_left[:3, 3] - task.grasp_right[:3, 3])
        / np.linalg.norm(task.grasp_left[:3, 3] - task.grasp_right[:3, 3])
    )
    ik = DualArmIK(task.robot, task.grasp_left, shifted)
    box0 = task.box_waypoints[0]
    q_pushing = ik.solve([box0], task.q0).q[0]
    consistent = squeeze_after_hold(task, task.q0)
    pushing = squeeze_after_hold(task, q_pushing)
    assert pushing - consistent > 30.0, f"{consistent:.1f} N -> {pushing:.1f} N"
    # the welds carry the box's weight throughout a handling run
    res = nominal_runs["composite"]
    weight = (res.wrench_left[:, 2] + res.wrench_right[:, 2]).mean()
    assert weight == pytest.approx(12.0 * 9.81, rel=0.05)
    # both controllers' squeeze figures are finite and recorded (reported in the docs)
    for run in nominal_runs.values():
        assert 0.0 < run.metrics["internal_force_max_n"] < 200.0


def test_result_records_every_series(nominal_runs):
    res = nominal_runs["composite"]
    n = res.t.shape[0]
    assert n == 20001
    assert res.q.shape == res.q_ref.shape == res.a.shape == res.tau.shape == (n, 15)
    assert res.box_pose.shape == (n, 7) and res.wrench_left.shape == (n, 6)
    assert np.all(res.compute_time_s > 0)
    # the measured acceleration is the plant's, not the reference
    assert not np.allclose(res.a, res.a_ref)
    assert res.info["completed"] and res.info["safety_stop"] is None
    assert set(res.metrics) >= {"tracking_error_mean_rad", "accel_limit_violations",
                                "internal_force_max_n", "control_compute_us_p99"}  # fmt: skip


def test_control_period_must_divide_the_physics_step():
    assert n_substeps(0.001, 0.0005) == 2
    with pytest.raises(
        da.ConfigError,
        match=r"control_dt_s = 0.0007 is not a whole multiple of physics_dt_s = 0.0005",
    ):
        n_substeps(0.0007, 0.0005)
    with pytest.raises(
        da.ConfigError,
        match=r"timing.control_dt_s = 0.0007 is not a multiple of timing.physics_dt_s = 0.0005",
    ):
        load_scenario("paper-nominal", overrides={"timing.control_dt_s": 0.0007})


def test_waypoint_outside_the_workspace(nominal):
    far = nominal.with_overrides(
        {
            "task.waypoints": [[0.85, 0.0, 0.8, 0, 0, 0], [2.5, 0.0, 0.8, 0, 0, 0]],
            "task.segment_duration_s": [4.0],
            "task.dwell_s": [1.0, 1.0],
        }
    )
    with pytest.raises(da.UnreachablePose, match=r"box waypoint \d+ .* unreachable: residual"):
        build_handling_task(far)


def test_bad_plant_inputs(nominal_task):
    task = nominal_task
    with pytest.raises(da.ConfigError, match="box mass_kg must be > 0"):
        BoxSpec((0.3, 0.4, 0.25), -1.0)
    with pytest.raises(da.ConfigError, match="vibration frequency_hz must be > 0"):
        Vibration(0.5, 0.0)
    with pytest.raises(da.ConfigError, match="weld_timeconst_s"):
        Plant(
            task.robot, task.box, task.grasp_left, task.grasp_right, task.q0, weld_timeconst_s=1e-4
        )


def test_divergence_is_reported(nominal_task):
    task = nominal_task
    plant = Plant(task.robot, task.box, task.grasp_left, task.grasp_right, task.q0)
    dof = plant.model.joint("torso_joint_b1").dofadr[0]
    # a joint far beyond 10 v_max (the torso carries everything, so it keeps its speed)
    plant.data.qvel[dof] = 50 * task.robot.limits.v_max[0]
    with pytest.raises(
        da.SimulationDiverged, match=r"diverged at t = [\d.]+ s: joint 'torso_joint_b1'"
    ):
        plant.step(np.zeros(task.robot.nv), 1)
    # MuJoCo's own blow-up detection (it resets the state) is reported too
    plant.reset()
    plant.data.qvel[dof] = 1e12
    with pytest.raises(da.SimulationDiverged, match="MuJoCo reported mjWARN_BADQ"):
        plant.step(np.zeros(task.robot.nv), 1)


def test_safety_stop_ends_the_run(nominal, nominal_task):
    res = da.simulate(nominal, "pid", seed=0, task=nominal_task, stop_on_safety=True,
                      controller_params={"omega_n": 200.0, "zeta": 0.05})  # fmt: skip
    assert res.info["safety_stop"] is not None
    assert not res.info["completed"]
    assert res.t[-1] < 20.0
