"""The friction grasp: statics from the friction cone, measured in MuJoCo; its bad input.

The statics runs hold the box in the air (no table) with the real plant, pads and contacts.
The robot is held by a fixture controller that sees the plant: MuJoCo's exact bias torques
(gravity, Coriolis), a stiff joint PD on the start pose, and the squeeze as ``J^T f`` along
the grasp axis at each tool, so the squeeze is the set-point (checked against the contact
forces) and the box's only support is friction at the pads.
"""

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

import dualarm as da
from dualarm.control.base import Controller, ControllerParams
from dualarm.run import prepare_run
from dualarm.scenario import load_scenario
from dualarm.sim import Episode, IdealSensor, run
from dualarm.tasks import build_handling_task
from dualarm.tasks.box import BoxSpec
from dualarm.tasks.grasp import (
    NOSLIP_ITERATIONS,
    PAD_SOLIMP,
    PadProbe,
    contact_force_n,
    pad_geom,
    pad_pair,
)
from dualarm.tasks.grasp_hold import quat_rows_to_matrices
from dualarm.tasks.grasp_setpoint import (
    auto_squeeze_n,
    load_share,
    needed_friction_n,
    patch_radius_m,
    plan_accel_mps2,
    twist_lever_m,
)
from dualarm.tasks.handling_metrics import compute_all, internal_force_series_n

G = 9.81
BOX = BoxSpec((0.3, 0.4, 0.25), 12.0, (0.0, 0.08, 0.0))
HOLD_S = 2.0
STILL_SLIP_MM = 0.1  # the bound: the box hangs still
SQUEEZE_REL_TOL = 0.03  # the contact's squeeze vs the set-point (the stiffness estimate)


def test_the_needed_squeeze_is_the_friction_cone():
    # m g / (2 mu) for an even share: the 65 N at mu 0.9 and 118 N at mu 0.5
    assert needed_friction_n(BOX, 0.9, 0.5, 0.0) == pytest.approx(12 * G / 1.8)
    assert needed_friction_n(BOX, 0.9, 0.5, 0.0) == pytest.approx(65.4, abs=0.05)
    assert needed_friction_n(BOX, 0.5, 0.5, 0.0) == pytest.approx(117.72, abs=0.01)
    assert needed_friction_n(BOX, 0.8, 0.7, 1.5) == pytest.approx(0.7 * 12 * (G + 1.5) / 0.8)
    assert auto_squeeze_n(BOX, 0.8, 0.7, 1.0, 0.5, 1.25) == pytest.approx(
        1.25 * 0.7 * 12 * (G + 1.5) / 0.8
    )


def test_the_load_share_is_the_lever_rule():
    grasp = {s: np.eye(4) for s in ("left", "right")}
    grasp["left"][:3, 3] = (0.0, 0.2, 0.0)
    grasp["right"][:3, 3] = (0.0, -0.2, 0.0)
    share = load_share(grasp, BOX)  # centre of mass 0.12 m from the left pad, 0.28 from the right
    assert share["left"] == pytest.approx(0.28 / 0.4)
    assert share["right"] == pytest.approx(0.12 / 0.4)


def test_the_twist_about_the_grasp_axis_counts_against_the_same_friction():
    # 12 kg, mu 0.8, the left pad's share 0.7, a = 1 m/s^2, levers 0.05 m (weight) and
    # 0.06 m (any load), corners 0.0566 m out: by hand, F = 0.7 * 12 * 10.81 = 90.80 N,
    # M = 0.7 * 12 * (9.81 * 0.05 + 1 * 0.06) = 4.624 N m, sqrt(F^2 + (M / r)^2) / mu
    r = patch_radius_m((0.08, 0.08))
    assert r == pytest.approx(0.04 * np.sqrt(2))
    shear, twist = 0.7 * 12 * (G + 1.0), 0.7 * 12 * (G * 0.05 + 1.0 * 0.06)
    expected = np.hypot(shear, twist / r) / 0.8
    got = needed_friction_n(BOX, 0.8, 0.7, 1.0, levers_m=(0.05, 0.06), patch_radius_m=r)
    assert got == pytest.approx(expected)
    assert got == pytest.approx(np.hypot(90.80, 81.74) / 0.8, rel=1e-3)
    # no lever, or an infinitely wide patch: the shear alone
    assert needed_friction_n(BOX, 0.8, 0.7, 1.0, levers_m=(0.05, 0.06)) == pytest.approx(
        shear / 0.8
    )
    assert needed_friction_n(BOX, 0.8, 0.7, 1.0, patch_radius_m=r) == pytest.approx(shear / 0.8)


def test_the_twist_levers_are_the_weight_s_and_any_load_s():
    grasp = {s: np.eye(4) for s in ("left", "right")}
    grasp["left"][:3, 3] = (0.0, 0.2, 0.0)
    grasp["right"][:3, 3] = (0.0, -0.2, 0.0)
    box = BoxSpec((0.3, 0.4, 0.25), 12.0, (0.05, 0.08, -0.03))
    level = np.eye(4)[None]
    weight, across = twist_lever_m(grasp, box, level)
    assert weight == pytest.approx(0.05)  # the weight twists by the offset across, not below
    assert across == pytest.approx(np.hypot(0.05, 0.03))
    rolled = np.eye(4)
    rolled[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # turned 90 deg about the box's x
    turned = twist_lever_m(grasp, box, np.stack([np.eye(4), rolled]))
    # rolled about x, the weight pulls along the box's -y (the grasp axis): no twist; the
    # level waypoint still has its 0.05 m
    assert turned == pytest.approx((0.05, across))
    pitched = np.eye(4)
    pitched[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # 90 deg about the grasp axis
    assert twist_lever_m(grasp, box, pitched[None])[0] == pytest.approx(0.03)


@pytest.fixture(scope="module")
def fast_vibration():
    return load_scenario("paper-fast-vibration").with_overrides({"task.grasp.mode": "friction"})


def test_auto_is_the_cone_at_the_planned_and_disturbing_accelerations(fast_vibration):
    task = build_handling_task(fast_vibration)
    durations = task.reference.segment_durations
    # the box path's worst acceleration, from the waypoints and the plan's durations
    rho = np.sqrt(np.max(BOX.inertia_kgm2()) / BOX.mass_kg)
    worst = 0.0
    for k, big_t in enumerate(durations):
        a, b = task.box_waypoints[k], task.box_waypoints[k + 1]
        angle = np.arccos(np.clip((np.trace(a[:3, :3].T @ b[:3, :3]) - 1) / 2, -1, 1))
        worst = max(worst, (np.linalg.norm(b[:3, 3] - a[:3, 3]) + rho * angle) * 4 / big_t**2)
    assert plan_accel_mps2(BOX, task.box_waypoints, durations) == pytest.approx(worst)
    # the set-point comes from the plan with the unsqueezed grasp, planned first: its
    # durations differ from the squeezed plan's by the IK's sub-millimetre change
    accel = task.friction.plan_accel_mps2
    assert accel == pytest.approx(worst, rel=1e-3)
    expected = 1.25 * 0.7 * 12.0 * (G + accel + 0.5) / 0.8  # vibration 0.5 m/s^2
    assert task.friction.squeeze_n == pytest.approx(expected)
    assert task.friction.squeeze_n <= fast_vibration.safety.grip_force_limit_n


def test_the_reference_pose_squeezes_the_box_with_the_set_point(fast_vibration):
    # the plant at the pick pose (the squeezed grasp's IK), the box at its planned pose: each
    # pad's static contact force (MuJoCo's own aref / R) is the set-point
    task = build_handling_task(fast_vibration)
    plant = prepare_run(fast_vibration, "pid", task=task).plant
    plant.reset(task.q0)
    task.initialize(plant, np.random.default_rng(0))
    forces = contact_force_n(plant.model, plant.data)
    for side in ("left", "right"):
        assert forces[side][0] == pytest.approx(task.friction.squeeze_n, rel=0.01)
        # about 1 mm deep, at the edge of the impedance's width (where the law turns linear)
        assert forces[side][1] == pytest.approx(task.friction.offset_m[side], rel=0.05)


def test_the_contact_law_is_linear_beyond_the_impedance_width_and_softer_within(fast_vibration):
    task = build_handling_task(fast_vibration)
    f = task.friction
    probe = PadProbe(task.robot, task.box, f.grasp, f.normal_box, f.section, 0.0005)
    width_m = PAD_SOLIMP[2]
    deep, k_deep = probe.squeeze(400.0)  # ~2.6 mm
    deeper, _ = probe.squeeze(800.0)
    shallow, k_shallow = probe.squeeze(20.0)
    for side in ("left", "right"):
        assert deep[side] > width_m
        # beyond the width: f = k d_max^2 r / ((1 - d_max) A), through the origin
        assert deeper[side] == pytest.approx(2.0 * deep[side], rel=1e-5)
        assert k_deep[side] == pytest.approx(400.0 / deep[side], rel=1e-4)
        # within it the impedance is lower: deeper than the linear law, and softer
        assert shallow[side] < width_m
        assert shallow[side] > 1.2 * 20.0 / k_deep[side]
        assert k_shallow[side] < 0.9 * k_deep[side]


def test_auto_counts_the_twist_of_a_centre_of_mass_off_the_grasp_axis(fast_vibration):
    # the shipped box's centre of mass is on the grasp axis (no lever); 6 cm forward and 3 cm
    # below it the weight twists the level box by its 6 cm, a load in any direction by 6.7 cm
    # (6 kg: the 12 kg box would need more than the 200 N grip limit)
    com = (0.06, 0.08, -0.03)
    off_axis = {"task.box_com_offset_m": com, "task.box_mass_kg": 6.0}
    task = build_handling_task(fast_vibration.with_overrides(off_axis))
    box = BoxSpec(BOX.size_m, 6.0, com)
    grasp = task.friction.grasp
    levers = twist_lever_m(grasp, box, task.box_waypoints)
    assert levers == pytest.approx((0.06, np.hypot(0.06, 0.03)))
    share, accel = max(task.friction.share.values()), task.friction.plan_accel_mps2
    r = patch_radius_m((0.08, 0.08))
    expected = auto_squeeze_n(box, 0.8, share, accel, 0.5, 1.25, levers, r)
    assert task.friction.squeeze_n == pytest.approx(expected)
    # against the shear alone: the factor sqrt(1 + (M / (F r))^2), M / F the load's lever
    shear_only = auto_squeeze_n(box, 0.8, share, accel, 0.5, 1.25)
    a = accel + 0.5
    lever = (G * 0.06 + a * np.hypot(0.06, 0.03)) / (G + a)
    assert task.friction.squeeze_n / shear_only == pytest.approx(np.hypot(1.0, lever / r))
    assert task.friction.squeeze_n / shear_only > 1.4


def test_the_pads_are_explicit_contact_pairs(fast_vibration):
    task = build_handling_task(fast_vibration)
    model = prepare_run(fast_vibration, "pid", task=task).plant.model
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert model.opt.noslip_iterations == NOSLIP_ITERATIONS
    assert model.npair == 3  # the table and the two pads; nothing else collides
    assert (model.geom_contype == 0).all() and (model.geom_conaffinity == 0).all()
    for side in ("left", "right"):
        pair = model.pair(pad_pair(side))
        assert int(pair.geom1[0]) == model.geom(pad_geom(side)).id
        assert int(pair.dim[0]) == 3
        np.testing.assert_allclose(pair.friction[:2], 0.8)
    # the weld grasp is the default, and unchanged: no pads
    weld = build_handling_task(load_scenario("paper-fast-vibration"))
    assert weld.friction is None
    assert prepare_run("paper-fast-vibration", "pid", task=weld).plant.model.npair == 1


class Hold(Controller):
    """Fixture: exact bias torques, a stiff PD on q0 and the squeeze ``J^T f`` (sees the plant)."""

    name = "hold"

    def __init__(self, robot, plant, q0, squeeze_n):
        super().__init__(robot, 0.001, None, ControllerParams())
        self.plant, self.q0, self.squeeze_n = plant, np.array(q0), float(squeeze_n)
        model = plant.model
        self.dof = np.array([model.joint(n).dofadr[0] for n in robot.joint_names])
        self.tools = [model.body(robot.tool_frames[s]).id for s in ("left", "right")]

    def _compute(self, q, v, q_d, v_d, a_d):
        model, data = self.plant.model, self.plant.data
        tau = data.qfrc_bias[self.dof] + 2000.0 * (self.q0 - q) - 100.0 * v
        p_l, p_r = data.xpos[self.tools[0]], data.xpos[self.tools[1]]
        u = (p_l - p_r) / np.linalg.norm(p_l - p_r)  # right -> left
        for body, sign in zip(self.tools, (-1.0, 1.0)):  # each pad pushes toward the other
            jac = np.zeros((3, model.nv))
            mujoco.mj_jacBody(model, data, jac, None, body)
            tau = tau + jac[:, self.dof].T @ (sign * self.squeeze_n * u)
        return self._limited(tau)


@dataclass(frozen=True)
class Hang:
    res: da.SimResult
    metrics: dict
    squeeze_n: float


def hang(squeeze_n, com_offset_m=None):
    overrides = {
        "task.grasp.mode": "friction",
        "task.table": False,
        "task.grasp.squeeze_n": squeeze_n,
        "task.dwell_s": [HOLD_S + 1.0, 1.5, 1.5, 2.0],
    }
    if com_offset_m is not None:
        overrides["task.box_com_offset_m"] = list(com_offset_m)
    scn = load_scenario("paper-nominal").with_overrides(overrides)
    task = build_handling_task(scn)
    setup = prepare_run(scn, "pid", task=task)
    ctrl = Hold(task.robot, setup.plant, task.q0, squeeze_n)
    episode = Episode(
        setup.plant,
        ctrl,
        task,
        IdealSensor(task.robot.nv),
        setup.episode.timing,
        setup.safety,
        duration_s=HOLD_S,
    )
    res = run(episode, seed=0)
    return Hang(res, compute_all(res), squeeze_n)


NEEDED_N = needed_friction_n(BOX, 0.8, 0.7, 0.0)  # the left pad carries 0.7 of the weight


def test_with_the_set_point_squeeze_the_box_hangs_still():
    held = hang(1.25 * NEEDED_N)  # what "auto" asks for a box at rest
    m = held.metrics
    assert m["slip_max_mm"] < STILL_SLIP_MM
    assert m["box_dropped"] == 0.0
    assert m["friction_margin_min"] > 1.0
    assert m["squeeze_setpoint_n"] == pytest.approx(1.25 * NEEDED_N)
    # MuJoCo's contact forces squeeze the box with the set-point
    f_int = internal_force_series_n(held.res)
    np.testing.assert_allclose(f_int, held.squeeze_n, rtol=SQUEEZE_REL_TOL)
    # and carry its weight: the pads' vertical forces sum to m g
    lift = held.res.channels["wrench_left"][:, 2] + held.res.channels["wrench_right"][:, 2]
    np.testing.assert_allclose(lift, 12.0 * G, rtol=0.01)
    assert held.res.info["safety_stop"] is None


def test_a_centre_of_mass_across_the_grasp_axis_needs_the_twist_counted():
    # 12 cm across the axis (along the box's x; the grasp axis is its y): the weight twists
    # the box about the axis by 14.1 N m. 1.25 x the shear alone (what "auto" asked before it
    # counted the twist, enough for the box centred: 84 N holds it there) lets it turn in the
    # pads; the set-point that counts the twist holds it still.
    com = (0.12, 0.0, 0.0)
    box = BoxSpec(BOX.size_m, 12.0, com)
    r = patch_radius_m((0.08, 0.08))
    shear_only = needed_friction_n(box, 0.8, 0.5, 0.0)
    with_twist = needed_friction_n(box, 0.8, 0.5, 0.0, levers_m=(0.12, 0.12), patch_radius_m=r)
    assert with_twist == pytest.approx(np.hypot(1.0, 0.12 / r) * shear_only)
    turned = hang(1.25 * shear_only, com)
    assert turned.metrics["slip_max_mm"] > 10 * STILL_SLIP_MM
    held = hang(with_twist, com)  # 172 N, within the 200 N grip limit
    assert held.metrics["slip_max_mm"] < STILL_SLIP_MM
    assert held.metrics["box_dropped"] == 0.0
    assert held.res.info["safety_stop"] is None


def test_with_half_the_needed_squeeze_it_slips():
    # even the best split (half the weight per pad) needs m g / (2 mu) = 73.6 N
    half = hang(0.5 * needed_friction_n(BOX, 0.8, 0.5, 0.0))
    assert half.metrics["slip_max_mm"] > 100 * STILL_SLIP_MM
    assert half.metrics["friction_margin_min"] < 1.0 + 1e-6


def test_with_zero_squeeze_it_drops():
    dropped = hang(0.0)
    assert dropped.metrics["box_dropped"] == 1.0
    assert dropped.res.info["safety_stop"]["reason"] == "dropped"
    z = dropped.res.channels["box_pose"][:, 2]
    assert z[0] - z[-1] > 0.5 * G * HOLD_S**2 * 0.9  # free fall


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"task.grasp.friction": 0.0}, r"task\.grasp\.friction: .*must be a finite number > 0"),
        ({"task.grasp.friction": -0.5}, r"task\.grasp\.friction: .*got -0\.5"),
        ({"task.grasp.squeeze_n": -1.0}, r"task\.grasp\.squeeze_n: .*>= 0 or 'auto'; got -1\.0"),
        ({"task.grasp.squeeze_n": "lots"}, r"task\.grasp\.squeeze_n: "),
        ({"task.grasp.mode": "glue"}, r"task\.grasp\.mode: "),
    ],
)
def test_bad_grasp_input_is_a_config_error(overrides, match):
    with pytest.raises(da.ConfigError, match=match):
        load_scenario("paper-fast-nominal", overrides={"task.grasp.mode": "friction", **overrides})


def test_an_auto_set_point_above_the_grip_limit_is_a_config_error():
    scn = load_scenario(
        "paper-fast-nominal",
        overrides={"task.grasp.mode": "friction", "task.grasp.friction": 0.3},
    )
    with pytest.raises(
        da.ConfigError,
        match=r"task\.grasp\.squeeze_n = 'auto' asks for .* above safety\.grip_force_limit_n = 200",
    ):
        build_handling_task(scn)


def hang_from_start(squeeze_n, duration_s):
    """As :func:`hang`, without the settle: the safety checks see the grasp from t = 0.

    The fixture's start (the pads pressed into the box at reset) jerks the joints: the
    acceleration stop is set out of the way, so the grasp's own events are what is tested.
    """
    scn = load_scenario("paper-nominal").with_overrides(
        {
            "task.grasp.mode": "friction",
            "task.table": False,
            "task.grasp.squeeze_n": squeeze_n,
            "task.dwell_s": [HOLD_S + 1.0, 1.5, 1.5, 2.0],
            "timing.settle_s": 0.0,
            "safety.accel_stop_ratio": 1e6,
        }
    )
    task = build_handling_task(scn)
    setup = prepare_run(scn, "pid", task=task)
    ctrl = Hold(task.robot, setup.plant, task.q0, squeeze_n)
    episode = Episode(
        setup.plant,
        ctrl,
        task,
        IdealSensor(task.robot.nv),
        setup.episode.timing,
        setup.safety,
        duration_s=duration_s,
    )
    return run(episode, seed=0), scn


def test_a_squeeze_above_the_grip_limit_for_too_long_is_a_safety_event():
    res, scn = hang_from_start(210.0, 0.3)  # the limit is 200 N; held without slipping
    event = res.info["safety_stop"]
    assert event["reason"] == "grip_force"
    assert event["value"] > scn.safety.grip_force_limit_n
    # a violation counts once it has lasted longer than task.grasp.violation_stop_s
    squeeze = pad_squeeze_n(res, "left")
    first = float(res.t[np.flatnonzero(squeeze > scn.safety.grip_force_limit_n)[0]])
    assert event["t"] > first + scn.task.grasp.violation_stop_s


def pad_squeeze_n(res, side):
    """A pad's push on the box along its face's inward normal [N] (the box's +-y face)."""
    normal_box = np.array([0.0, 1.0 if side == "left" else -1.0, 0.0])
    rot = quat_rows_to_matrices(res.channels["box_pose"][:, 3:])
    normal_w = rot @ normal_box
    return -np.einsum("ti,ti->t", res.channels[f"wrench_{side}"][:, :3], normal_w)


def test_the_grip_limit_is_on_the_squeeze_not_on_the_shear_friction_carries():
    # 195 N of squeeze, under the 200 N limit; with the weight's shear on top (the left pad
    # carries 0.59 of it) the pad's whole force is 206 N, above it. No grip-force event.
    held = hang(195.0)
    limit = 200.0
    total = np.linalg.norm(held.res.channels["wrench_left"][:, :3], axis=1)
    assert (total > limit).all()
    assert (pad_squeeze_n(held.res, "left") < limit).all()
    assert held.res.info["safety_stop"] is None


def test_a_pad_outside_its_friction_cone_for_too_long_is_a_safety_event():
    # 0.9 of the least squeeze for the best split: the box slides down through the pads
    res, scn = hang_from_start(0.9 * needed_friction_n(BOX, 0.8, 0.5, 0.0), 0.3)
    event = res.info["safety_stop"]
    assert event["reason"] == "friction_cone"
    assert event["value"] < 1.01
    assert event["t"] > scn.task.grasp.violation_stop_s
