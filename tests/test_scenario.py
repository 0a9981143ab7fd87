"""Scenarios: shipped files, schema, overrides, and the error messages of bad input."""

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import dualarm as da
from dualarm.config import (
    SCENARIO_DIR,
    PlannerSection,
    RobotSection,
    SuccessSection,
    list_scenarios,
    parse_override,
)
from dualarm.control import CONTROLLERS
from dualarm.errors import ConfigError
from dualarm.planning.ik import DualArmIK, pose_error, pose_from_xyzrpy
from dualarm.scenario import Scenario, load_scenario
from dualarm.sim.config import (
    DisturbanceSection,
    MismatchSection,
    SafetySection,
    SensingSection,
    TimingSection,
    VibrationSection,
)
from dualarm.tasks import HandlingSection
from dualarm.tasks import __all__ as tasks_all

SHIPPED = (
    "auto-handling",
    "baxter-free-tracking",
    "baxter-handling",
    "paper-at-limit",
    "paper-fast-nominal",
    "paper-fast-vibration",
    "paper-nominal",
    "paper-vibration",
    "sda10-free-tracking",
    "sda10-mobile",
)
HANDLING = ("baxter-handling", "paper-nominal", "paper-vibration")
SECTIONS = (
    RobotSection,
    HandlingSection,
    DisturbanceSection,
    VibrationSection,
    MismatchSection,
    SensingSection,
    TimingSection,
    PlannerSection,
    SafetySection,
    SuccessSection,
)

PID_PARAMS = ", ".join(CONTROLLERS["pid"].Params.field_names())

MINIMAL = """\
name = "tiny"

[task]
box_size_m = [0.3, 0.4, 0.25]
box_mass_kg = 12.0
box_com_offset_m = [0.0, 0.08, 0.0]
grasp_left = [0.0, 0.2, 0.0, 0.0, 1.5707963267948966, 0.0]
waypoints = [[0.85, 0.0, 0.8, 0, 0, 0], [0.85, 0.0, 1.0, 0, 0, 0]]
"""


def write(tmp_path, text, name="scn.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# --- shipped scenarios ----------------------------------------------------------------------


def test_tasks_all_imports():
    import dualarm.tasks as tasks

    for name in tasks_all:
        assert getattr(tasks, name) is not None, name


def test_list_scenarios_is_the_shipped_files():
    assert list_scenarios() == SHIPPED
    for name in SHIPPED:
        assert (SCENARIO_DIR / f"{name}.toml").is_file()


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_loads(name):
    scn = load_scenario(name)
    assert scn.name == name
    assert Path(scn.source) == SCENARIO_DIR / f"{name}.toml"
    assert scn.timing.physics_dt_s == 0.0005
    assert scn.timing.control_dt_s == 0.001
    assert scn.timing.substeps == 2
    assert scn.planner.mode == "min_accel"
    assert scn.planner.accel_scale == (1.0 if name == "paper-at-limit" else 0.8)
    if name == "auto-handling":  # any robot: the task takes the robot's gains file
        assert scn.task.kind == "auto_handling" and scn.controllers == {}
        return
    if scn.robot.name == "sda10":  # one tuned set of gains for every SDA10 scenario
        assert set(scn.controllers) == {"composite", "smc", "pid", "computed_torque"}
        assert scn.controller_params("composite")["gamma"] == 5000.0
        assert scn.controller_params("pid")["omega_n"] == 30.0
    else:
        assert scn.controllers == {}
    if name in HANDLING or name.startswith("paper-") or name == "sda10-mobile":
        assert scn.task.kind == "handling"
        assert scn.task.grasp_right is None
    else:
        assert scn.task.kind == "free_tracking"
    assert len(scn.task.waypoints) == 4


def test_paper_nominal_values_match_the_file():
    scn = load_scenario("paper-nominal")
    t = scn.task
    assert scn.robot == RobotSection(name="sda10", carrier="none")
    assert t.box_size_m == (0.3, 0.4, 0.25)
    assert t.box_mass_kg == 12.0
    assert t.box_com_offset_m == (0.0, 0.08, 0.0)
    assert t.grasp_left == (0.0, 0.2, 0.0, 0.0, math.pi / 2, 0.0)
    assert t.start_pose == "ready"
    assert t.waypoints == (
        (0.85, 0.0, 0.80, 0.0, 0.0, 0.0),
        (0.85, 0.0, 1.05, 0.0, 0.0, 0.0),
        (0.60, 0.60, 1.05, 0.0, 0.0, 0.785),
        (0.60, 0.60, 0.85, 0.0, 0.0, 0.785),
    )
    assert t.segment_duration_s == (4.0, 6.0, 4.0)
    assert t.dwell_s == (1.0, 1.5, 1.5, 2.0)
    assert scn.duration_s == 20.0
    assert scn.disturbance.vibration.amplitude_mps2 == 0.0
    assert scn.mismatch == MismatchSection(
        payload_known=False,
        mass_scale_range=(0.9, 1.1),
        viscous_damping_nms=2.0,
        coulomb_friction_nm=1.0,
    )
    assert scn.sensing == SensingSection()  # defaults
    assert scn.safety == SafetySection(
        accel_stop_ratio=1.5, torque_saturation_stop_s=0.1, grip_force_limit_n=200.0
    )
    assert scn.success == SuccessSection(position_tol_m=0.005, orientation_tol_deg=1.0)


def test_paper_vibration_is_nominal_plus_vibration():
    nominal = load_scenario("paper-nominal").to_dict()
    vib = load_scenario("paper-vibration")
    assert vib.disturbance.vibration == VibrationSection(
        amplitude_mps2=0.5, frequency_hz=5.0, direction=(0.0, 0.0, 1.0)
    )
    assert vib.duration_s == 20.0
    changed = vib.to_dict()
    for key in ("name", "description", "disturbance"):
        changed.pop(key)
        nominal.pop(key)
    assert changed == nominal


def test_baxter_handling_values_match_the_file():
    scn = load_scenario("baxter-handling")
    assert scn.robot.name == "baxter"
    assert scn.task.box_size_m == (0.25, 0.30, 0.20)
    assert scn.task.box_mass_kg == 3.0
    assert scn.task.box_com_offset_m == (0.0, 0.03, 0.0)
    assert scn.task.grasp_left == (0.0, 0.15, 0.08, 0.0, math.pi, 0.0)
    assert scn.task.start_pose == "home"
    assert scn.duration_s == 3.0 + 4.0 + 3.0 + 1.0 + 1.0 + 1.0 + 1.5


@pytest.mark.parametrize("name", HANDLING)
def test_shipped_waypoints_are_reachable_from_the_start_pose(name):
    scn = load_scenario(name)
    robot = scn.load_robot()
    ik = DualArmIK(robot, scn.task.grasp_left, scn.task.grasp_right)
    result = ik.solve(scn.task.waypoints, scn.task.start_configuration(robot))
    # both tool frames hold the box at every waypoint, checked by Pinocchio FK
    dyn = da.Dynamics(robot)
    lim = robot.limits
    for q, box in zip(result.q, scn.task.waypoints):
        assert np.all(q >= lim.q_min) and np.all(q <= lim.q_max)
        tools = dyn.tool_poses(q)
        for side in ("left", "right"):
            dp, dr = pose_error(pose_from_xyzrpy(box) @ ik.grasp[side], tools[side])
            assert dp <= 1e-4 and np.rad2deg(dr) <= 0.05, (name, side, dp, dr)


def test_baxter_grasp_points_the_gripper_down():
    scn = load_scenario("baxter-handling")
    robot = scn.load_robot()
    ik = DualArmIK(robot, scn.task.grasp_left)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        grasp = ik.grasp[side]
        assert grasp[:3, 2] == pytest.approx([0.0, 0.0, -1.0], abs=1e-9)  # tool z down
        assert grasp[:3, 3] == pytest.approx([0.0, sign * 0.15, 0.08])  # on the side wall


# --- schema ---------------------------------------------------------------------------------


def test_defaults_of_each_section():
    scn = load_scenario("paper-nominal", overrides={})
    minimal = Scenario.from_dict(
        {
            "name": "x",
            "task": {
                k: v
                for k, v in scn.to_dict()["task"].items()
                if k in ("box_size_m", "box_mass_kg", "box_com_offset_m", "grasp_left", "waypoints")
            },
        }
    )
    assert minimal.robot == RobotSection(name="sda10", carrier="none")
    assert minimal.task.start_pose == "ready"
    assert minimal.task.dwell_s == 0.5
    assert minimal.task.segment_duration_s is None
    assert minimal.duration_s is None
    assert minimal.disturbance.vibration == VibrationSection(
        amplitude_mps2=0.0, frequency_hz=5.0, direction=(0.0, 0.0, 1.0)
    )
    assert minimal.mismatch == MismatchSection(
        payload_known=False,
        mass_scale_range=(0.9, 1.1),
        viscous_damping_nms=0.0,
        coulomb_friction_nm=0.0,
    )
    assert minimal.sensing == SensingSection(
        encoder_noise_rad=1e-5, velocity_filter_hz=50.0, delay_steps=0
    )
    assert minimal.timing == TimingSection(physics_dt_s=0.0005, control_dt_s=0.001, settle_s=2.0)
    assert minimal.planner == PlannerSection(mode="min_accel", accel_scale=0.8)


def test_scalar_dwell_rests_at_intermediate_waypoints():
    scn = load_scenario(
        "paper-nominal", overrides={"task.dwell_s": 0.5, "task.segment_duration_s": [1, 2, 3]}
    )
    assert scn.task.dwell_per_waypoint_s == (0.0, 0.5, 0.5, 0.0)
    assert scn.duration_s == 6.0 + 1.0


def test_duration_is_none_without_segment_durations():
    scn = load_scenario("paper-nominal", overrides={"task.segment_duration_s": None})
    assert scn.task.segment_duration_s is None
    assert scn.duration_s is None


def test_sections_are_frozen():
    scn = load_scenario("paper-nominal")
    with pytest.raises(ValueError, match="frozen"):
        scn.task.box_mass_kg = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="frozen"):
        scn.name = "other"  # type: ignore[misc]


def test_unit_direction_normalises_and_keeps_the_given_direction():
    vib = VibrationSection(direction=(3.0, 0.0, 4.0))
    assert vib.direction == (3.0, 0.0, 4.0)
    assert vib.unit_direction == pytest.approx((0.6, 0.0, 0.8))


@pytest.mark.parametrize("section", SECTIONS, ids=lambda s: s.__name__)
def test_every_field_is_documented(section):
    doc = section.__doc__ or ""
    for field in section.model_fields:
        assert field in doc, f"{section.__name__}.{field} is not in its docstring"


def test_to_dict_is_json_and_round_trips():
    for name in SHIPPED:
        scn = load_scenario(name)
        data = json.loads(json.dumps(scn.to_dict()))
        again = Scenario.from_dict(data)
        assert again == scn
        assert hash(again) == hash(scn)
        assert again.source is None  # source is not part of equality
        assert load_scenario(name) == scn  # loading the same file twice


def test_controller_tables_validate_and_are_returned_as_copies(tmp_path):
    path = write(
        tmp_path,
        MINIMAL + '[controllers.composite]\ngamma = 500.0\nswitching = "sat"\nlam = [5, 5.5]\n'
        "[controllers.pid]\nkp = 100\n",
    )
    scn = load_scenario(path)
    assert scn.controller_params("composite") == {
        "gamma": 500.0,
        "switching": "sat",
        "lam": [5, 5.5],
    }
    assert scn.controller_params("pid") == {"kp": 100}
    assert scn.controller_params("smc") == {}
    params = scn.controller_params("composite")
    params["gamma"] = 1.0
    assert scn.controller_params("composite")["gamma"] == 500.0
    with pytest.raises(ConfigError, match="unknown controller 'nope'.*composite"):
        scn.controller_params("nope")


def test_relative_robot_path_is_resolved_against_the_toml_folder(tmp_path):
    urdf = Path(da.__file__).parent / "robot" / "descriptions" / "sda10.urdf"
    (tmp_path / "robots").mkdir()
    shutil.copy(urdf, tmp_path / "robots" / "my_robot.urdf")
    (tmp_path / "scenarios").mkdir()
    text = MINIMAL.replace(
        'name = "tiny"\n', 'name = "tiny"\n[robot]\nname = "../robots/my_robot.urdf"\n'
    )
    path = write(tmp_path / "scenarios", text)
    scn = load_scenario(path)
    assert Path(scn.robot.name) == (tmp_path / "robots" / "my_robot.urdf").resolve()


def test_start_configuration_named_and_explicit(sda10):
    scn = load_scenario("paper-nominal")
    assert scn.task.start_configuration(sda10) == pytest.approx(sda10.pose("ready"))
    q = [0.1] * sda10.nv
    explicit = scn.with_overrides({"task.start_pose": q})
    assert explicit.task.start_configuration(sda10) == pytest.approx(q)
    with pytest.raises(ConfigError, match=r"task\.start_pose.*'nope'.*home, ready"):
        scn.with_overrides({"task.start_pose": "nope"}).task.start_configuration(sda10)
    with pytest.raises(ConfigError, match=r"task\.start_pose has 3 joint values.*15 joints"):
        scn.with_overrides({"task.start_pose": [0, 0, 0]}).task.start_configuration(sda10)


# --- overrides ------------------------------------------------------------------------------


def test_overrides_change_exactly_the_field_asked():
    base = load_scenario("paper-nominal")
    scn = load_scenario(
        "paper-nominal",
        overrides={
            "disturbance.vibration.amplitude_mps2": 0.8,
            "task.box_mass_kg": 5,
            "controllers.composite.gamma": 500.0,
        },
    )
    assert scn.disturbance.vibration.amplitude_mps2 == 0.8
    assert scn.task.box_mass_kg == 5.0 and isinstance(scn.task.box_mass_kg, float)
    assert scn.controller_params("composite") == {
        **base.controller_params("composite"),
        "gamma": 500.0,
    }
    got, want = scn.to_dict(), base.to_dict()
    assert got["disturbance"]["vibration"].pop("amplitude_mps2") == 0.8
    assert want["disturbance"]["vibration"].pop("amplitude_mps2") == 0.0
    assert got["task"].pop("box_mass_kg") == 5.0
    assert want["task"].pop("box_mass_kg") == 12.0
    assert got["controllers"]["composite"].pop("gamma") == 500.0
    assert want["controllers"]["composite"].pop("gamma") == 5000.0
    assert got == want


@pytest.mark.parametrize(
    "section", ["robot", "task", "mismatch", "sensing", "timing", "planner", "safety", "success"]
)
def test_every_field_can_be_overridden_with_its_own_value(section):
    base = load_scenario("paper-nominal")
    values = base.to_dict()[section]
    for key, value in values.items():
        assert load_scenario("paper-nominal", overrides={f"{section}.{key}": value}) == base


def test_override_is_validated_like_the_file():
    with pytest.raises(ConfigError) as info:
        load_scenario("paper-nominal", overrides={"task.box_mass_kg": -5.0})
    msg = str(info.value)
    assert "paper-nominal.toml: task.box_mass_kg: Input should be greater than 0" in msg
    assert "override task.box_mass_kg" in msg


@pytest.mark.parametrize(
    ("key", "level", "valid"),
    [
        ("task.box_colour", "[task]", "kind, segment_duration_s, dwell_s, start_pose, box_size_m"),
        ("colour", "the top level", "name, description, robot, planner, success, task"),
        ("disturbance.vibrations.amplitude_mps2", "[disturbance]", "vibration"),
        ("disturbance.vibration.phase", "[disturbance.vibration]", "amplitude_mps2"),
        ("controllers.lqr.q", "[controllers]", ", ".join(CONTROLLERS)),
        ("controllers.pid.gain", "[controllers.pid]", PID_PARAMS),
    ],
)
def test_unknown_override_key_lists_the_valid_keys(key, level, valid):
    with pytest.raises(ConfigError) as info:
        load_scenario("paper-nominal", overrides={key: 1.0})
    msg = str(info.value)
    assert f"override {key!r}" in msg
    assert f"valid keys of {level}: {valid}" in msg


def test_override_below_a_value_is_rejected():
    with pytest.raises(ConfigError, match=r"task\.box_mass_kg .*not a table"):
        load_scenario("paper-nominal", overrides={"task.box_mass_kg.x": 1.0})


@pytest.mark.parametrize(
    ("text", "key", "value"),
    [
        ("task.box_mass_kg=5.5", "task.box_mass_kg", 5.5),
        ("sensing.delay_steps=2", "sensing.delay_steps", 2),
        ("sensing.encoder_noise_rad = 1e-6", "sensing.encoder_noise_rad", 1e-6),
        ("a.b=-3", "a.b", -3),
        ("mismatch.payload_known=true", "mismatch.payload_known", True),
        ("mismatch.payload_known=false", "mismatch.payload_known", False),
        ("robot.name=baxter", "robot.name", "baxter"),
        ('robot.name="baxter"', "robot.name", "baxter"),
        ("robot.name='my robot.urdf'", "robot.name", "my robot.urdf"),
        ("description=a b c", "description", "a b c"),
        ("description=", "description", ""),
        ("disturbance.vibration.direction=[0,0,1]", "disturbance.vibration.direction", [0, 0, 1]),
        ("task.dwell_s=[1.0, 0.5]", "task.dwell_s", [1.0, 0.5]),
        ("x=a=b", "x", "a=b"),
    ],
)
def test_parse_override(text, key, value):
    parsed = parse_override(text)
    assert parsed == (key, value)
    assert type(parsed.value) is type(value)
    assert parsed.key == key


@pytest.mark.parametrize("text", ["task.box_mass_kg", "=5", "a..b=1", " .a=1"])
def test_parse_override_rejects_malformed_text(text):
    with pytest.raises(ConfigError, match="override"):
        parse_override(text)


def test_parsed_overrides_feed_load_scenario():
    overrides = dict(parse_override(s) for s in ["robot.carrier=planar", "task.box_mass_kg=3"])
    scn = load_scenario("paper-nominal", overrides=overrides)
    assert scn.robot.carrier == "planar"
    assert scn.task.box_mass_kg == 3.0


# --- errors in files ------------------------------------------------------------------------


def test_malformed_toml_names_the_file_and_line(tmp_path):
    path = write(tmp_path, 'name = "x"\n[task]\nbox_mass_kg = = 3\n', name="broken.toml")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "broken.toml" in msg
    assert "line 3" in msg


def test_unknown_field_in_a_section_lists_the_valid_fields(tmp_path):
    path = write(tmp_path, MINIMAL + 'box_colour = "red"\n', name="colour.toml")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "colour.toml: task.box_colour: unknown field" in msg
    for field in HandlingSection.model_fields:
        assert field in msg


def test_unknown_section_lists_the_valid_sections(tmp_path):
    path = write(tmp_path, MINIMAL + "[noise]\nlevel = 1\n")
    with pytest.raises(
        ConfigError,
        match=r"noise: unknown field; valid fields of the top level: "
        r"name, description, robot, planner, success, task",
    ):
        load_scenario(path)


def test_negative_mass_in_a_file_names_file_and_field(tmp_path):
    path = write(tmp_path, MINIMAL.replace("box_mass_kg = 12.0", "box_mass_kg = -1.0"), "neg.toml")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert "neg.toml: task.box_mass_kg: Input should be greater than 0 (got -1.0)" in str(
        info.value
    )


def test_all_errors_are_listed_one_per_line(tmp_path):
    text = (
        MINIMAL.replace("box_mass_kg = 12.0", "box_mass_kg = -1.0")
        + "[sensing]\ndelay_steps = -1\n"
    )
    path = write(tmp_path, text, "two.toml")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "(2 errors)" in msg
    assert "two.toml: task.box_mass_kg:" in msg
    assert "two.toml: sensing.delay_steps: Input should be greater than or equal to 0" in msg


def test_control_period_not_a_multiple_names_both_values(tmp_path):
    path = write(tmp_path, MINIMAL + "[timing]\nphysics_dt_s = 0.0005\ncontrol_dt_s = 0.0007\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "timing.control_dt_s = 0.0007 is not a multiple of timing.physics_dt_s = 0.0005" in msg
    assert "scn.toml" in msg


@pytest.mark.parametrize(
    ("physics", "control"),
    [(0.0005, 0.001), (0.001, 0.001), (1e-4, 3e-3), (0.002, 0.01), (0.0001, 0.0007)],
)
def test_control_period_multiples_are_accepted(physics, control):
    timing = TimingSection(physics_dt_s=physics, control_dt_s=control)
    assert timing.substeps == round(control / physics)


def test_control_period_shorter_than_the_physics_step_is_rejected():
    with pytest.raises(ConfigError, match="not a multiple"):
        load_scenario("paper-nominal", overrides={"timing.control_dt_s": 0.00025})


def test_unknown_controller_table_lists_the_valid_controllers(tmp_path):
    path = write(tmp_path, MINIMAL + "[controllers.lqr]\nq = 1.0\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "controllers.lqr: unknown controller" in msg
    assert ", ".join(CONTROLLERS) in msg


def test_unknown_controller_parameter_lists_the_valid_ones(tmp_path):
    path = write(tmp_path, MINIMAL + "[controllers.composite]\ngammma = 1.0\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "controllers.composite.gammma: unknown parameter" in msg
    assert ", ".join(CONTROLLERS["composite"].Params.field_names()) in msg


def test_controller_parameter_value_must_be_a_toml_scalar_or_list(tmp_path):
    path = write(tmp_path, MINIMAL + "[controllers.pid]\nkp = [1.0, { left = 1 }]\n")
    with pytest.raises(ConfigError, match=r"controllers\.pid\.kp: must be a finite number"):
        load_scenario(path)
    # a table of numbers is a per-group gain: its keys must be group names, its values numbers
    path = write(tmp_path, MINIMAL + '[controllers.pid]\nkp = { left = "x" }\n')
    with pytest.raises(ConfigError, match=r"controllers\.pid\.kp\.left: must be a finite number"):
        load_scenario(path)
    path = write(tmp_path, MINIMAL + "[controllers.pid]\nkp = { a = 1 }\n")
    message = r"controllers\.pid\.kp: unknown group\(s\) 'a'; valid: carrier, torso, left, right"
    with pytest.raises(ConfigError, match=message):
        load_scenario(path)


def test_unknown_scenario_name_lists_the_shipped_names():
    with pytest.raises(ConfigError) as info:
        load_scenario("paper-nominall")
    msg = str(info.value)
    assert "unknown scenario 'paper-nominall'" in msg
    assert ", ".join(SHIPPED) in msg


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_scenario(tmp_path / "none.toml")


@pytest.mark.parametrize(
    ("overrides", "field", "fragment"),
    [
        ({"robot.carrier": "wheels"}, "robot.carrier", "Input should be 'none' or 'planar'"),
        ({"planner.mode": "fast"}, "planner.mode", "'min_accel' or 'fixed_accel'"),
        ({"robot.name": "sda11"}, "robot.name", "valid: sda10, baxter, talos, tiago_pro, or a"),
        ({"task.box_size_m": [0.3, 0.0, 0.2]}, "task.box_size_m[1]", "greater than 0"),
        ({"task.box_com_offset_m": [0.0, 0.1]}, "task.box_com_offset_m[2]", "missing entry"),
        ({"task.waypoints": [[0.8, 0, 1, 0, 0, 0]]}, "task.waypoints", "at least 2 items"),
        (
            {"task.segment_duration_s": [1.0, 2.0]},
            "task.segment_duration_s has 2 entries",
            "len(task.waypoints) - 1 = 3",
        ),
        (
            {"task.segment_duration_s": [1.0, 0.0, 1.0]},
            "task.segment_duration_s[1]",
            "greater than 0",
        ),
        ({"task.dwell_s": [1.0, 1.0]}, "task.dwell_s has 2 entries", "len(task.waypoints) = 4"),
        ({"task.dwell_s": -0.5}, "task.dwell_s", ">= 0"),
        ({"task.start_pose": [0.1, "x"]}, "task.start_pose", "named robot pose"),
        ({"task.box_mass_kg": "12"}, "task.box_mass_kg", "valid number"),
        ({"task.box_mass_kg": True}, "task.box_mass_kg", "valid number"),
        ({"task.box_mass_kg": math.inf}, "task.box_mass_kg", "finite number"),
        (
            {"disturbance.vibration.direction": [0, 0, 0]},
            "disturbance.vibration.direction",
            "nonzero length",
        ),
        (
            {"disturbance.vibration.amplitude_mps2": -0.1},
            "disturbance.vibration.amplitude_mps2",
            "greater than or equal to 0",
        ),
        (
            {"disturbance.vibration.frequency_hz": 0.0},
            "disturbance.vibration.frequency_hz",
            "greater than 0",
        ),
        ({"mismatch.mass_scale_range": [1.1, 0.9]}, "mismatch.mass_scale_range", "low <= high"),
        (
            {"mismatch.mass_scale_range": [0.0, 0.9]},
            "mismatch.mass_scale_range[0]",
            "greater than 0",
        ),
        ({"mismatch.payload_known": "yes"}, "mismatch.payload_known", "valid boolean"),
        ({"sensing.delay_steps": 1.5}, "sensing.delay_steps", "valid integer"),
        ({"sensing.velocity_filter_hz": 0}, "sensing.velocity_filter_hz", "greater than 0"),
        ({"planner.accel_scale": 1.2}, "planner.accel_scale", "less than or equal to 1"),
        ({"safety.accel_stop_ratio": 1.0}, "safety.accel_stop_ratio", "greater than 1"),
        ({"success.position_tol_m": 0.0}, "success.position_tol_m", "greater than 0"),
        ({"name": ""}, "name", "at least 1 character"),
        ({"task": 3}, "task", "valid dictionary"),
    ],
)
def test_bad_values_name_the_dotted_field_and_allowed_values(overrides, field, fragment):
    with pytest.raises(ConfigError) as info:
        load_scenario("paper-nominal", overrides=overrides)
    msg = str(info.value)
    assert f"paper-nominal.toml: {field}" in msg
    assert fragment in msg


def test_config_error_is_a_value_error():
    with pytest.raises(ValueError):
        load_scenario("paper-nominal", overrides={"task.box_mass_kg": 0.0})
