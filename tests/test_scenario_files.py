"""Scenario files: ``extends`` chains and per-robot gains files."""

import shutil
from pathlib import Path

import pytest

import dualarm as da
from dualarm.config import GAINS_DIR, SCENARIO_DIR, list_gains, list_scenarios
from dualarm.config.tables import read_toml
from dualarm.control import CONTROLLERS
from dualarm.errors import ConfigError
from dualarm.scenario import Scenario, load_scenario

# The [controllers.*] tables of paper-nominal.toml and paper-vibration.toml at the commit before
# the gains moved to data/gains/sda10-gains.toml (baxter-handling.toml had none), with
# the model adaptation's gains of the paper's variant, ...
SDA10_GAINS = {
    "composite": {
        "lam": 20.0,
        "k": 4.0,
        "boundary_layer": 0.05,
        "gamma": 5000.0,
        "e_range": 0.1,
        "de_range": 1.0,
        "learn_limit": 1.0,
        "governor": "clip",
        "model_gain_g": 1000.0,
        "model_gain_m": 0.05,
        "model_radius_g": 150.0,
        "model_radius_m": 0.5,
    },
    "smc": {"lam": 20.0, "k": 4.0, "boundary_layer": 0.05},
    "pid": {"omega_n": 30.0, "zeta": 1.0, "t_i": 0.5},
    "computed_torque": {"omega_n": 25.0, "zeta": 1.0},
}
# ... plus what the governor that bounds the executed acceleration added to the composite's
# (per group: torso first, then the arms; the carrier's entry serves the SDA10 on a carrier)
SDA10_GAINS["composite"].update(
    compensator_bias=True,
    observer_bandwidth={"carrier": 10.0, "torso": 10.0, "left": 150.0, "right": 150.0},
    governor_margin={"carrier": 0.15, "torso": 0.15, "left": 0.05, "right": 0.05},
    governor_reserve={"carrier": 0.0, "torso": 0.0, "left": 1.0, "right": 1.0},
    prediction_weight_s=0.05,
)
BEFORE = {"paper-nominal": SDA10_GAINS, "paper-vibration": SDA10_GAINS, "baxter-handling": {}}

PARENT = """\
name = "parent"
description = "the parent"

[task]
box_size_m = [0.3, 0.4, 0.25]
box_mass_kg = 12.0
box_com_offset_m = [0.0, 0.08, 0.0]
grasp_left = [0.0, 0.2, 0.0, 0.0, 1.5707963267948966, 0.0]
waypoints = [
    [0.85, 0.0, 0.8, 0, 0, 0],
    [0.85, 0.0, 1.0, 0, 0, 0],
    [0.60, 0.6, 1.0, 0, 0, 0],
]
dwell_s = [1.0, 2.0, 3.0]

[disturbance.vibration]
amplitude_mps2 = 0.0
frequency_hz = 7.0
direction = [1.0, 0.0, 0.0]

[sensing]
delay_steps = 2
"""


def write(folder, name, text):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


def message(path_or_name, **kwargs):
    with pytest.raises(ConfigError) as info:
        load_scenario(path_or_name, **kwargs)
    return str(info.value)


# --- extends --------------------------------------------------------------------------------


def test_a_changed_nested_value_keeps_its_siblings(tmp_path):
    write(tmp_path, "parent.toml", PARENT)
    child = write(
        tmp_path,
        "child.toml",
        'extends = "parent.toml"\nname = "child"\n[disturbance.vibration]\namplitude_mps2 = 0.5\n',
    )
    scn = load_scenario(child)
    vib = scn.disturbance.vibration
    assert (vib.amplitude_mps2, vib.frequency_hz, vib.direction) == (0.5, 7.0, (1.0, 0.0, 0.0))
    assert scn.name == "child"
    assert scn.description == "the parent"
    assert scn.sensing.delay_steps == 2
    assert scn.task.box_mass_kg == 12.0
    assert len(scn.task.waypoints) == 3
    assert Path(scn.source) == child


def test_a_list_is_replaced_whole(tmp_path):
    write(tmp_path, "parent.toml", PARENT)
    child = write(
        tmp_path,
        "child.toml",
        'extends = "parent.toml"\nname = "child"\n[task]\n'
        "waypoints = [[0.85, 0.0, 0.8, 0, 0, 0], [0.85, 0.0, 0.9, 0, 0, 0]]\n"
        "dwell_s = [0.5, 0.25]\nbox_size_m = [0.2, 0.2, 0.2]\n",
    )
    t = load_scenario(child).task
    assert t.waypoints == ((0.85, 0.0, 0.8, 0.0, 0.0, 0.0), (0.85, 0.0, 0.9, 0.0, 0.0, 0.0))
    assert t.dwell_s == (0.5, 0.25)
    assert t.box_size_m == (0.2, 0.2, 0.2)
    assert t.box_com_offset_m == (0.0, 0.08, 0.0)  # a sibling the child left alone


def test_three_level_chain(tmp_path):
    write(tmp_path / "base", "c.toml", PARENT)
    write(
        tmp_path / "base",
        "b.toml",
        'extends = "c.toml"\nname = "b"\n[task]\nbox_mass_kg = 5.0\n'
        "[disturbance.vibration]\nfrequency_hz = 3.0\n",
    )
    a = write(
        tmp_path,
        "a.toml",
        'extends = "base/b.toml"\nname = "a"\n[task]\nbox_mass_kg = 4.0\n'
        "[disturbance.vibration]\namplitude_mps2 = 0.2\n",
    )
    scn = load_scenario(a)
    assert scn.name == "a"
    assert scn.task.box_mass_kg == 4.0  # a over b
    vib = scn.disturbance.vibration
    assert (vib.amplitude_mps2, vib.frequency_hz, vib.direction) == (0.2, 3.0, (1.0, 0.0, 0.0))
    assert scn.task.dwell_s == (1.0, 2.0, 3.0)  # from c, through b
    assert scn.sensing.delay_steps == 2


def test_extending_a_shipped_scenario_by_name(tmp_path):
    path = write(
        tmp_path,
        "heavy.toml",
        'extends = "paper-nominal"\nname = "heavy"\n[task]\nbox_mass_kg = 15.0\n',
    )
    scn = load_scenario(path)
    want = load_scenario("paper-nominal").to_dict()
    want["name"] = "heavy"
    want["task"]["box_mass_kg"] = 15.0
    assert scn.to_dict() == want


def test_to_dict_is_resolved_and_round_trips(tmp_path):
    text = PARENT.replace('description = "the parent"\n', 'description = "p"\ngains = "sda10"\n')
    write(tmp_path, "parent.toml", text)
    child = write(tmp_path, "child.toml", 'extends = "parent.toml"\nname = "child"\n')
    scn = load_scenario(child)
    data = scn.to_dict()
    assert "extends" not in data and "gains" not in data
    assert data["controllers"] == SDA10_GAINS
    assert Scenario.from_dict(data) == scn


def test_paper_vibration_is_a_few_lines_over_paper_nominal():
    raw = read_toml(SCENARIO_DIR / "paper-vibration.toml")
    assert raw == {
        "extends": "paper-nominal",
        "name": "paper-vibration",
        "description": load_scenario("paper-vibration").description,
        "disturbance": {"vibration": {"amplitude_mps2": 0.5}},
    }


def test_unknown_parent_lists_the_shipped_scenarios(tmp_path):
    path = write(tmp_path, "child.toml", 'extends = "paper-nominall"\nname = "x"\n')
    msg = message(path)
    assert "child.toml: extends 'paper-nominall': unknown scenario 'paper-nominall'" in msg
    assert f"shipped scenarios: {', '.join(list_scenarios())}" in msg


def test_missing_parent_file(tmp_path):
    path = write(tmp_path, "child.toml", 'extends = "nowhere/parent.toml"\nname = "x"\n')
    msg = message(path)
    assert "child.toml: extends 'nowhere/parent.toml': scenario file not found" in msg
    assert str(tmp_path / "nowhere" / "parent.toml") in msg


@pytest.mark.parametrize("value", ["3", '""', "[]"])
def test_extends_must_name_a_scenario(tmp_path, value):
    path = write(tmp_path, "child.toml", f'extends = {value}\nname = "x"\n')
    assert "child.toml: extends must be a shipped scenario name or a path" in message(path)


def test_circular_chain_of_two_files(tmp_path):
    write(tmp_path, "b.toml", 'extends = "a.toml"\nname = "b"\n')
    a = write(tmp_path, "a.toml", 'extends = "b.toml"\nname = "a"\n')
    assert "circular extends: a.toml -> b.toml -> a.toml" in message(a)


def test_a_file_extending_itself(tmp_path):
    a = write(tmp_path, "a.toml", 'extends = "a.toml"\nname = "a"\n')
    assert "circular extends: a.toml -> a.toml" in message(a)


def test_relative_robot_path_of_a_parent_is_resolved_against_the_parent(tmp_path):
    urdf = Path(da.__file__).parent / "robot" / "descriptions" / "sda10.urdf"
    (tmp_path / "robots").mkdir()
    shutil.copy(urdf, tmp_path / "robots" / "my_robot.urdf")
    parent = PARENT + '[robot]\nname = "../robots/my_robot.urdf"\n'
    write(tmp_path / "base", "parent.toml", parent)
    child = write(
        tmp_path / "mine" / "deeper", "child.toml", 'extends = "../../base/parent.toml"\n'
    )
    scn = load_scenario(child)
    assert Path(scn.robot.name) == (tmp_path / "robots" / "my_robot.urdf").resolve()


# --- gains ----------------------------------------------------------------------------------


def test_shipped_gains():
    assert list_gains() == ("baxter", "sda10")
    for robot in list_gains():
        raw = read_toml(GAINS_DIR / f"{robot}-gains.toml")
        assert raw["robot"] == robot


@pytest.mark.parametrize("name", sorted(BEFORE))
def test_resolved_controllers_are_the_ones_before_the_gains_files(name):
    assert load_scenario(name).controllers == BEFORE[name]


@pytest.mark.parametrize("name", list_scenarios())
def test_shipped_scenarios_name_their_robots_gains_and_copy_none(name):
    raw = read_toml(SCENARIO_DIR / f"{name}.toml")
    assert "controllers" not in raw
    scn = load_scenario(name)
    if scn.task.kind == "auto_handling":  # any robot: the task reads the robot's gains file
        assert "gains" not in raw and scn.controllers == {}
        return
    assert scn.controllers == {"sda10": SDA10_GAINS, "baxter": {}}[scn.robot.name]
    if "extends" not in raw:
        assert raw["gains"] == scn.robot.name


def test_a_scenario_key_overrides_one_gain(tmp_path):
    text = PARENT.replace('description = "the parent"\n', 'gains = "sda10"\n')
    path = write(tmp_path, "s.toml", text + "[controllers.composite]\ngamma = 500.0\n")
    scn = load_scenario(path)
    want = {**SDA10_GAINS, "composite": {**SDA10_GAINS["composite"], "gamma": 500.0}}
    assert scn.controllers == want


def test_an_override_changes_one_gain():
    scn = load_scenario("paper-vibration", overrides={"controllers.pid.omega_n": 20.0})
    assert scn.controllers == {**SDA10_GAINS, "pid": {**SDA10_GAINS["pid"], "omega_n": 20.0}}


def test_a_child_may_name_other_gains(tmp_path):
    gains = write(tmp_path, "soft.toml", 'robot = "sda10"\n[controllers.pid]\nomega_n = 10.0\n')
    child = write(tmp_path, "c.toml", f'extends = "paper-nominal"\ngains = "{gains.name}"\n')
    assert load_scenario(child).controllers == {"pid": {"omega_n": 10.0}}


def test_gains_for_another_robot_name_both_robots_and_the_file(tmp_path):
    text = PARENT + '[robot]\nname = "baxter"\n'
    path = write(
        tmp_path, "s.toml", text.replace('description = "the parent"\n', 'gains = "sda10"\n')
    )
    msg = message(path)
    assert "s.toml: the gains file sda10-gains.toml" in msg
    assert str(GAINS_DIR / "sda10-gains.toml") in msg
    assert "is for robot 'sda10', but the scenario's robot is 'baxter'" in msg


def test_gains_for_another_robot_through_extends(tmp_path):
    path = write(tmp_path, "bx.toml", 'extends = "paper-nominal"\n[robot]\nname = "baxter"\n')
    msg = message(path)
    assert "bx.toml: the gains file sda10-gains.toml" in msg
    assert "'sda10'" in msg and "'baxter'" in msg


def test_default_robot_is_checked_against_the_gains(tmp_path):
    text = PARENT.replace('description = "the parent"\n', 'gains = "baxter"\n')
    msg = message(write(tmp_path, "s.toml", text))
    assert "is for robot 'baxter', but the scenario's robot is 'sda10'" in msg


def test_unknown_gains_name_lists_the_shipped_ones(tmp_path):
    text = PARENT.replace('description = "the parent"\n', 'gains = "sda11"\n')
    msg = message(write(tmp_path, "s.toml", text))
    assert "s.toml: unknown gains 'sda11'; shipped gains: baxter, sda10, or a path" in msg


def test_missing_gains_file(tmp_path):
    text = PARENT.replace('description = "the parent"\n', 'gains = "tuned/mine.toml"\n')
    msg = message(write(tmp_path, "s.toml", text))
    assert "s.toml: gains 'tuned/mine.toml': gains file not found" in msg
    assert str(tmp_path / "tuned" / "mine.toml") in msg


def test_gains_path_is_relative_to_the_scenario_file(tmp_path):
    write(tmp_path / "gains", "mine.toml", 'robot = "sda10"\n[controllers.smc]\nk = 2.0\n')
    text = PARENT.replace('description = "the parent"\n', 'gains = "../gains/mine.toml"\n')
    path = write(tmp_path / "scenarios", "s.toml", text)
    assert load_scenario(path).controllers == {"smc": {"k": 2.0}}


def test_gains_for_a_robot_file(tmp_path):
    urdf = Path(da.__file__).parent / "robot" / "descriptions" / "sda10.urdf"
    shutil.copy(urdf, tmp_path / "arm.urdf")
    write(
        tmp_path / "g", "arm-gains.toml", 'robot = "../arm.urdf"\n[controllers.pid]\nzeta = 0.9\n'
    )
    text = PARENT + '[robot]\nname = "arm.urdf"\n'
    ok = write(
        tmp_path,
        "ok.toml",
        text.replace('description = "the parent"\n', 'gains = "g/arm-gains.toml"\n'),
    )
    assert load_scenario(ok).controllers == {"pid": {"zeta": 0.9}}
    other = text.replace("arm.urdf", "other.urdf")
    shutil.copy(urdf, tmp_path / "other.urdf")
    bad = write(
        tmp_path,
        "bad.toml",
        other.replace('description = "the parent"\n', 'gains = "g/arm-gains.toml"\n'),
    )
    assert "is for robot '../arm.urdf'" in message(bad)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (
            'robot = "sda10"\n[controllers.lqr]\nq = 1.0\n',
            f"my-gains.toml: controllers.lqr: unknown controller; valid: {', '.join(CONTROLLERS)}",
        ),
        (
            'robot = "sda10"\n[controllers.composite]\ngammma = 1.0\n',
            "my-gains.toml: controllers.composite.gammma: unknown parameter of controller "
            f"'composite'; valid: {', '.join(CONTROLLERS['composite'].Params.field_names())}",
        ),
        (
            'robot = "sda10"\n[controllers.pid]\nkp = { a = 1 }\n',
            "my-gains.toml: controllers.pid.kp: unknown group(s) 'a'; valid: carrier",
        ),
        (
            'robot = "sda10"\ntuned = true\n',
            "my-gains.toml: tuned: unknown field; valid fields of the top level: "
            "robot, description, controllers",
        ),
        ("[controllers.pid]\nzeta = 1.0\n", "my-gains.toml: robot: Field required"),
        ('robot = "sda10"\n[controllers\n', "my-gains.toml: malformed TOML"),
    ],
)
def test_errors_in_a_gains_file_name_the_file_and_field(tmp_path, text, fragment):
    write(tmp_path, "my-gains.toml", text)
    scn = PARENT.replace('description = "the parent"\n', 'gains = "my-gains.toml"\n')
    msg = message(write(tmp_path, "s.toml", scn))
    assert fragment in msg
    if "malformed" not in fragment:
        assert msg.startswith("invalid gains file my-gains.toml (1 error):")


@pytest.mark.parametrize("value", ["3", '""'])
def test_gains_must_name_a_file(tmp_path, value):
    text = PARENT.replace('description = "the parent"\n', f"gains = {value}\n")
    msg = message(write(tmp_path, "s.toml", text))
    assert "s.toml: gains must be a shipped gains name (baxter, sda10) or a path" in msg
