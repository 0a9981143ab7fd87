"""The MuJoCo plant and closed loop: vibration physics, the weld, determinism, the closed chain."""

import numpy as np
import pytest

import dualarm as da
from dualarm.control import make_controller
from dualarm.planning.base import TrajectoryBase, TrajectorySample
from dualarm.planning.ik import DualArmIK, pose_error
from dualarm.run import build_plant, prepare_run
from dualarm.scenario import load_scenario
from dualarm.sim import (
    Disturbance,
    Episode,
    Hook,
    MismatchSection,
    PayloadStep,
    Plant,
    SensingSection,
    Sensor,
    Shock,
    Timing,
    TimingSection,
    Vibration,
    VibrationSection,
    n_substeps,
    run,
)
from dualarm.tasks import BoxSpec, HandlingTask, build_handling_task, controller_model
from dualarm.tasks.box import add_welded_box
from dualarm.tasks.handling_metrics import internal_force_series_n

NO_MISMATCH = MismatchSection(mass_scale_range=(1.0, 1.0))


def handling_plant(task, vibration=None, mismatch=NO_MISMATCH):
    """The handling task's plant at its pick pose, the box on the table (or the grippers)."""
    disturbance = Disturbance(vibration, Shock.none(), PayloadStep.none()) if vibration else None
    plant = Plant(task.robot, 5e-4, mismatch, disturbance=disturbance, world=task)
    plant.reset(task.q0)
    task.initialize(plant, np.random.default_rng(0))
    return plant


@pytest.fixture(scope="module")
def nominal():
    return load_scenario("paper-nominal")


@pytest.fixture(scope="module")
def nominal_task(nominal):
    return build_handling_task(nominal)


@pytest.fixture(scope="module")
def held_task(nominal):
    """paper-nominal without the table: the box welded to both grippers from the start."""
    return build_handling_task(nominal.with_overrides({"task.table": False}))


@pytest.fixture(scope="module")
def nominal_runs(nominal, nominal_task):
    return {c: da.simulate(nominal, c, seed=0, task=nominal_task) for c in ("pid", "composite")}


def test_vibration_adds_m_box_times_a_to_the_weld_forces(held_task):
    """Held still, the welds carry m g + m A sin(2 pi f t): the vibration is a real base motion.

    "Still" needs a controller that cancels the vibration: computed torque on the exact model
    including the box, whose gravity vector follows the same g_eff(t) as the plant. The box is
    held from the start (no table: on the table the welds would carry nothing here).
    """
    task = held_task
    amp, freq = 0.5, 5.0
    vib = Vibration.from_section(VibrationSection(amplitude_mps2=amp, frequency_hz=freq))
    plant = handling_plant(task, vibration=vib)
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
            w = task.after_step(plant, plant.time_s)
            times.append(plant.time_s)
            fz.append(w["wrench_left"][2] + w["wrench_right"][2])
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


class WeldCheck(Hook):
    """Records the worst grasp drift (box pose x grasp against the tool pose) over a run."""

    def __init__(self, task):
        self.task, self.worst, self.steps = task, [0.0, 0.0], 0

    def on_step(self, episode, step):
        self.steps += 1
        box = self.task.box_pose_matrix(episode.plant)
        for side, grasp in self.task.grasp.items():
            dp, dr = pose_error(box @ grasp, episode.plant.tool_pose_matrix(side))
            self.worst[0], self.worst[1] = max(self.worst[0], dp), max(self.worst[1], dr)


def test_weld_holds_over_a_full_run(nominal, nominal_task):
    setup = prepare_run(
        nominal.with_overrides({"timing.settle_s": 1.0}), "composite", task=nominal_task
    )
    check = WeldCheck(nominal_task)
    res = run(setup.episode, [check])
    assert check.steps == res.n_steps + 1000  # every step, the settle phase included
    assert check.worst[0] < 1e-3, f"{check.worst[0] * 1e3:.3f} mm"
    assert np.rad2deg(check.worst[1]) < 0.1, f"{np.rad2deg(check.worst[1]):.4f} deg"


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
        self.waypoints = self.q[None, :]

    @property
    def duration(self):
        return self._duration

    def sample(self, t):
        t = np.asarray(t, float)
        q = np.broadcast_to(self.q, t.shape + self.q.shape).copy()
        return TrajectorySample(q, np.zeros_like(q), np.zeros_like(q))


class HoldTask(HandlingTask):
    """The handling task's world and channels, started at q0 but told to hold ``q_ref``."""

    def __init__(self, task, q_ref, duration_s):
        super().__init__(
            task.robot,
            task.box,
            task.grasp,
            task.box_waypoints,
            Hold(q_ref, duration_s),
            task.grip_force_limit_n,
        )
        self._q0 = task.q0

    @property
    def q0(self):
        return self._q0


def squeeze_after_hold(task, q_ref, controller="pid"):
    hold = HoldTask(task, q_ref, 3.0)
    timing = Timing.from_section(TimingSection(settle_s=0.0))
    plant = Plant(task.robot, timing.physics_dt_s, NO_MISMATCH, world=hold)
    ctrl = make_controller(controller, task.robot, 1e-3, model=controller_model(task, False))
    sensor = Sensor.from_section(
        SensingSection(encoder_noise_rad=0.0), task.robot.nv, 1e-3, np.random.default_rng(0)
    )
    res = run(Episode(plant, ctrl, hold, sensor, timing))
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
    # the welds carry the box's weight throughout a handling run, once it is off the table
    res = nominal_runs["composite"]
    lifted = res.channels["table_force"][:, 2] == 0.0
    assert 0.9 * res.n_steps < lifted.sum() < res.n_steps - 1000  # the 1 s pick dwell on it
    weld_z = res.channels["wrench_left"][:, 2] + res.channels["wrench_right"][:, 2]
    assert weld_z[lifted].mean() == pytest.approx(12.0 * 9.81, rel=0.05)
    # both controllers' squeeze figures are finite and recorded (reported in the docs)
    for result in nominal_runs.values():
        assert 0.0 < result.metrics["internal_force_max_n"] < 200.0


def test_result_records_every_series(nominal_runs, nominal_task):
    res = nominal_runs["composite"]
    n = res.t.shape[0]
    assert n == 20000  # (0, 20 s] at 1 kHz
    assert res.q.shape == res.q_ref.shape == res.a.shape == res.tau.shape == (n, 15)
    assert res.channels["box_pose"].shape == (n, 7)
    assert res.channels["wrench_left"].shape == (n, 6)
    assert res.q_meas.shape == res.v_meas.shape == (n, 15)
    # what the controller saw is the true state plus encoder noise (1e-5 rad), not the truth
    noise = res.q_meas[1:] - res.q[:-1]
    assert 0.5e-5 < noise.std() < 2e-5
    assert res.info["task"] == {"kind": "handling", "box_target": nominal_task.box_target.tolist()}
    assert np.all(res.compute_time_s > 0)
    # the measured acceleration is the plant's, not the reference
    assert not np.allclose(res.a, res.a_ref)
    assert res.info["completed"] and res.info["safety_stop"] is None
    assert set(res.metrics) >= {
        "tracking_error_mean_rad",
        "accel_limit_violations",
        "internal_force_max_n",
        "control_compute_us_p99",
    }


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
            # lifted (off the table), and far out of reach
            "task.waypoints": [[0.85, 0.0, 0.8, 0, 0, 0], [2.5, 0.0, 1.0, 0, 0, 0]],
            "task.segment_duration_s": [4.0],
            "task.dwell_s": [1.0, 1.0],
        }
    )
    with pytest.raises(da.UnreachablePose, match=r"box waypoint \d+ .* unreachable: residual"):
        build_handling_task(far)


def test_bad_plant_inputs(nominal, nominal_task):
    task = nominal_task
    with pytest.raises(da.ConfigError, match="box mass_kg must be > 0"):
        BoxSpec((0.3, 0.4, 0.25), -1.0)
    with pytest.raises(da.ConfigError, match="frequency_hz"):
        nominal.with_overrides({"disturbance.vibration.frequency_hz": 0.0})
    spec = task.robot.build_mjspec()
    spec.option.timestep = 5e-4
    with pytest.raises(da.ConfigError, match="weld_timeconst_s"):
        add_welded_box(spec, task.robot, task.box, task.grasp, task.q0, weld_timeconst_s=1e-4)
    plant = build_plant(nominal, task)
    with pytest.raises(da.ConfigError, match="differs from the plant's timestep"):
        Episode(
            plant,
            make_controller("pid", task.robot, 1e-3),
            task,
            Sensor.from_section(SensingSection(), 15, 1e-3, np.random.default_rng(0)),
            Timing(1e-3, 1e-3, 0.0, 1),
        )


def test_divergence_is_reported(nominal_task):
    task = nominal_task
    plant = handling_plant(task)
    dof = plant.model.joint("torso_joint_b1").dofadr[0]
    # a joint far beyond 10 v_max (the torso carries everything, so it keeps its speed)
    plant.data.qvel[dof] = 50 * task.robot.limits.v_max[0]
    with pytest.raises(
        da.SimulationDiverged, match=r"diverged at t = [\d.]+ s: joint 'torso_joint_b1'"
    ):
        plant.step(np.zeros(task.robot.nv), 1)
    # MuJoCo's own blow-up detection (it resets the state) is reported too
    plant.reset(task.q0)
    task.initialize(plant, np.random.default_rng(0))
    plant.data.qvel[dof] = 1e12
    with pytest.raises(da.SimulationDiverged, match="MuJoCo reported mjWARN_BADQ"):
        plant.step(np.zeros(task.robot.nv), 1)


def test_safety_stop_ends_the_run(nominal, nominal_task):
    res = da.simulate(
        nominal,
        "pid",
        seed=0,
        task=nominal_task,
        stop_on_safety=True,
        controller_params={"omega_n": 200.0, "zeta": 0.05},
    )
    assert res.info["safety_stop"] is not None
    assert not res.info["completed"]
    assert res.t[-1] < 20.0
