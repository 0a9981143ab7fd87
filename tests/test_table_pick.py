"""The pick is in the record: the box rests on a table until the recorded lift takes it.

The table's load is measured here on its own, with ``mujoco.mj_contactForce`` summed over the
box-table contacts, against m g with the plant's gravity and the plant's box mass.
"""

from dataclasses import dataclass, field

import mujoco
import numpy as np
import pytest

import dualarm as da
from dualarm.run import build_plant, prepare_run
from dualarm.scenario import load_scenario
from dualarm.sim import Episode, Hook, run
from dualarm.tasks import build_handling_task
from dualarm.tasks.box import BOX_BODY, BOX_GEOM
from dualarm.tasks.table import TABLE_GEOM, TABLE_PAIR, TABLE_TOP_FRACTION

SCENARIO = "paper-fast-nominal"
LOAD_REL_TOL = 0.02  # the table's load before the lift, and the welds' after it, vs m g
LIFTED_SAMPLE_REL_TOL = 0.1  # each sample of the welds' load at rest after the lift
DWELL_AFTER_LIFT_S = 1.0  # the quiet moment: the last second of the rest at the lift pose


def weight_n(plant):
    """m g of the plant's box, with the plant's gravity [N]."""
    model = plant.model
    return float(model.body_mass[model.body(BOX_BODY).id] * np.linalg.norm(model.opt.gravity))


def table_forces_n(model, data):
    """The box-table contacts: summed normal force [N], summed world force on the box [N], count.

    ``mj_contactForce`` gives each contact's force in its contact frame (normal first; the
    normal points from geom1 to geom2, and the force acts on geom2).
    """
    table, box = model.geom(TABLE_GEOM).id, model.geom(BOX_GEOM).id
    force6 = np.zeros(6)
    normal, world, count = 0.0, np.zeros(3), 0
    for i in range(data.ncon):
        contact = data.contact[i]
        if {int(contact.geom1), int(contact.geom2)} == {table, box}:
            mujoco.mj_contactForce(model, data, i, force6)
            normal += float(force6[0])
            on_box = contact.frame.reshape(3, 3).T @ force6[:3]
            world += on_box if contact.geom2 == box else -on_box
            count += 1
    return normal, world, count


@dataclass
class TableProbe(Hook):
    """The table's normal force and whether the welds are on, at every step (settle too)."""

    k: list = field(default_factory=list)
    normal_n: list = field(default_factory=list)
    world_n: list = field(default_factory=list)
    contacts: list = field(default_factory=list)
    welds_on: list = field(default_factory=list)

    def on_step(self, episode, step):
        model, data = episode.plant.model, episode.plant.data
        normal, world, count = table_forces_n(model, data)
        self.k.append(step.k)
        self.normal_n.append(normal)
        self.world_n.append(world)
        self.contacts.append(count)
        self.welds_on.append(bool(data.eq_active[model.equality("weld_left").id]))


@dataclass(frozen=True)
class PickRun:
    res: da.SimResult
    probe: TableProbe
    weight_n: float
    t_lift_s: float
    lift_s: float
    table_top_z_m: float
    box_height_m: float

    def recorded(self, name):
        k = np.asarray(self.probe.k)
        return np.asarray(getattr(self.probe, name))[k >= 0]

    def settle(self, name):
        k = np.asarray(self.probe.k)
        return np.asarray(getattr(self.probe, name))[k < 0]


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(SCENARIO)


@pytest.fixture(scope="module")
def task(scenario):
    return build_handling_task(scenario)


@pytest.fixture(scope="module", params=["pid", "composite"])
def pick(request, scenario, task):
    """The pick dwell, the lift and the rest at the lift pose: the start of the real run."""
    setup = prepare_run(scenario, request.param, task=task)
    ref = task.reference
    t_lift, lift = float(ref.segment_start_times[0]), float(ref.segment_durations[0])
    dwell_after = scenario.task.dwell_per_waypoint_s[1]
    assert t_lift == scenario.task.dwell_per_waypoint_s[0] == 1.0  # the pick dwell is recorded
    episode = Episode(
        setup.plant,
        setup.controller,
        task,
        setup.sensor,
        setup.episode.timing,
        setup.safety,
        duration_s=t_lift + lift + dwell_after,
    )
    probe = TableProbe()
    res = run(episode, [probe], seed=setup.seed)
    return PickRun(
        res, probe, weight_n(setup.plant), t_lift, lift, task.table.top_z_m, task.box.size_m[2]
    )


def test_the_table_carries_the_box_until_the_lift(pick):
    """Settle and pick dwell: the table carries m g (within 2 %), the welds next to nothing."""
    weight = pick.weight_n
    # the settle: the grippers are open and the box stands on the table
    assert len(pick.settle("k")) > 0 and not any(pick.settle("welds_on"))
    settle_end = pick.settle("normal_n")[-100:]
    assert np.abs(settle_end / weight - 1.0).max() < LOAD_REL_TOL
    # the first recorded step: the grippers close after it
    normal, welds_on, t = pick.recorded("normal_n"), pick.recorded("welds_on"), pick.res.t
    assert pick.recorded("contacts")[0] >= 3  # the box's bottom face on the table
    assert normal[0] == pytest.approx(weight, rel=LOAD_REL_TOL)
    assert welds_on.all()  # closed in the task's after_step, before the hooks see the step
    for side in ("left", "right"):
        assert not pick.res.channels[f"wrench_{side}"][0].any()  # still open in the step
    # the pick dwell, grasped: the box stays on the table, which carries its weight
    dwell = (t > 0.05) & (t < pick.t_lift_s)
    assert normal[dwell].mean() == pytest.approx(weight, rel=LOAD_REL_TOL)
    box_z = pick.res.channels["box_pose"][:, 2]
    assert np.ptp(box_z[t < pick.t_lift_s]) < 5e-5  # the grasp closed without a jump
    # the recorded channel is the table's force on the box in the world frame: on the table
    # at rest it is the normal force, straight up
    table_force = pick.res.channels["table_force"]
    assert pick.res.channel_columns["table_force"] == ("fx", "fy", "fz")
    np.testing.assert_allclose(table_force, pick.recorded("world_n"), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(table_force[dwell, 2], normal[dwell], rtol=1e-3)


def test_the_grippers_carry_the_box_after_the_lift(pick):
    """The load moves in the recorded lift; at rest at the lift pose the welds carry m g."""
    res, weight, t = pick.res, pick.weight_n, pick.res.t
    table_z = res.channels["table_force"][:, 2]
    weld_z = res.channels["wrench_left"][:, 2] + res.channels["wrench_right"][:, 2]
    touching = np.flatnonzero(pick.recorded("contacts") > 0)
    lift_off_s = float(t[touching[-1]])  # the last step on the table
    assert pick.t_lift_s < lift_off_s < pick.t_lift_s + pick.lift_s  # during the first segment
    assert (table_z[t > lift_off_s] == 0.0).all()
    quiet = t > t[-1] - DWELL_AFTER_LIFT_S
    bottom_z = res.channels["box_pose"][quiet, 2] - 0.5 * pick.box_height_m
    assert bottom_z.min() > pick.table_top_z_m + 0.2  # clear of the table
    assert (pick.recorded("contacts")[quiet] == 0).all()
    assert weld_z[quiet].mean() == pytest.approx(weight, rel=LOAD_REL_TOL)
    assert np.abs(weld_z[quiet] / weight - 1.0).max() < LIFTED_SAMPLE_REL_TOL


def test_the_table_is_the_only_contact(scenario, task):
    plant = build_plant(scenario, task)
    model = plant.model
    assert not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert (model.geom_contype == 0).all() and (model.geom_conaffinity == 0).all()
    assert model.npair == 1 and model.pair(TABLE_PAIR).id == 0
    assert {int(model.pair_geom1[0]), int(model.pair_geom2[0])} == {
        model.geom(TABLE_GEOM).id,
        model.geom(BOX_GEOM).id,
    }
    # the table: its top is the box's bottom at the pick pose, under the box and smaller
    pick = task.box_waypoints[0]
    box_size = np.asarray(task.box.size_m)
    table = model.geom(TABLE_GEOM)
    top = float(table.pos[2] + table.size[2])
    assert top == pytest.approx(pick[2, 3] - 0.5 * box_size[2], abs=1e-12)
    assert float(table.pos[2] - table.size[2]) == pytest.approx(0.0, abs=1e-12)  # on the floor
    np.testing.assert_allclose(table.pos[:2], pick[:2, 3])
    np.testing.assert_allclose(2 * table.size[:2], TABLE_TOP_FRACTION * box_size[:2])


def test_without_a_table_the_box_is_held_from_the_start(scenario):
    held = build_handling_task(scenario.with_overrides({"task.table": False}))
    assert held.table is None and "table_force" not in held.channels
    plant = build_plant(scenario, held)
    model = plant.model
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert model.npair == 0
    plant.reset(held.q0)
    held.initialize(plant, np.random.default_rng(0))
    assert plant.data.eq_active.all()


def test_a_given_table_top(scenario):
    task = build_handling_task(scenario.with_overrides({"task.table_top_m": [0.2, 0.3]}))
    assert task.table.size_m[:2] == (0.2, 0.3)


PICK = [0.85, 0.0, 0.80, 0.0, 0.0, 0.0]
UP = [0.85, 0.0, 1.0, 0.0, 0.0, 0.0]
BESIDE, OTHER_SIDE = [0.85, 0.6, 0.80, 0.0, 0.0, 0.0], [0.85, -0.6, 0.80, 0.0, 0.0, 0.0]
TILTED = [0.85, 0.0, 0.80, 0.1, 0.0, 0.0]


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"task.table": "yes"}, r"task\.table: Input should be a valid boolean"),
        ({"task.table_top_m": [0.2, -0.1]}, r"task\.table_top_m\[1\]: Input should be greater"),
        # the load (8 cm toward +y) outside a 0.1 m wide top: the box would tip over
        ({"task.table_top_m": [0.2, 0.1]}, r"centre of mass .* must be over the table top"),
        ({"task.waypoints": [TILTED, UP]}, r"task\.waypoints\[0\]: the box must be upright"),
        (
            {"task.waypoints": [PICK, [0.85, 0.0, 0.78, 0.0, 0.0, 0.0]]},
            r"task\.waypoints\[0\] -> \[1\]: the first segment must lift the box",
        ),
        # sliding it off the table sideways is not a lift
        ({"task.waypoints": [PICK, BESIDE]}, r"task\.waypoints\[1\]: the first segment must lift"),
        (
            {"task.waypoints": [PICK, UP, [0.85, 0.1, 0.80, 0.0, 0.0, 0.0]]},
            r"task\.waypoints\[2\]: the box is within 0\.005 m of the table",
        ),
        (
            {"task.waypoints": [PICK, UP, BESIDE, OTHER_SIDE]},
            r"task\.waypoints\[2\] -> \[3\]: the box passes within 0\.005 m of the table",
        ),
    ],
)
def test_a_table_that_cannot_work_is_a_config_error(scenario, overrides, match):
    n = len(overrides.get("task.waypoints", scenario.task.waypoints))
    timing = {"task.segment_duration_s": [2.0] * (n - 1), "task.dwell_s": [0.5] * n}
    with pytest.raises(da.ConfigError, match=match):
        build_handling_task(scenario.with_overrides({**timing, **overrides}))
