"""Internal-force regulation: the grasp matrix's algebra, the null space, the two sensings.

The grasp-matrix tests are exact algebra (known answer; random wrenches). The null-space test
applies the layer's squeeze torque ``J^T w_int`` to a held box in MuJoCo and compares its
effect on the box's acceleration with its effect on the squeeze, both from MuJoCo's contact
solution. The sensing tests compare the layer's measured squeeze, F/T and sensorless, with
the squeeze of MuJoCo's contact forces on the pick and lift of paper-fast-nominal.
"""

import mujoco
import numpy as np
import pytest

import dualarm as da
from dualarm.control.base import Controller, ControllerParams
from dualarm.control.grasp_matrix import (
    grasp_matrix,
    internal_squeeze_wrench,
    share_inverse,
    split_wrenches,
    squeeze_n,
)
from dualarm.control.internal_force import (
    InternalForceLayer,
    InternalForceParams,
    resolve_internal_force,
)
from dualarm.dynamics import Dynamics
from dualarm.run import prepare_run
from dualarm.scenario import load_scenario
from dualarm.sim import Episode, Hook
from dualarm.sim import run as run_episode
from dualarm.tasks import build_handling_task
from dualarm.tasks.grasp import pad_geom
from dualarm.tasks.handling_metrics import compute_all

G = 9.81
P_L, P_R, COM = np.array([0.0, 0.2, 0.0]), np.array([0.0, -0.2, 0.0]), np.array([0.0, 0.08, 0.0])


def test_the_split_of_a_known_grasp():
    """A 12 kg box with its centre of mass 0.08 m toward the left, held with a 50 N squeeze."""
    m, s = 12.0, 50.0
    share = 0.28 / 0.4  # the lever rule
    w_l = np.array([0.0, -s, share * m * G, 0.0, 0.0, 0.0])  # the left pad pushes toward -y
    w_r = np.array([0.0, s, (1 - share) * m * G, 0.0, 0.0, 0.0])
    w = np.r_[w_l, w_r]
    g = grasp_matrix(P_L, P_R, COM)
    split = split_wrenches(w, g, share_inverse(P_L, P_R, COM, share))
    np.testing.assert_allclose(split.net, [0.0, 0.0, m * G, 0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(
        split.shared,
        [0, 0, share * m * G, 0, 0, 0, 0, 0, (1 - share) * m * G, 0, 0, 0],
        atol=1e-12,
    )
    np.testing.assert_allclose(split.internal, internal_squeeze_wrench(s, P_L, P_R), atol=1e-12)
    np.testing.assert_allclose(split.shared + split.internal, w, atol=1e-12)  # reconstructs
    assert squeeze_n(split.internal, P_L, P_R) == pytest.approx(s, abs=1e-12)
    # an even split of the same weight is not the centre of mass's: it has an internal shear
    even = np.r_[[0, -s, 0.5 * m * G, 0, 0, 0], [0, s, 0.5 * m * G, 0, 0, 0]]
    shear = split_wrenches(even, g, share_inverse(P_L, P_R, COM, share)).internal
    assert shear[2] == pytest.approx((0.5 - share) * m * G)
    assert shear[8] == pytest.approx(-(0.5 - share) * m * G)


def test_the_internal_part_is_invisible_to_the_net_wrench():
    rng = np.random.default_rng(3)
    for _ in range(20):
        p_l, p_r, c = rng.normal(size=(3, 3))
        share = float(rng.uniform())
        g = grasp_matrix(p_l, p_r, c)
        g_inv = share_inverse(p_l, p_r, c, share)
        np.testing.assert_allclose(g @ g_inv, np.eye(6), atol=1e-12)
        w = rng.normal(scale=50.0, size=12)
        split = split_wrenches(w, g, g_inv)
        np.testing.assert_allclose(g @ split.internal, np.zeros(6), atol=1e-10)
        np.testing.assert_allclose(g @ split.shared, g @ w, atol=1e-10)
        np.testing.assert_allclose(split.shared + split.internal, w, atol=1e-12)
        np.testing.assert_allclose(g @ internal_squeeze_wrench(30.0, p_l, p_r), 0.0, atol=1e-10)


def test_the_layer_is_on_with_a_friction_grasp():
    assert resolve_internal_force("auto", True) is True
    assert resolve_internal_force("auto", False) is False
    assert resolve_internal_force(False, True) is False
    with pytest.raises(da.ConfigError, match="internal_force = true needs a friction grasp"):
        resolve_internal_force(True, False)
    with pytest.raises(da.ConfigError, match=r"internal_force = 'yes'; valid: 'auto'"):
        resolve_internal_force("yes", True)
    scn = load_scenario("paper-fast-nominal")
    weld = build_handling_task(scn)
    assert not isinstance(prepare_run(scn, "pid", task=weld).controller, InternalForceLayer)
    friction = scn.with_overrides({"task.grasp.mode": "friction"})
    task = build_handling_task(friction)
    assert isinstance(prepare_run(friction, "pid", task=task).controller, InternalForceLayer)
    off = prepare_run(friction, "pid", task=task, controller_params={"internal_force": False})
    assert not isinstance(off.controller, InternalForceLayer)
    with pytest.raises(da.ConfigError, match="needs a friction grasp"):
        prepare_run(scn, "pid", task=weld, controller_params={"internal_force": True})
    # a scenario's controller table may set it for any controller
    table_off = friction.with_overrides({"controllers.pid.internal_force": False})
    assert not isinstance(prepare_run(table_off, "pid", task=task).controller, InternalForceLayer)
    bad = friction.with_overrides({"controllers.pid.internal_force": "sometimes"})
    with pytest.raises(da.ConfigError, match=r"internal_force = 'sometimes'; valid"):
        prepare_run(bad, "pid", task=task)


def squeeze_torque(dyn, q, squeeze):
    """The layer's torque for a pure squeeze: ``J^T w_int`` (Pinocchio tool Jacobians)."""
    poses = dyn.tool_poses(q)
    w = internal_squeeze_wrench(squeeze, poses["left"][:3, 3], poses["right"][:3, 3])
    jac = np.vstack([dyn.frame_jacobian(q, "left"), dyn.frame_jacobian(q, "right")])
    return jac.T @ w


def contact_forces(model, data):
    """Each pad's summed contact force on the box [N], world frame, (2, 3)."""
    forces = np.zeros((2, 3))
    force6 = np.zeros(6)
    pads = [model.geom(pad_geom(s)).id for s in ("left", "right")]
    for i in range(data.ncon):
        c = data.contact[i]
        if int(c.geom1) in pads:
            mujoco.mj_contactForce(model, data, i, force6)
            forces[pads.index(int(c.geom1))] += c.frame.reshape(3, 3).T @ force6[:3]
    return forces


SQUEEZE_N = 130.0
STEP_N = 20.0  # the step in the squeeze torque
RESPONSE_S = 0.1  # the window: two time constants of the layer's integral (1 / 20 1/s)


class HeldBox:
    """A box hanging in the pads of the real plant; the robot held by a fixture controller.

    The fixture sees MuJoCo: exact bias torques, a stiff joint PD on q0, and the squeeze as
    the layer makes it, ``J^T w_int``. :meth:`step_response` runs copies of the state with
    and without an extra squeeze torque.
    """

    def __init__(self):
        scn = load_scenario("paper-nominal").with_overrides(
            {
                "task.grasp.mode": "friction",
                "task.table": False,
                "task.grasp.squeeze_n": SQUEEZE_N,
                "timing.settle_s": 0.5,
            }
        )
        self.task = task = build_handling_task(scn)
        setup = prepare_run(scn, "pid", task=task)
        self.plant = plant = setup.plant
        self.model = model = plant.model
        names = task.robot.joint_names
        self.dof = np.array([model.joint(n).dofadr[0] for n in names])
        self.qadr = np.array([model.joint(n).qposadr[0] for n in names])
        self.box_dof = model.joint("box_free").dofadr[0]
        self.dyn = Dynamics(task.robot)
        self.data = mujoco.MjData(model)
        plant.reset(task.q0)
        task.initialize(plant, np.random.default_rng(0))
        self.data = plant.data
        self.run(self.data, 0.0, 500)  # 0.5 s: the box settles in the pads, at rest
        tools = [model.body(task.robot.tool_frames[s]).id for s in ("left", "right")]
        p = self.data.xpos[tools]
        self.u = (p[0] - p[1]) / np.linalg.norm(p[0] - p[1])

    def torque(self, data, extra_n):
        q, v = data.qpos[self.qadr].copy(), data.qvel[self.dof].copy()
        tau = data.qfrc_bias[self.dof] + 2000.0 * (self.task.q0 - q) - 100.0 * v
        return tau + squeeze_torque(self.dyn, q, SQUEEZE_N + extra_n)

    def run(self, data, extra_n, n_control, probe=None):
        """n_control periods of 1 ms (2 physics steps each); probe(data) after each."""
        tau_max = self.task.robot.limits.tau_max
        for _ in range(n_control):
            mujoco.mj_forward(self.model, data)
            data.ctrl[self.plant.actuators] = np.clip(self.torque(data, extra_n), -tau_max, tau_max)
            for _ in range(2):
                mujoco.mj_step(self.model, data)
            if probe is not None:
                probe(data)

    def step_response(self, extra_n, n_control):
        """Box velocity after n_control periods and the mean squeeze over them."""
        data = mujoco.MjData(self.model)
        data.qpos[:], data.qvel[:], data.time = self.data.qpos, self.data.qvel, self.data.time
        squeeze = []

        def probe(d):
            f = contact_forces(self.model, d)
            squeeze.append(0.5 * (f[1] - f[0]) @ self.u)

        self.run(data, extra_n, n_control, probe)
        return data.qvel[self.box_dof : self.box_dof + 6].copy(), float(np.mean(squeeze))


@pytest.fixture(scope="module")
def held():
    return HeldBox()


def test_the_squeeze_torque_does_not_move_the_box(held):
    """J^T w_int changes the box's mean acceleration by < 1 % of its effect on the squeeze."""
    model = held.model
    mass = model.body_mass[model.body("box").id]
    inertia = float(model.body_inertia[model.body("box").id].max())
    half_span = 0.5 * 0.4  # the pads' distance from the box centre [m]
    n = int(round(RESPONSE_S / 0.001))
    v0, s0 = held.step_response(0.0, n)
    v1, s1 = held.step_response(STEP_N, n)
    d_squeeze = s1 - s0
    assert d_squeeze > 0.9 * STEP_N  # the torque reaches the contacts as squeeze
    d_force = mass * np.linalg.norm(v1[:3] - v0[:3]) / RESPONSE_S  # m * mean accel change
    d_moment = inertia * np.linalg.norm(v1[3:] - v0[3:]) / RESPONSE_S / half_span
    assert d_force < 0.01 * d_squeeze
    assert d_moment < 0.01 * d_squeeze


def test_a_net_push_of_the_same_size_does_move_the_box(held):
    """The contrast: ``J^T`` of a wrench with a net force (both tools push along u)."""
    model = held.model
    mass = model.body_mass[model.body("box").id]
    n = int(round(RESPONSE_S / 0.001))
    v0, _ = held.step_response(0.0, n)
    q = held.data.qpos[held.qadr].copy()
    push = np.zeros(12)
    push[0:3] = push[6:9] = STEP_N * held.u  # net 2 x 20 N along u
    jac = np.vstack([held.dyn.frame_jacobian(q, "left"), held.dyn.frame_jacobian(q, "right")])
    extra = jac.T @ push
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:], data.time = held.data.qpos, held.data.qvel, held.data.time
    tau_max = held.task.robot.limits.tau_max
    for _ in range(n):
        mujoco.mj_forward(model, data)
        tau = held.torque(data, 0.0) + extra
        data.ctrl[held.plant.actuators] = np.clip(tau, -tau_max, tau_max)
        for _ in range(2):
            mujoco.mj_step(model, data)
    v1 = data.qvel[held.box_dof : held.box_dof + 3]
    assert mass * np.linalg.norm(v1 - v0[:3]) / RESPONSE_S > 0.1 * 2 * STEP_N


class SqueezeProbe(Hook):
    """The layer's measured squeeze at each recorded step (the state at the last step's end)."""

    def __init__(self):
        self.k, self.measured = [], []

    def on_step(self, episode, step):
        if step.k >= 1:
            self.k.append(step.k)
            self.measured.append(episode.controller.squeeze_meas_n)


def truth_squeeze(res, k, share_left):
    """The squeeze of the CoM-shared split of MuJoCo's pad forces at record rows k."""
    out = []
    for j in k:
        w = np.r_[res.channels["wrench_left"][j], res.channels["wrench_right"][j]]
        p_l, p_r = res.channels["tool_pos_left"][j], res.channels["tool_pos_right"][j]
        w = w.copy()
        w[3:6] = w[9:12] = 0.0  # the squeeze needs the forces only
        pose = res.channels["box_pose"][j]
        c = pose[:3]  # any reference point gives the same internal forces
        split = split_wrenches(w, grasp_matrix(p_l, p_r, c), share_inverse(p_l, p_r, c, share_left))
        out.append(squeeze_n(split.internal, p_l, p_r))
    return np.array(out)


FT_RMS_BOUND_N = 1.0  # the F/T path (noise 0.2 N, 100 Hz filter, one period old): 0.65 N
FT_MAX_BOUND_N = 4.0  # measured 2.5 N
SENSORLESS_RMS_BOUND = 0.05  # x the set-point, sensorless (model and friction errors): 2.5 %
SENSORLESS_MAX_BOUND = 0.10  # x the set-point: measured 8.4 %


@pytest.mark.slow
@pytest.mark.parametrize("sensing", ["ft", "sensorless"])
def test_the_measured_squeeze_against_mujocos_contact_forces(sensing):
    scn = load_scenario("paper-fast-nominal").with_overrides(
        {"task.grasp.mode": "friction", "task.grasp.sensing": sensing}
    )
    task = build_handling_task(scn)
    setup = prepare_run(scn, "composite", task=task)
    probe = SqueezeProbe()
    t_end = float(task.reference.segment_start_times[1])  # the pick dwell, lift, rest
    episode = Episode(
        setup.plant,
        setup.controller,
        task,
        setup.sensor,
        setup.episode.timing,
        setup.safety,
        duration_s=t_end,
    )
    res = run_episode(episode, [probe], seed=0)
    k = np.asarray(probe.k) - 1  # measured at step k: the state recorded at the end of k - 1
    error = np.asarray(probe.measured) - truth_squeeze(res, k, task.friction.share["left"])
    rms, worst = float(np.sqrt(np.mean(error**2))), float(np.abs(error).max())
    setpoint = task.friction.squeeze_n
    if sensing == "ft":
        assert rms < FT_RMS_BOUND_N
        assert worst < FT_MAX_BOUND_N
    else:
        assert rms < SENSORLESS_RMS_BOUND * setpoint
        assert worst < SENSORLESS_MAX_BOUND * setpoint
    # and the regulation holds the set-point through the lift
    metrics = compute_all(res)
    assert metrics["box_dropped"] == 0.0
    assert metrics["internal_force_error_rms_n"] < 0.1 * setpoint


class ZeroTorque(Controller):
    """Fixture: an inner controller that adds nothing, so the layer's torque is ``J^T w_cmd``."""

    name = "zero"

    def _compute(self, q, v, q_d, v_d, a_d):
        return self._limited(np.zeros(self.nv))


class FixedWrenches:
    """Fixture: a wrench source that always reads the same two tool wrenches (2, 6)."""

    def __init__(self, wrench):
        self.wrench = np.asarray(wrench, dtype=float)

    def reset(self):
        pass

    def measure(self, q, v, tau, kinematics):
        return self.wrench.copy()


def test_the_twist_about_the_grasp_axis_is_integrated_with_its_own_gain():
    # measured: the set-point squeeze, less an internal error of 1 N m of twist about the grasp
    # axis (moments +u, -u) and 1 N m of tilt across it (+w, -w). With kp = 0, one step puts
    # into the command w_set + dt (ki e_tilt + ki_twist e_twist): the twist at 100 /s, the rest
    # at 20 /s. The command is read back from the torque J^T w_cmd.
    scn = load_scenario("paper-fast-nominal", overrides={"task.grasp.mode": "friction"})
    task = build_handling_task(scn)
    built = prepare_run(scn, "pid", task=task).controller
    dyn, frames = built.dynamics, built.frames
    q = np.asarray(task.q0, dtype=float)
    poses = dyn.tool_poses(q)
    p_l, p_r = poses["left"][:3, 3], poses["right"][:3, 3]
    u = (p_l - p_r) / np.linalg.norm(p_l - p_r)
    w = np.cross(u, [0.0, 0.0, 1.0])
    w /= np.linalg.norm(w)
    e_twist = np.r_[0, 0, 0, u, 0, 0, 0, -u]
    e_tilt = np.r_[0, 0, 0, w, 0, 0, 0, -w]
    w_set = internal_squeeze_wrench(frames.squeeze_n, p_l, p_r)
    measured = (w_set - e_twist - e_tilt).reshape(2, 6)
    inner = ZeroTorque(built.robot, built.control_dt_s, None, ControllerParams())
    params = InternalForceParams(kp=0.0, ki_per_s=20.0, ki_twist_per_s=100.0)
    layer = InternalForceLayer(inner, frames, FixedWrenches(measured), dyn, params)
    zeros = np.zeros_like(q)
    tau = layer.compute(0.0, q, zeros, q, zeros, zeros)
    jac = np.vstack([dyn.frame_jacobian(q, "left"), dyn.frame_jacobian(q, "right")])
    w_cmd = np.linalg.lstsq(jac.T, tau, rcond=None)[0]
    dt = built.control_dt_s
    np.testing.assert_allclose(w_cmd, w_set + dt * (20.0 * e_tilt + 100.0 * e_twist), atol=1e-9)
    with pytest.raises(da.ConfigError, match="ki_twist_per_s must be >= 0"):
        InternalForceParams(ki_twist_per_s=-1.0)
