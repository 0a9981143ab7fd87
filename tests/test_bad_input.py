"""Bad input, everywhere: one table through the public API and the CLI.

Every row is a call with one bad input. It must raise the library's own error (the class
given, a :class:`~dualarm.errors.DualArmError`) whose message matches the pattern: the field
named and its valid range, options or shape. Never another exception, never acceptance.
The CLI rows must exit with code 2 and print the message, without a traceback.

Row groups: robots, limits, plans, exports (``export_trajectory``), controllers, scenarios
(files), overrides, simulate, sweeps, CLI arguments (``dualarm plan --export`` included).
"""

import dataclasses
import math
import re

import numpy as np
import pytest
from typer.testing import CliRunner

import dualarm as da
from dualarm.cli import app
from dualarm.config import parse_override
from dualarm.errors import (
    ConfigError,
    DualArmError,
    ExportError,
    InfeasibleTrajectory,
    LimitsError,
    ModelError,
    OutputError,
)
from dualarm.trials.engine import Backend
from dualarm.trials.sweep import run_sweep
from dualarm.trials.sweep_spec import Sweep
from short_trial import SHORT

runner = CliRunner()


@pytest.fixture(scope="module")
def robot():
    return da.load_robot("sda10")


class Ctx:
    """What a row's call may use: the robot, its limits, a zero pose, a temp folder."""

    def __init__(self, robot, tmp_path):
        self.robot, self.lim, self.tmp = robot, robot.limits, tmp_path
        self.nv = robot.nv
        self.z = np.zeros(robot.nv)

    def plan(self, accel_scale=0.8):
        """home -> ready, as ``dualarm plan --to ready`` plans it (exports in 3 points)."""
        rob = self.robot
        return da.plan_synchronized(
            rob.pose("home"), rob.pose("ready"), rob.limits, accel_scale=accel_scale
        )

    def export(self, name="p.yaml", **kwargs):
        return da.export_trajectory(self.plan(), self.tmp / name, **kwargs)

    def blocker(self):
        """A regular file, to put an output path below it."""
        path = self.tmp / "file"
        path.write_text("keep me")
        return path

    def limits(self, **changes):
        lim = self.lim
        fields = dict(
            q_min=lim.q_min, q_max=lim.q_max, v_max=lim.v_max, a_max=lim.a_max, tau_max=lim.tau_max
        )
        fields.update(changes)
        return da.JointLimits(**fields)

    def pid(self, **params):
        return da.make_controller("pid", self.robot, dt=0.001, **params)

    def scenario_file(self, text, name="bad.toml"):
        path = self.tmp / name
        path.write_text(text)
        return path

    def override(self, key, value, scenario="paper-nominal"):
        return da.load_scenario(scenario, overrides={key: value})

    def sweep(self, **fields):
        data = {
            "name": "t",
            "scenario": "paper-vibration",
            "controllers": ["pid"],
            "seeds": 1,
            "base": dict(SHORT),
        }
        data.update(fields)
        return Sweep.from_dict(data)


NAN = math.nan
SCN = "paper-nominal.toml"

# (id, call(ctx), error class, pattern the message must match)
API_ROWS = [
    # ---------------------------------------------------------------- robots
    (
        "robot-unknown-name",
        lambda c: da.load_robot("nope"),
        ModelError,
        r"unknown robot 'nope'; valid built-in names: sda10, baxter, talos, tiago_pro, or a path",
    ),
    (
        "robot-missing-file",
        lambda c: da.load_robot(c.tmp / "absent.urdf"),
        ModelError,
        r"robot description file not found: .*absent\.urdf",
    ),
    (
        "robot-bad-tool-frame",
        lambda c: da.load_robot("sda10", tools={"left": "nolink", "right": "arm_right_link_7_t"}),
        ModelError,
        r"tools\['left'\] = 'nolink' is not a frame",
    ),
    (
        "robot-name-int",
        lambda c: da.load_robot(123),
        ModelError,
        r"name_or_path must be a built-in robot name \(sda10, baxter, talos, tiago_pro\) or a path "
        r"\(str or pathlib\.Path\) to a \.urdf or MJCF \.xml file, got 123 \(int\)",
    ),
    (
        "robot-name-none",
        lambda c: da.load_robot(None),
        ModelError,
        r"name_or_path must be a built-in robot name .* got None \(NoneType\)",
    ),
    (
        "robot-name-list",
        lambda c: da.load_robot(["sda10"]),
        ModelError,
        r"name_or_path must be .* got \['sda10'\] \(list\)",
    ),
    (
        "robot-bad-tool-frame-lists-links",
        lambda c: da.load_robot("sda10", tools=("nope", "arm_right_link_7_t")),
        ModelError,
        r"tools\['left'\] = 'nope' is not a frame of "
        r"sda10\.urdf; valid links: base_link, torso_link_b1, arm_left_link_1_s, .*arm_right_tcp$",
    ),
    (
        "robot-bad-tool-frame-closest",
        lambda c: da.load_robot("baxter", tools=("left_hnd", "right_hand")),
        ModelError,
        r"tools\['left'\] = 'left_hnd' is not a frame of "
        r"baxter\.urdf; closest of its \d+ links: left_hand_link, ",
    ),
    (
        "robot-bad-tool-frame-found-tree",
        lambda c: da.load_robot("talos", tools=("arm_left_7_lnk", "arm_right_7_link")),
        ModelError,
        r"tools left frame 'arm_left_7_lnk' is "
        r"not a frame of the model; closest of its \d+ links: arm_left_7_link, ",
    ),
    (
        "robot-tools-missing-right",
        lambda c: da.load_robot("sda10", tools={"left": "x"}),
        ModelError,
        r"tools must name 'left' and 'right' frames, got keys \['left'\]",
    ),
    (
        "robot-unknown-carrier",
        lambda c: da.load_robot("sda10", carrier="wheels"),
        ModelError,
        r"unknown carrier 'wheels'; valid: None, planar",
    ),
    (
        "robot-empty-group",
        lambda c: da.load_robot("sda10", groups={"left": ["nojoint"]}),
        ModelError,
        r"groups\['right'\] must name at least one joint",
    ),
    # ---------------------------------------------------------------- limits
    (
        "limits-negative-v_max",
        lambda c: c.limits(v_max=-c.lim.v_max),
        LimitsError,
        r"v_max must be > 0; joint '\w+' has v_max=-",
    ),
    (
        "limits-nan-a_max",
        lambda c: c.limits(a_max=np.full(c.nv, NAN)),
        LimitsError,
        r"a_max must be finite; entry 0 is nan",
    ),
    (
        "limits-wrong-length",
        lambda c: c.limits(tau_max=c.lim.tau_max[:3]),
        LimitsError,
        r"tau_max must have length 15, got length 3",
    ),
    (
        "limits-inverted",
        lambda c: c.limits(q_min=c.lim.q_max, q_max=c.lim.q_min),
        LimitsError,
        r"q_min must be < q_max; joint '\w+' has q_min=2\.96706 >= q_max=-2\.96706",
    ),
    (
        "limits-zero-tau_max",
        lambda c: c.limits(tau_max=np.zeros(c.nv)),
        LimitsError,
        r"tau_max must be > 0; joint '\w+' has tau_max=0",
    ),
    (
        "limits-text",
        lambda c: c.limits(v_max="fast"),
        LimitsError,
        r"v_max must be a vector of numbers, got 'fast'",
    ),
    # ---------------------------------------------------------------- plans
    (
        "plan-infeasible-duration",
        lambda c: da.plan_synchronized(c.z, c.z + 0.5, c.lim, duration=0.01),
        InfeasibleTrajectory,
        r"duration=0\.01 s is too short: joint '\w+' needs at least 1\.29\d* s",
    ),
    (
        "plan-wrong-q-length",
        lambda c: da.plan_synchronized(c.z[:3], c.z[:3], c.lim),
        ConfigError,
        r"q_start must have shape \(15,\), one entry per joint",
    ),
    (
        "plan-nan-goal",
        lambda c: da.plan_synchronized(c.z, np.full(c.nv, NAN), c.lim),
        ConfigError,
        r"q_goal\[0\] \(joint 'torso_joint_b1'\) must be finite, got nan",
    ),
    (
        "plan-unknown-mode",
        lambda c: da.plan_synchronized(c.z, c.z + 0.1, c.lim, mode="fast"),
        ConfigError,
        r"mode must be one of 'min_accel', 'fixed_accel'; got 'fast'",
    ),
    (
        "plan-accel-scale-0",
        lambda c: da.plan_synchronized(c.z, c.z + 0.1, c.lim, accel_scale=0.0),
        ConfigError,
        r"accel_scale must be in \(0, 1\], got 0\.0",
    ),
    (
        "plan-accel-scale-2",
        lambda c: da.plan_synchronized(c.z, c.z + 0.1, c.lim, accel_scale=2.0),
        ConfigError,
        r"accel_scale must be in \(0, 1\], got 2\.0",
    ),
    (
        "plan-goal-out-of-range",
        lambda c: da.plan_synchronized(c.z, c.z + 100, c.lim),
        InfeasibleTrajectory,
        r"q_goal\[0\] .* = 100 is outside its range \[q_min, q_max\]",
    ),
    (
        "plan-negative-duration",
        lambda c: da.plan_synchronized(c.z, c.z + 0.1, c.lim, duration=-1.0),
        ConfigError,
        r"duration must be a finite number of seconds >= 0",
    ),
    (
        "plan-duration-text",
        lambda c: da.plan_synchronized(c.z, c.z + 0.1, c.lim, duration="long"),
        ConfigError,
        r"duration must be a number of seconds >= 0, got 'long'",
    ),
    (
        "plan-v_start-over-v_max",
        lambda c: da.plan_synchronized(c.z, c.z + 0.1, c.lim, v_start=c.lim.v_max * 2),
        InfeasibleTrajectory,
        r"v_start\[0\] .* exceeds v_max; valid range \[-v_max, v_max\]",
    ),
    (
        "plan-q-text",
        lambda c: da.plan_synchronized("home", c.z, c.lim),
        ConfigError,
        r"q_start must be a vector of numbers, got 'home'",
    ),
    (
        "path-one-waypoint",
        lambda c: da.plan_path([c.z], c.lim),
        ConfigError,
        r"waypoints must have shape \(K, 15\) with K >= 2",
    ),
    (
        "path-negative-dwell",
        lambda c: da.plan_path([c.z, c.z + 0.1], c.lim, dwell=-1.0),
        ConfigError,
        r"dwell must be a finite number of seconds >= 0, got -1\.0",
    ),
    (
        "path-durations-length",
        lambda c: da.plan_path([c.z, c.z + 0.1], c.lim, durations=[1.0, 2.0]),
        ConfigError,
        r"durations must have one entry per segment \(1\)",
    ),
    # ---------------------------------------------------------------- exports
    (
        "export-unknown-suffix",
        lambda c: c.export("p.json"),
        ConfigError,
        r"export path must end in \.yaml \(or \.yml\), \.mcap or \.csv \(or give format=, one "
        r"of yaml, mcap, csv\); got '.*p\.json'",
    ),
    (
        "export-no-suffix",
        lambda c: c.export("plan"),
        ConfigError,
        r"export path must end in \.yaml .*; got '.*plan'",
    ),
    (
        "export-unknown-format",
        lambda c: c.export(format="xml"),
        ConfigError,
        r"format must be one of yaml, mcap, csv \(or None: from the file's suffix\); got 'xml'",
    ),
    (
        "export-format-contradicts-suffix",
        lambda c: c.export("p.yaml", format="csv"),
        ConfigError,
        r"format='csv' contradicts the suffix of '.*p\.yaml' \(yaml\); give a path "
        r"ending in \.csv or format='yaml'",
    ),
    (
        "export-mcap-without-suffix",
        lambda c: c.export("p.bag", format="mcap"),
        ConfigError,
        r"an mcap export's path must end in \.mcap, got '.*p\.bag'",
    ),
    (
        "export-unknown-robot-format",
        lambda c: c.export(robot_format="abb"),
        ConfigError,
        r"robot_format must be one of motoros2, jtc; got 'abb'",
    ),
    (
        "export-max-points-1",
        lambda c: c.export(max_points=1),
        ConfigError,
        r"max_points must be an integer in \[2, 200\] for robot_format 'motoros2', got 1",
    ),
    (
        "export-max-points-over-cap",
        lambda c: c.export(max_points=201),
        ConfigError,
        r"max_points must be an integer in \[2, 200\] for robot_format 'motoros2', got 201",
    ),
    (
        "export-max-points-text",
        lambda c: c.export(max_points="many"),
        ConfigError,
        r"max_points must be an integer in \[2, 200\] for robot_format 'motoros2', got 'many'",
    ),
    (
        "export-max-points-jtc-1",
        lambda c: c.export(robot_format="jtc", max_points=1),
        ConfigError,
        r"max_points must be an integer >= 2 for robot_format 'jtc', got 1",
    ),
    (
        "export-tolerance-negative",
        lambda c: c.export(tolerance_rad=-1e-4),
        ConfigError,
        r"tolerance_rad must be a finite number > 0, got -0\.0001",
    ),
    (
        "export-tolerance-zero",
        lambda c: c.export(tolerance_rad=0.0),
        ConfigError,
        r"tolerance_rad must be a finite number > 0, got 0\.0",
    ),
    (
        "export-tolerance-nan",
        lambda c: c.export(tolerance_rad=NAN),
        ConfigError,
        r"tolerance_rad must be a finite number > 0, got nan",
    ),
    (
        "export-goal-tolerance-negative",
        lambda c: c.export(goal_tolerance_rad=-0.1),
        ConfigError,
        r"goal_tolerance_rad must be a finite number >= 0, got -0\.1",
    ),
    (
        "export-goal-time-tolerance-negative",
        lambda c: c.export(goal_time_tolerance_s=-1.0),
        ConfigError,
        r"goal_time_tolerance_s must be a finite number >= 0, got -1\.0",
    ),
    (
        "export-check-dt-zero",
        lambda c: c.export(check_dt_s=0.0),
        ConfigError,
        r"check_dt_s must be a finite number > 0, got 0\.0",
    ),
    (
        "export-unknown-option",
        lambda c: c.export(points=3),
        ConfigError,
        r"unknown export option\(s\) \['points'\]; valid: robot_format, max_points, "
        r"tolerance_rad, goal_tolerance_rad, goal_time_tolerance_s, check_dt_s",
    ),
    (
        "export-options-not-options",
        lambda c: c.export(options={"max_points": 3}),
        ConfigError,
        r"options must be an ExportOptions \(dualarm\.ExportOptions\(\.\.\.\)\) or None, got dict",
    ),
    (
        "export-no-limits",
        lambda c: da.export_trajectory(
            dataclasses.replace(c.plan(), limits=None), c.tmp / "p.yaml"
        ),
        ConfigError,
        r"export needs the joint limits: the trajectory carries none, pass limits=robot\.limits",
    ),
    (
        "export-limits-not-limits",
        lambda c: c.export(limits="sda10"),
        ConfigError,
        r"limits must be a JointLimits \(robot\.limits\) or None \(the plan's own\), got str",
    ),
    (
        "export-path-not-a-path",
        lambda c: da.export_trajectory(c.plan(), 5),
        ConfigError,
        r"path must be a file path \(str or pathlib\.Path\) ending in \.yaml, \.mcap or \.csv, "
        r"got int",
    ),
    (
        "export-not-a-trajectory",
        lambda c: da.export_trajectory(c.z, c.tmp / "p.yaml"),
        ConfigError,
        r"traj must be a planned trajectory, got ndarray",
    ),
    (
        "export-accel-scale-1",
        lambda c: da.export_trajectory(c.plan(accel_scale=1.0), c.tmp / "p.yaml"),
        ExportError,
        r"joint '\w+': the cubic's peak \|acceleration\| "
        r"3\.00001 is beyond a_max = 3 \(a plan that uses a limit fully leaves no room for the "
        r"controller's cubic: plan at a lower accel_scale\)",
    ),
    (
        "export-yaml-under-proc",
        lambda c: c.export("/proc/no/p.yaml"),
        OutputError,
        r"cannot write the output file '/proc/no/p\.yaml': No such file or directory \(at "
        r"'/proc/no'\)",
    ),
    (
        "export-mcap-under-proc",
        lambda c: c.export("/proc/no/p.mcap"),
        OutputError,
        r"cannot write the output folder of p\.mcap '/proc/no': No such file or directory",
    ),
    (
        "export-csv-below-a-file",
        lambda c: c.export(str(c.blocker() / "p.csv")),
        OutputError,
        r"cannot write the output file '.*/file/p\.csv': a file of that name exists where a "
        r"folder is needed",
    ),
    (
        "export-mcap-below-a-file",
        lambda c: c.export(str(c.blocker() / "p.mcap")),
        OutputError,
        r"cannot write the output folder of p\.mcap '.*/file': a file of that name exists where "
        r"a folder is needed",
    ),
    # ---------------------------------------------------------------- controllers
    (
        "ctrl-unknown-name",
        lambda c: da.make_controller("lqr", c.robot, dt=0.001),
        ConfigError,
        r"unknown controller 'lqr'; valid: pid, computed_torque, smc, composite, slotine_li",
    ),
    (
        "ctrl-unknown-param",
        lambda c: c.pid(kpp=1.0),
        ConfigError,
        r"unknown parameter\(s\) 'kpp' for controller 'pid'; valid: kp, ki, kd, omega_n",
    ),
    (
        "ctrl-gain-text-big",
        lambda c: c.pid(kp="big"),
        ConfigError,
        r"pid parameter kp must be a finite number, a list of numbers \(one per joint\), a table "
        r"of numbers by group or None \(automatic\), got 'big'",
    ),
    (
        "ctrl-gain-table",
        lambda c: c.pid(kd={"a": 1}),
        ConfigError,
        r"pid parameter kd: unknown group\(s\) 'a'; valid: carrier, torso, left, right",
    ),
    ("ctrl-gain-negative", lambda c: c.pid(kp=-1.0), ConfigError, r"kp must be > 0; entry 0"),
    (
        "ctrl-gain-wrong-length",
        lambda c: da.make_controller("smc", c.robot, dt=0.001, lam=[1.0, 2.0]),
        ConfigError,
        r"lam must be a scalar or have length 15, got shape \(2,\)",
    ),
    (
        "ctrl-gain-nested",
        lambda c: c.pid(kp=[[1.0, 2.0]]),
        ConfigError,
        r"pid parameter kp must be a finite number, a list of numbers",
    ),
    (
        "ctrl-gain-bool",
        lambda c: c.pid(omega_n=True),
        ConfigError,
        r"pid parameter omega_n must be a finite number, got True",
    ),
    (
        "ctrl-gain-nan",
        lambda c: c.pid(omega_n=NAN),
        ConfigError,
        r"PID omega_n must be > 0, got nan",
    ),
    (
        "ctrl-flag-not-bool",
        lambda c: da.make_controller("composite", c.robot, dt=0.001, compensation="yes"),
        ConfigError,
        r"composite parameter compensation must be true or false, got 'yes'",
    ),
    (
        "ctrl-int-param-fraction",
        lambda c: da.make_controller("composite", c.robot, dt=0.001, n_sets=5.5),
        ConfigError,
        r"n_sets must be an integer >= 2, got 5\.5",
    ),
    (
        "ctrl-unknown-switching",
        lambda c: da.make_controller("smc", c.robot, dt=0.001, switching="bang"),
        ConfigError,
        r"switching must be one of sign, sat, tanh, super_twisting; got 'bang'",
    ),
    (
        "ctrl-switching-number",
        lambda c: da.make_controller("smc", c.robot, dt=0.001, switching=3),
        ConfigError,
        r"switching must be one of sign, sat, tanh, super_twisting; got 3",
    ),
    (
        "ctrl-rho-text",
        lambda c: da.make_controller("composite", c.robot, dt=0.001, rho="big"),
        ConfigError,
        r"rho must be a number, per-joint numbers or 'auto'; got 'big'",
    ),
    (
        "ctrl-dt-zero",
        lambda c: da.make_controller("pid", c.robot, dt=0.0),
        ConfigError,
        r"dt must be a finite control period > 0 \[s\], got 0\.0",
    ),
    (
        "ctrl-unknown-model",
        lambda c: da.make_controller("smc", c.robot, dt=0.001, model="exact"),
        ConfigError,
        r"unknown model 'exact'; valid: a Dynamics object, nominal",
    ),
    (
        "ctrl-robot-name-not-model",
        lambda c: da.make_controller("pid", "sda10", dt=0.001),
        ConfigError,
        r"robot must be a RobotModel \(dualarm\.load_robot\(\.\.\.\)\), got str",
    ),
    (
        "ctrl-compute-wrong-shape",
        lambda c: c.pid().compute(0.0, c.z[:3], c.z, c.z, c.z, c.z),
        ConfigError,
        r"q must have shape \(15,\), got \(3,\)",
    ),
    (
        "ctrl-compute-nan",
        lambda c: c.pid().compute(0.0, c.z, c.z * NAN, c.z, c.z, c.z),
        ConfigError,
        r"v must be finite; entry 0 is nan",
    ),
    # ---------------------------------------------------------------- scenarios
    (
        "scn-unknown-name",
        lambda c: da.load_scenario("nope"),
        ConfigError,
        r"unknown scenario 'nope'; shipped scenarios: auto-handling, baxter-free-tracking, .*"
        r"paper-nominal",
    ),
    (
        "scn-missing-file",
        lambda c: da.load_scenario(c.tmp / "absent.toml"),
        ConfigError,
        r"scenario file not found: .*absent\.toml",
    ),
    (
        "scn-malformed-toml",
        lambda c: da.load_scenario(
            c.scenario_file('extends = "paper-nominal"\n[task\nbox_mass_kg = 3\n')
        ),
        ConfigError,
        r"bad\.toml: malformed TOML: .*line 2",
    ),
    (
        "scn-unknown-key",
        lambda c: da.load_scenario(
            c.scenario_file('extends = "paper-nominal"\n[task]\nbox_mas_kg = 3.0\n')
        ),
        ConfigError,
        r"bad\.toml: task\.box_mas_kg: unknown field; valid fields of \[task\]: kind, ",
    ),
    (
        "scn-wrong-type",
        lambda c: da.load_scenario(
            c.scenario_file('extends = "paper-nominal"\n[task]\nbox_mass_kg = "heavy"\n')
        ),
        ConfigError,
        r"bad\.toml: task\.box_mass_kg: Input should be a valid number \(got 'heavy'\)",
    ),
    (
        "scn-missing-parent",
        lambda c: da.load_scenario(c.scenario_file('extends = "paper-nope"\n')),
        ConfigError,
        r"bad\.toml: extends 'paper-nope': unknown scenario 'paper-nope'; shipped scenarios:",
    ),
    (
        "scn-circular-extends",
        lambda c: (
            c.scenario_file('extends = "b.toml"\n', "a.toml"),
            da.load_scenario(c.scenario_file('extends = "a.toml"\n', "b.toml")),
        ),
        ConfigError,
        r"circular extends: b\.toml -> a\.toml -> b\.toml",
    ),
    (
        "scn-controller-table-gain-text",
        lambda c: da.load_scenario(
            c.scenario_file('extends = "paper-nominal"\n[controllers.pid]\nkp = "big"\n')
        ),
        ConfigError,
        r"bad\.toml: controllers\.pid\.kp: pid parameter kp must be a finite number",
    ),
    # ---------------------------------------------------------------- overrides
    (
        "ovr-unknown-key",
        lambda c: c.override("task.box_mas_kg", 1.0),
        ConfigError,
        r"override 'task\.box_mas_kg': unknown key 'box_mas_kg'; valid keys of \[task\]: kind",
    ),
    (
        "ovr-negative-mass",
        lambda c: c.override("task.box_mass_kg", -1.0),
        ConfigError,
        rf"{SCN}: task\.box_mass_kg: Input should be greater than 0 \(got -1\.0\) \[set by "
        r"override task\.box_mass_kg\]",
    ),
    (
        "ovr-text-for-number",
        lambda c: c.override("task.box_mass_kg", "heavy"),
        ConfigError,
        r"task\.box_mass_kg: Input should be a valid number \(got 'heavy'\)",
    ),
    (
        "ovr-nan",
        lambda c: c.override("task.box_mass_kg", NAN),
        ConfigError,
        r"task\.box_mass_kg: Input should be a finite number \(got nan\)",
    ),
    (
        "ovr-inf",
        lambda c: c.override("disturbance.vibration.amplitude_mps2", math.inf),
        ConfigError,
        r"disturbance\.vibration\.amplitude_mps2: Input should be a finite number",
    ),
    (
        "ovr-none",
        lambda c: c.override("task.box_mass_kg", None),
        ConfigError,
        r"task\.box_mass_kg: Input should be a valid number \(got None\)",
    ),
    (
        "ovr-below-a-value",
        lambda c: c.override("task.box_mass_kg.x", 1.0),
        ConfigError,
        r"override 'task\.box_mass_kg\.x': task\.box_mass_kg in the file is 12\.0, not a table",
    ),
    (
        "ovr-not-a-mapping",
        lambda c: da.load_scenario("paper-nominal", overrides=[("a", 1)]),
        ConfigError,
        r"overrides must be a mapping of dotted keys to values",
    ),
    (
        "ovr-key-not-text",
        lambda c: c.override(1, 2),
        ConfigError,
        r"override key must be a non-empty dotted string, got 1",
    ),
    (
        "ovr-empty-key-part",
        lambda c: c.override("task..box", 1),
        ConfigError,
        r"override 'task\.\.box': unknown key ''; valid keys of \[task\]: kind",
    ),
    (
        "ovr-periods-not-dividing",
        lambda c: c.override("timing.control_dt_s", 0.0007),
        ConfigError,
        r"timing\.control_dt_s = 0\.0007 is not a multiple of timing\.physics_dt_s",
    ),
    (
        "ovr-unknown-task-kind",
        lambda c: c.override("task.kind", "juggle"),
        ConfigError,
        r"task\.kind: unknown kind 'juggle'; valid: handling, free_tracking, auto_handling \[set "
        r"by override task\.kind\]",
    ),
    (
        "ovr-unknown-robot",
        lambda c: c.override("robot.name", "nope"),
        ConfigError,
        r"robot\.name: unknown robot 'nope'; valid: sda10, baxter",
    ),
    (
        "ovr-controller-gain-text",
        lambda c: c.override("controllers.pid.kp", "big"),
        ConfigError,
        r"controllers\.pid\.kp: pid parameter kp must be a finite number.*\[set by override "
        r"controllers\.pid\.kp\]",
    ),
    (
        "ovr-unknown-controller",
        lambda c: c.override("controllers.lqr.kp", 1.0),
        ConfigError,
        r"unknown key 'lqr'; valid keys of \[controllers\]: pid, computed_torque, smc",
    ),
    (
        "ovr-short-waypoint",
        lambda c: c.override("task.waypoints", [[0, 0]]),
        ConfigError,
        r"task\.waypoints\[0\]\[2\]: missing entry: task\.waypoints\[0\] needs more than 2",
    ),
    (
        "parse-no-equals",
        lambda c: parse_override("novalue"),
        ConfigError,
        r"override 'novalue' must be KEY=VALUE, e\.g\. task\.box_mass_kg=5\.0",
    ),
    (
        "parse-empty-key",
        lambda c: parse_override("=3"),
        ConfigError,
        r"override '=3': the key must be dotted field names",
    ),
    (
        "parse-line-break",
        lambda c: parse_override("a=1\n2"),
        ConfigError,
        r"override 'a': the value must be on one line",
    ),
    # ---------------------------------------------------------------- simulate
    (
        "sim-unknown-controller",
        lambda c: da.simulate("paper-nominal", controller="lqr"),
        ConfigError,
        r"unknown controller 'lqr'; valid: pid, computed_torque",
    ),
    (
        "sim-unknown-model",
        lambda c: da.simulate("paper-nominal", model="exact"),
        ConfigError,
        r"unknown model 'exact'; valid: nominal, fuzzy",
    ),
    (
        "sim-negative-seed",
        lambda c: da.simulate("paper-nominal", seed=-1),
        ConfigError,
        r"seed must be a whole number >= 0, got -1",
    ),
    (
        "sim-seed-text",
        lambda c: da.simulate("paper-nominal", seed="x"),
        ConfigError,
        r"seed must be a whole number >= 0, got 'x'",
    ),
    (
        "sim-params-not-mapping",
        lambda c: da.simulate("paper-nominal", controller="pid", controller_params=[1]),
        ConfigError,
        r"controller_params must be a mapping",
    ),
    (
        "sim-param-gain-text",
        lambda c: da.simulate("paper-nominal", controller="pid", controller_params={"kp": "big"}),
        ConfigError,
        r"pid parameter kp must be a finite",
    ),
    # ---------------------------------------------------------------- sweeps
    (
        "sweep-unknown-field",
        lambda c: c.sweep(repeats=3),
        ConfigError,
        r"unknown field 'repeats'; valid fields: name, description, scenario, controllers",
    ),
    (
        "sweep-grid-not-list",
        lambda c: c.sweep(grid={"disturbance.vibration.amplitude_mps2": 0.5}),
        ConfigError,
        r"\[grid\] 'disturbance\.vibration\.amplitude_mps2': must be a non-empty list",
    ),
    (
        "sweep-grid-bad-value",
        lambda c: c.sweep(grid={"disturbance.vibration.amplitude_mps2": [0.5, -1.0]}),
        ConfigError,
        r"amplitude_mps2 = -1\.0\): .*greater than or equal to 0",
    ),
    (
        "sweep-grid-unknown-key",
        lambda c: c.sweep(grid={"task.dwell": [0.1]}),
        ConfigError,
        r"unknown key 'dwell'; valid keys of \[task\]: kind",
    ),
    (
        "sweep-negative-seed",
        lambda c: c.sweep(seeds=[0, -1]),
        ConfigError,
        r"seeds must be a count N >= 1 \(meaning 0 \.\. N-1\) or a non-empty list of ints >= 0",
    ),
    (
        "sweep-controller-not-text",
        lambda c: c.sweep(controllers=[["pid"]]),
        ConfigError,
        r"controllers: unknown controller \['pid'\]; valid: pid, computed_torque",
    ),
    (
        "sweep-plugin-not-module",
        lambda c: c.sweep(plugins=["no such"]),
        ConfigError,
        r"plugins: 'no such' is not a module name",
    ),
    (
        "sweep-unknown-backend",
        lambda c: Backend("ray"),
        ConfigError,
        r"unknown backend 'ray'; valid: local, dask",
    ),
    (
        "sweep-workers-zero",
        lambda c: Backend("local", workers=0),
        ConfigError,
        r"workers must be an int >= 1 \(or None: one per CPU\), got 0",
    ),
    (
        "sweep-workers-text",
        lambda c: Backend("local", workers="two"),
        ConfigError,
        r"workers must be an int >= 1 \(or None: one per CPU\), got 'two'",
    ),
    (
        "sweep-bad-address",
        lambda c: Backend("dask", address="localhost"),
        ConfigError,
        r"address must be a Dask scheduler address tcp://HOST:PORT, got 'localhost'",
    ),
    (
        "sweep-not-a-sweep",
        lambda c: run_sweep({"name": "x"}, c.tmp / "out"),
        ConfigError,
        r"sweep must be a Sweep \(Sweep\.from_toml\(path\)\)",
    ),
]


@pytest.mark.parametrize(
    ("call", "error", "pattern"), [r[1:] for r in API_ROWS], ids=[r[0] for r in API_ROWS]
)
def test_bad_api_input(robot, tmp_path, call, error, pattern):
    assert issubclass(error, DualArmError)
    with pytest.raises(DualArmError) as caught:
        call(Ctx(robot, tmp_path))
    assert type(caught.value) is error, repr(caught.value)
    assert re.search(pattern, str(caught.value), re.S), str(caught.value)


EXPORT_ROWS = [r for r in API_ROWS if r[0].startswith("export-")]


@pytest.mark.parametrize("call", [r[1] for r in EXPORT_ROWS], ids=[r[0] for r in EXPORT_ROWS])
def test_a_refused_export_writes_nothing(robot, tmp_path, call):
    """No file, no temp file, no folder: only the blocker file a row may have made."""
    with pytest.raises(DualArmError):
        call(Ctx(robot, tmp_path))
    assert sorted(p.name for p in tmp_path.iterdir()) in ([], ["file"])
    if (tmp_path / "file").exists():
        assert (tmp_path / "file").read_text() == "keep me"


SWEEP_TOML = """name = "t"
scenario = "paper-vibration"
controllers = ["pid"]
[base]
"task.dwell_s" = [0.1, 0.1]
"""

# (id, argv (``{tmp}`` is the temp folder), pattern the output must match)
CLI_ROWS = [
    (
        "cli-set-no-equals",
        ["simulate", "paper-nominal", "--set", "novalue"],
        r"error: override 'novalue' must be KEY=VALUE",
    ),
    (
        "cli-set-unknown-key",
        ["simulate", "paper-nominal", "--set", "task.nope=1"],
        r"unknown key 'nope'; valid keys of \[task\]: kind",
    ),
    (
        "cli-set-bad-value",
        ["simulate", "paper-nominal", "--set", "task.box_mass_kg=-1"],
        r"task\.box_mass_kg: Input should be greater than 0",
    ),
    (
        "cli-set-gain-text",
        ["simulate", "paper-nominal", "--set", "controllers.pid.kp=big"],
        r"pid parameter kp must be a finite number",
    ),
    (
        "cli-simulate-unknown-controller",
        ["simulate", "paper-nominal", "--controller", "lqr"],
        r"unknown controller 'lqr'; valid: pid",
    ),
    (
        "cli-simulate-unknown-scenario",
        ["simulate", "paper-nope"],
        r"unknown scenario 'paper-nope'; shipped scenarios:",
    ),
    ("cli-plan-short-target", ["plan", "--to", "1,2,3"], r"--to needs 15 joint values, got 3"),
    (
        "cli-plan-text-target",
        ["plan", "--to", "up"],
        r"--to must be a named pose \(.*\) or 15 comma-separated joint values",
    ),
    (
        "cli-plan-unknown-mode",
        ["plan", "--to", "ready", "--mode", "fast"],
        r"mode must be one of 'min_accel', 'fixed_accel'; got 'fast'",
    ),
    (
        "cli-plan-accel-scale",
        ["plan", "--to", "ready", "--accel-scale", "2"],
        r"accel_scale must be in \(0, 1\], got 2\.0",
    ),
    (
        "cli-export-robot-format",
        ["plan", "--to", "ready", "--export", "{tmp}/out/p.yaml", "--robot-format", "foo"],
        r"error: --robot-format: robot_format must be one of motoros2, jtc; got 'foo'",
    ),
    (
        "cli-export-max-points-0",
        ["plan", "--to", "ready", "--export", "{tmp}/out/p.yaml", "--max-points", "0"],
        r"error: --max-points: max_points must be an integer in \[2, 200\] "
        r"for robot_format 'motoros2', got 0",
    ),
    (
        "cli-export-max-points-jtc-1",
        [
            "plan",
            "--to",
            "ready",
            "--export",
            "{tmp}/out/p.yaml",
            "--robot-format",
            "jtc",
            "--max-points",
            "1",
        ],
        r"error: --max-points: max_points must be an integer >= 2 for robot_format 'jtc', got 1",
    ),
    (
        "cli-export-max-points-text",
        ["plan", "--to", "ready", "--export", "{tmp}/out/p.yaml", "--max-points", "many"],
        r"Invalid value for '--max-points': .*valid integer",
    ),
    (
        "cli-export-tolerance-nan",
        ["plan", "--to", "ready", "--export", "{tmp}/out/p.yaml", "--tolerance", "nan"],
        r"error: --tolerance: tolerance_rad must be a finite number > 0, got nan",
    ),
    (
        "cli-export-tolerance-zero",
        ["plan", "--to", "ready", "--export", "{tmp}/out/p.yaml", "--tolerance", "0"],
        r"error: --tolerance: tolerance_rad must be a finite number > 0, got 0\.0",
    ),
    (
        "cli-export-goal-tolerance-negative",
        ["plan", "--to", "ready", "--export", "{tmp}/out/p.yaml", "--goal-tolerance", "-0.1"],
        r"error: --goal-tolerance: goal_tolerance_rad must be a finite number >= 0, got -0\.1",
    ),
    (
        "cli-export-goal-time-tolerance-negative",
        ["plan", "--to", "ready", "--export", "{tmp}/out/p.yaml", "--goal-time-tolerance", "-1"],
        r"error: --goal-time-tolerance: "
        r"goal_time_tolerance_s must be a finite number >= 0, got -1\.0",
    ),
    (
        "cli-export-unknown-suffix",
        ["plan", "--to", "ready", "--export", "{tmp}/out/p.json"],
        r"error: export path must end in \.yaml \(or \.yml\), \.mcap or \.csv",
    ),
    (
        "cli-export-accel-scale-1",
        ["plan", "--to", "ready", "--accel-scale", "1.0", "--export", "{tmp}/out/p.yaml"],
        r"error: no cubic from t = .* is beyond a_max = 3 .*plan at a lower accel_scale",
    ),
    (
        "cli-export-mcap-under-proc",
        ["plan", "--to", "ready", "--export", "/proc/no/x.mcap"],
        r"error: cannot write the output folder of x\.mcap '/proc/no': No such file or directory",
    ),
    (
        "cli-export-yaml-under-proc",
        ["plan", "--to", "ready", "--export", "/proc/no/x.yaml"],
        r"error: cannot write the output file '/proc/no/x\.yaml': No such file or directory",
    ),
    (
        "cli-export-below-a-file",
        ["plan", "--to", "ready", "--export", "{tmp}/s.toml/p.mcap"],
        r"error: cannot write the output folder of p\.mcap '.*s\.toml': a file of that name "
        r"exists where a folder is needed",
    ),
    (
        "cli-export-option-without-export",
        ["plan", "--to", "ready", "--robot-format", "jtc"],
        r"error: --robot-format only applies to an export: add --export PATH \(\.yaml, \.mcap or "
        r"\.csv\) or leave it out",
    ),
    (
        "cli-export-options-without-export",
        ["plan", "--to", "ready", "--max-points", "50", "--tolerance", "1e-5"],
        r"error: --max-points, --tolerance only apply to an export",
    ),
    ("cli-models-unknown-robot", ["models", "nope"], r"unknown robot 'nope'; valid built-in"),
    (
        "cli-sweep-missing-file",
        ["sweep", "{tmp}/absent.toml", "--out", "{tmp}/out"],
        r"sweep file not found",
    ),
    (
        "cli-sweep-unknown-backend",
        ["sweep", "{tmp}/s.toml", "--out", "{tmp}/out", "--backend", "ray"],
        r"unknown backend 'ray'; valid: local, dask",
    ),
    (
        "cli-sweep-workers-zero",
        ["sweep", "{tmp}/s.toml", "--out", "{tmp}/out", "--workers", "0"],
        r"workers must be an int >= 1",
    ),
]


@pytest.mark.parametrize(
    ("argv", "pattern"), [r[1:] for r in CLI_ROWS], ids=[r[0] for r in CLI_ROWS]
)
def test_bad_cli_input(tmp_path, argv, pattern):
    (tmp_path / "s.toml").write_text(SWEEP_TOML)
    args = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    result = runner.invoke(app, args, env={"COLUMNS": "400"})
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and not isinstance(result.exception, Exception)
    assert re.search(pattern, result.output, re.S), result.output
    assert not (tmp_path / "out").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_the_table_is_large_and_distinct():
    ids = [r[0] for r in API_ROWS] + [r[0] for r in CLI_ROWS]
    assert len(ids) == len(set(ids)) and len(ids) >= 60
    groups = {i.split("-")[0] for i in ids}
    assert {
        "robot",
        "limits",
        "plan",
        "export",
        "ctrl",
        "scn",
        "ovr",
        "sim",
        "sweep",
        "cli",
    } <= groups
    assert len(EXPORT_ROWS) >= 10 and sum(i.startswith("cli-export-") for i in ids) >= 10
