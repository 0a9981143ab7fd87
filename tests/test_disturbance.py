"""Disturbances as physics: the half-sine shock, the payload step, and the record-time clock."""

import numpy as np
import pytest

import dualarm as da
from dualarm.control import make_controller
from dualarm.errors import ConfigError
from dualarm.run import prepare_run
from dualarm.sim import (
    PAYLOAD_BODY,
    Disturbance,
    DisturbanceSection,
    Episode,
    Hook,
    MismatchSection,
    PayloadStep,
    PayloadStepSection,
    Plant,
    Shock,
    ShockSection,
    Vibration,
    run,
)
from dualarm.tasks import BoxSpec, HandlingTask, build_handling_task, controller_model
from dualarm.tasks.box import BOX_BODY

NO_MISMATCH = MismatchSection(mass_scale_range=(1.0, 1.0))
DT = 5e-4
G = np.array([0.0, 0.0, -9.81])


@pytest.fixture(scope="module")
def task():
    # the box held by the grippers from the start (no table): these tests weigh the held box
    return build_handling_task(da.load_scenario("paper-nominal", overrides={"task.table": False}))


def only(shock=None, payload=None):
    return Disturbance(Vibration.none(), shock or Shock.none(), payload or PayloadStep.none())


def held_plant(task, disturbance):
    plant = Plant(task.robot, DT, NO_MISMATCH, disturbance=disturbance, world=task)
    plant.reset(task.q0)
    task.initialize(plant, np.random.default_rng(0))
    return plant


def half_sine(t, peak, t0, duration):
    tau = np.asarray(t) - t0
    inside = (tau >= 0) & (tau <= duration)
    return np.where(inside, peak * np.sin(np.pi * np.clip(tau, 0, duration) / duration), 0.0)


# ------------------------------------------------------------------------------ shock


def test_shock_is_the_half_sine_closed_form():
    shock = Shock.from_section(
        ShockSection(peak_mps2=5.0, duration_s=0.05, at_s=1.2, direction=(0.0, 3.0, 4.0))
    )
    d = np.array([0.0, 0.6, 0.8])
    ts = np.array([0.0, 1.19999, 1.2, 1.2125, 1.225, 1.2375, 1.25, 1.25001, 3.0])
    got = np.array([shock.base_acceleration(t) for t in ts])
    expected = half_sine(ts, 5.0, 1.2, 0.05)[:, None] * d
    np.testing.assert_allclose(got, expected, atol=1e-12)
    assert got[4] == pytest.approx(5.0 * d)  # the peak, mid-pulse
    assert not got[[0, 1, 7, 8]].any()  # zero outside the window
    # the base's velocity change is the pulse's area, 2 A T / pi
    fine = np.linspace(1.2, 1.25, 20001)
    area = np.trapezoid([shock.base_acceleration(t)[2] for t in fine], fine)
    assert area == pytest.approx(2 * 5.0 * 0.05 / np.pi * 0.8, rel=1e-6)


def test_shock_is_off_by_default():
    assert not Shock.from_section(DisturbanceSection().shock).active
    assert not Disturbance.from_section(DisturbanceSection()).moves_base


def test_the_plant_applies_the_shock_at_every_physics_step(sda10):
    """The gravity of each physics step is g - a_base at that step's start, for every step."""
    shock = Shock.from_section(ShockSection(peak_mps2=5.0, duration_s=0.05, at_s=0.01))
    plant = Plant(sda10, DT, NO_MISMATCH, disturbance=only(shock=shock))
    plant.reset(sda10.pose("home"))
    starts, gravity = [], []
    for _ in range(160):  # 80 ms: before, through and after the 50 ms pulse
        starts.append(plant.time_s)
        plant.step(np.zeros(sda10.nv), 1)
        gravity.append(plant.model.opt.gravity.copy())
    starts, gravity = np.array(starts), np.array(gravity)
    expected = G - half_sine(starts, 5.0, 0.01, 0.05)[:, None] * np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(gravity, expected, atol=1e-9)
    assert gravity[:, 2].min() == pytest.approx(-14.81, abs=1e-3)  # the peak is sampled


def _weld_load(task, plant, n_steps, shock=None):
    """Hold the box still at q0 (computed torque on a model that knows the box) for n_steps
    control periods; return the record times [s] and the welds' vertical force on the box [N].

    With ``shock``, the model's gravity follows the shocked base (the controller is told).
    """
    model = controller_model(task, True)
    ctrl = make_controller("computed_torque", task.robot, 1e-3, model=model, omega_n=60.0)
    z = np.zeros(task.robot.nv)
    times, fz = [], []
    for _ in range(n_steps):
        if shock is not None:
            model.gravity_vector = G - shock.base_acceleration(plant.time_s + 0.5e-3)
        tau = ctrl.compute(plant.time_s, plant.q, plant.v, task.q0, z, z)
        plant.step(tau, 2)
        w = task.after_step(plant, plant.time_s)
        times.append(plant.time_s)
        fz.append(w["wrench_left"][2] + w["wrench_right"][2])
    return np.array(times), np.array(fz)


def test_a_shocked_base_pushes_the_held_box_with_its_peak(task):
    """Held still through the pulse, the welds carry m (g + a_base(t)): the shock is physical."""
    shock = Shock.from_section(ShockSection(peak_mps2=5.0, duration_s=0.05, at_s=0.3))
    plant = held_plant(task, only(shock=shock))
    t, f = _weld_load(task, plant, 400, shock)
    m = task.box.mass_kg
    before = f[(t > 0.2) & (t < 0.3)]
    assert before.mean() == pytest.approx(m * 9.81, rel=0.01)
    mid = f[np.argmin(np.abs(t - 0.325))]
    assert mid == pytest.approx(m * (9.81 + 5.0), rel=0.03)


# ------------------------------------------------------------------------------ payload step


def test_the_default_payload_body_is_the_handling_box():
    assert PAYLOAD_BODY == BOX_BODY
    assert not PayloadStep.from_section(DisturbanceSection().payload_step).active


@pytest.mark.parametrize("at_s, first_step", [(0.01, 20), (0.01025, 21), (0.0, 0)])
def test_payload_step_changes_the_mass_at_the_first_physics_step_at_or_after_at_s(
    task, at_s, first_step
):
    payload = PayloadStep.from_section(PayloadStepSection(mass_factor=1.5, at_s=at_s))
    plant = held_plant(task, only(payload=payload))
    bid = plant.model.body(BOX_BODY).id
    m0, inertia0 = plant.model.body_mass[bid], plant.model.body_inertia[bid].copy()
    assert m0 == task.box.mass_kg
    tau = np.zeros(task.robot.nv)
    masses = []
    for n in range(40):
        assert plant.time_s == pytest.approx(n * DT, abs=1e-12)
        plant.step(tau, 1)  # step n: from n dt to (n + 1) dt
        masses.append(plant.model.body_mass[bid])
    expected = [m0 if n < first_step else 1.5 * m0 for n in range(40)]
    assert masses == expected
    np.testing.assert_array_equal(plant.model.body_inertia[bid], 1.5 * inertia0)
    assert plant.payload_stepped
    plant.reset(task.q0)  # the built mass again, and the step is due again
    assert plant.model.body_mass[bid] == m0 and not plant.payload_stepped
    np.testing.assert_array_equal(plant.model.body_inertia[bid], inertia0)


def test_after_the_step_the_model_is_the_one_compiled_with_the_new_mass(task):
    """mj_setConst leaves MuJoCo's derived constants as a compile with 1.5 m would give them."""
    payload = PayloadStep.from_section(PayloadStepSection(mass_factor=1.5, at_s=0.0))
    stepped = held_plant(task, only(payload=payload))
    stepped.step(np.zeros(task.robot.nv), 1)
    heavy_box = BoxSpec(task.box.size_m, 1.5 * task.box.mass_kg, task.box.com_offset_m)
    heavy = HandlingTask(
        task.robot,
        heavy_box,
        task.grasp,
        task.box_waypoints,
        task.trajectory,
        task.grip_force_limit_n,
    )
    compiled = held_plant(heavy, None)
    a, b = stepped.model, compiled.model
    for field in (
        "body_mass",
        "body_inertia",
        "body_subtreemass",
        "body_invweight0",
        "dof_invweight0",
        "dof_M0",
    ):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=1e-9, err_msg=field)
    # (stat.meaninertia, the solver's tolerance scale, is the compiler's statistic: mj_setConst
    # leaves it, as it does after the mismatch's mass factors at every reset)
    # the state was not touched by mj_setConst (it runs on a scratch data)
    assert stepped.time_s == pytest.approx(DT)
    np.testing.assert_allclose(stepped.q, task.q0, atol=1e-3)


def test_the_force_that_holds_the_box_rises_by_half(task):
    """A box held still: after the step the welds carry 1.5 m g (a static check)."""
    payload = PayloadStep.from_section(PayloadStepSection(mass_factor=1.5, at_s=0.5))
    plant = held_plant(task, only(payload=payload))
    t, f = _weld_load(task, plant, 1500)  # the model knows the box as it was before the step
    before = f[(t > 0.3) & (t < 0.5)].mean()
    after = f[(t > 1.2)].mean()
    m = task.box.mass_kg
    assert before == pytest.approx(m * 9.81, rel=0.01)
    assert after == pytest.approx(1.5 * m * 9.81, rel=0.01)
    assert after / before == pytest.approx(1.5, rel=0.01)
    assert np.ptp(f[t > 1.2]) < 0.01 * after  # static: the arms have stopped sagging


def test_a_payload_step_on_a_missing_or_massless_body_is_a_config_error(task, sda10):
    missing = PayloadStep.from_section(PayloadStepSection(body="crate", mass_factor=1.5))
    with pytest.raises(ConfigError, match=r"payload_step\.body = 'crate'.*no such body.*box"):
        Plant(task.robot, DT, NO_MISMATCH, disturbance=only(payload=missing), world=task)
    world = PayloadStep.from_section(PayloadStepSection(body="world", mass_factor=1.5))
    with pytest.raises(ConfigError, match=r"'world'.*no such body"):
        Plant(task.robot, DT, NO_MISMATCH, disturbance=only(payload=world), world=task)
    # an inactive step names nothing that must exist (the free-tracking task has no box)
    Plant(sda10, DT, NO_MISMATCH, disturbance=Disturbance.from_section(DisturbanceSection()))


def test_payload_step_checks_its_table():
    with pytest.raises(ConfigError, match=r"mass_factor.*greater than 0"):
        da.load_scenario("paper-nominal", overrides={"disturbance.payload_step.mass_factor": 0.0})
    with pytest.raises(ConfigError, match=r"disturbance.shock.direction.*nonzero length"):
        da.load_scenario("paper-nominal", overrides={"disturbance.shock.direction": [0, 0, 0]})
    valid = r"valid keys of \[disturbance\]: vibration, shock, payload_step"
    with pytest.raises(ConfigError, match=valid):
        da.load_scenario("paper-nominal", overrides={"disturbance.kick.peak_mps2": 1.0})


# ------------------------------------------------------------------------------ clock


class Clock(Hook):
    """The plant's time, and whether the payload step has happened, after every step."""

    def __init__(self):
        self.rows = []

    def on_step(self, episode, step):
        plant = episode.plant
        self.rows.append((step.k, step.t_s, plant.time_s, plant.payload_stepped))


def test_the_plant_clock_is_the_record_time(task):
    """Episode.reset starts the plant at -settle_s: a step at at_s = 0 comes after the settle."""
    overrides = {
        "timing.settle_s": 0.1,
        "disturbance.payload_step.mass_factor": 1.5,
        "disturbance.payload_step.at_s": 0.0,
    }
    scn = da.load_scenario("paper-nominal", overrides=overrides)
    setup = prepare_run(scn, "pid", task=task)
    short = Episode(
        setup.plant,
        setup.controller,
        task,
        setup.sensor,
        setup.episode.timing,
        setup.safety,
        duration_s=0.05,
    )
    clock = Clock()
    run(short, [clock])
    ks = [k for k, *_ in clock.rows]
    assert ks == list(range(-100, 50))
    for k, t_s, plant_t, stepped in clock.rows:
        assert plant_t == pytest.approx(t_s + 1e-3, abs=1e-9)  # the end of step k
        assert stepped == (k >= 0)  # not during the settle, at the first recorded step


def test_a_mid_run_payload_step_happens_at_its_record_time(task):
    """The box gets heavier at at_s after the settle: the welds' load steps up then."""
    scn = da.load_scenario(
        "paper-nominal",
        overrides={
            "timing.settle_s": 0.5,
            "disturbance.payload_step.mass_factor": 1.5,
            "disturbance.payload_step.at_s": 0.3,
        },
    )
    setup = prepare_run(scn, "pid", task=task)
    short = Episode(
        setup.plant,
        setup.controller,
        task,
        setup.sensor,
        setup.episode.timing,
        setup.safety,
        duration_s=1.0,
    )
    res = run(short)
    fz = res.channels["wrench_left"][:, 2] + res.channels["wrench_right"][:, 2]
    t = res.t
    m = task.box.mass_kg
    assert fz[(t > 0.1) & (t < 0.3)].mean() == pytest.approx(m * 9.81, rel=0.03)
    assert fz[(t > 0.6) & (t < 1.0)].mean() == pytest.approx(1.5 * m * 9.81, rel=0.03)
