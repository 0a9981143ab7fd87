"""Bad input, everywhere: one table through the public API and the CLI.

Every row is a call with one bad input. It must raise the library's own error (the class
given, a :class:`~dualarm.errors.DualArmError`) whose message matches the pattern: the field
named and its valid range, options or shape. Never another exception, never acceptance.
The CLI rows must exit with code 2 and print the message, without a traceback.

Row groups: robots, limits, plans, controllers, scenarios (files), overrides, simulate,
sweeps, CLI arguments. Exports (``export_trajectory``) are not here yet.
"""

import math
import re

import numpy as np
import pytest
from typer.testing import CliRunner

import dualarm as da
from dualarm.cli import app
from dualarm.errors import (
    ConfigError,
    DualArmError,
    InfeasibleTrajectory,
    LimitsError,
    ModelError,
)
from dualarm.experiments import Sweep, run_sweep
from dualarm.experiments.engine import Backend
from dualarm.tasks import parse_override

runner = CliRunner()

PICK = [0.85, 0.0, 0.8, 0.0, 0.0, 0.0]
SHORT = {
    "task.waypoints": [PICK, [0.85, 0.0, 0.9, 0.0, 0.0, 0.0]],
    "task.segment_duration_s": [1.0],
    "task.dwell_s": [0.1, 0.1],
    "timing.settle_s": 0.1,
}


@pytest.fixture(scope="module")
def robot():
    return da.load_robot("sda10")


class Ctx:
    """What a row's call may use: the robot, its limits, a zero pose, a temp folder."""

    def __init__(self, robot, tmp_path):
        self.robot, self.lim, self.tmp = robot, robot.limits, tmp_path
        self.nv = robot.nv
        self.z = np.zeros(robot.nv)

    def limits(self, **changes):
        lim = self.lim
        fields = dict(q_min=lim.q_min, q_max=lim.q_max, v_max=lim.v_max, a_max=lim.a_max,
                      tau_max=lim.tau_max)  # fmt: skip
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
        data = {"name": "t", "scenario": "paper-vibration", "controllers": ["pid"], "seeds": 1,
                "base": dict(SHORT)}  # fmt: skip
        data.update(fields)
        return Sweep.from_dict(data)


NAN = math.nan
SCN = "paper-nominal.toml"

# (id, call(ctx), error class, pattern the message must match)
API_ROWS = [
    # ---------------------------------------------------------------- robots
    ("robot-unknown-name", lambda c: da.load_robot("nope"), ModelError,
     r"unknown robot 'nope'; valid built-in names: sda10, baxter, talos, tiago_pro, or a path"),
    ("robot-missing-file", lambda c: da.load_robot(c.tmp / "absent.urdf"), ModelError,
     r"robot description file not found: .*absent\.urdf"),
    ("robot-bad-tool-frame", lambda c: da.load_robot("sda10", tools={"left": "nolink",
     "right": "arm_right_link_7_t"}), ModelError, r"tools\['left'\] = 'nolink' is not a frame"),
    ("robot-tools-missing-right", lambda c: da.load_robot("sda10", tools={"left": "x"}),
     ModelError, r"tools must name 'left' and 'right' frames, got keys \['left'\]"),
    ("robot-unknown-carrier", lambda c: da.load_robot("sda10", carrier="wheels"), ModelError,
     r"unknown carrier 'wheels'; valid: None, planar"),
    ("robot-empty-group", lambda c: da.load_robot("sda10", groups={"left": ["nojoint"]}),
     ModelError, r"groups\['right'\] must name at least one joint"),
    # ---------------------------------------------------------------- limits
    ("limits-negative-v_max", lambda c: c.limits(v_max=-c.lim.v_max), LimitsError,
     r"v_max must be > 0; joint '\w+' has v_max=-"),
    ("limits-nan-a_max", lambda c: c.limits(a_max=np.full(c.nv, NAN)), LimitsError,
     r"a_max must be finite; entry 0 is nan"),
    ("limits-wrong-length", lambda c: c.limits(tau_max=c.lim.tau_max[:3]), LimitsError,
     r"tau_max must have length 15, got length 3"),
    ("limits-inverted", lambda c: c.limits(q_min=c.lim.q_max, q_max=c.lim.q_min), LimitsError,
     r"q_min must be < q_max; joint '\w+' has q_min=2\.96706 >= q_max=-2\.96706"),
    ("limits-zero-tau_max", lambda c: c.limits(tau_max=np.zeros(c.nv)), LimitsError,
     r"tau_max must be > 0; joint '\w+' has tau_max=0"),
    ("limits-text", lambda c: c.limits(v_max="fast"), LimitsError,
     r"v_max must be a vector of numbers, got 'fast'"),
    # ---------------------------------------------------------------- plans
    ("plan-infeasible-duration", lambda c: da.plan_synchronized(c.z, c.z + 0.5, c.lim,
     duration=0.01), InfeasibleTrajectory,
     r"duration=0\.01 s is too short: joint '\w+' needs at least 1\.29\d* s"),
    ("plan-wrong-q-length", lambda c: da.plan_synchronized(c.z[:3], c.z[:3], c.lim),
     ConfigError, r"q_start must have shape \(15,\), one entry per joint"),
    ("plan-nan-goal", lambda c: da.plan_synchronized(c.z, np.full(c.nv, NAN), c.lim),
     ConfigError, r"q_goal\[0\] \(joint 'torso_joint_b1'\) must be finite, got nan"),
    ("plan-unknown-mode", lambda c: da.plan_synchronized(c.z, c.z + 0.1, c.lim, mode="fast"),
     ConfigError, r"mode must be one of 'min_accel', 'fixed_accel'; got 'fast'"),
    ("plan-accel-scale-0", lambda c: da.plan_synchronized(c.z, c.z + 0.1, c.lim,
     accel_scale=0.0), ConfigError, r"accel_scale must be in \(0, 1\], got 0\.0"),
    ("plan-accel-scale-2", lambda c: da.plan_synchronized(c.z, c.z + 0.1, c.lim,
     accel_scale=2.0), ConfigError, r"accel_scale must be in \(0, 1\], got 2\.0"),
    ("plan-goal-out-of-range", lambda c: da.plan_synchronized(c.z, c.z + 100, c.lim),
     InfeasibleTrajectory, r"q_goal\[0\] .* = 100 is outside its range \[q_min, q_max\]"),
    ("plan-negative-duration", lambda c: da.plan_synchronized(c.z, c.z + 0.1, c.lim,
     duration=-1.0), ConfigError, r"duration must be a finite number of seconds >= 0"),
    ("plan-duration-text", lambda c: da.plan_synchronized(c.z, c.z + 0.1, c.lim,
     duration="long"), ConfigError, r"duration must be a number of seconds >= 0, got 'long'"),
    ("plan-v_start-over-v_max", lambda c: da.plan_synchronized(c.z, c.z + 0.1, c.lim,
     v_start=c.lim.v_max * 2), InfeasibleTrajectory,
     r"v_start\[0\] .* exceeds v_max; valid range \[-v_max, v_max\]"),
    ("plan-q-text", lambda c: da.plan_synchronized("home", c.z, c.lim), ConfigError,
     r"q_start must be a vector of numbers, got 'home'"),
    ("path-one-waypoint", lambda c: da.plan_path([c.z], c.lim), ConfigError,
     r"waypoints must have shape \(K, 15\) with K >= 2"),
    ("path-negative-dwell", lambda c: da.plan_path([c.z, c.z + 0.1], c.lim, dwell=-1.0),
     ConfigError, r"dwell must be a finite number of seconds >= 0, got -1\.0"),
    ("path-durations-length", lambda c: da.plan_path([c.z, c.z + 0.1], c.lim,
     durations=[1.0, 2.0]), ConfigError, r"durations must have one entry per segment \(1\)"),
    # ---------------------------------------------------------------- controllers
    ("ctrl-unknown-name", lambda c: da.make_controller("lqr", c.robot, dt=0.001), ConfigError,
     r"unknown controller 'lqr'; valid: pid, computed_torque, smc, composite, slotine_li"),
    ("ctrl-unknown-param", lambda c: c.pid(kpp=1.0), ConfigError,
     r"unknown parameter\(s\) 'kpp' for controller 'pid'; valid: kp, ki, kd, omega_n"),
    ("ctrl-gain-text-big", lambda c: c.pid(kp="big"), ConfigError,
     r"pid parameter kp must be a finite number, a list of numbers \(one per joint\), a table "
     r"of numbers by group or None \(automatic\), got 'big'"),
    ("ctrl-gain-table", lambda c: c.pid(kd={"a": 1}), ConfigError,
     r"pid parameter kd: unknown group\(s\) 'a'; valid: carrier, torso, left, right"),
    ("ctrl-gain-negative", lambda c: c.pid(kp=-1.0), ConfigError, r"kp must be > 0; entry 0"),
    ("ctrl-gain-wrong-length", lambda c: da.make_controller("smc", c.robot, dt=0.001,
     lam=[1.0, 2.0]), ConfigError, r"lam must be a scalar or have length 15, got shape \(2,\)"),
    ("ctrl-gain-nested", lambda c: c.pid(kp=[[1.0, 2.0]]), ConfigError,
     r"pid parameter kp must be a finite number, a list of numbers"),
    ("ctrl-gain-bool", lambda c: c.pid(omega_n=True), ConfigError,
     r"pid parameter omega_n must be a finite number, got True"),
    ("ctrl-gain-nan", lambda c: c.pid(omega_n=NAN), ConfigError,
     r"PID omega_n must be > 0, got nan"),
    ("ctrl-flag-not-bool", lambda c: da.make_controller("composite", c.robot, dt=0.001,
     compensation="yes"), ConfigError,
     r"composite parameter compensation must be true or false, got 'yes'"),
    ("ctrl-int-param-fraction", lambda c: da.make_controller("composite", c.robot, dt=0.001,
     n_sets=5.5), ConfigError, r"n_sets must be an integer >= 2, got 5\.5"),
    ("ctrl-unknown-switching", lambda c: da.make_controller("smc", c.robot, dt=0.001,
     switching="bang"), ConfigError,
     r"switching must be one of sign, sat, tanh, super_twisting; got 'bang'"),
    ("ctrl-switching-number", lambda c: da.make_controller("smc", c.robot, dt=0.001,
     switching=3), ConfigError, r"switching must be one of sign, sat, tanh, super_twisting; got 3"),
    ("ctrl-rho-text", lambda c: da.make_controller("composite", c.robot, dt=0.001,
     rho="big"), ConfigError, r"rho must be a number, per-joint numbers or 'auto'; got 'big'"),
    ("ctrl-dt-zero", lambda c: da.make_controller("pid", c.robot, dt=0.0), ConfigError,
     r"dt must be a finite control period > 0 \[s\], got 0\.0"),
    ("ctrl-unknown-model", lambda c: da.make_controller("smc", c.robot, dt=0.001,
     model="exact"), ConfigError, r"unknown model 'exact'; valid: a Dynamics object, nominal"),
    ("ctrl-robot-name-not-model", lambda c: da.make_controller("pid", "sda10", dt=0.001),
     ConfigError, r"robot must be a RobotModel \(dualarm\.load_robot\(\.\.\.\)\), got str"),
    ("ctrl-compute-wrong-shape", lambda c: c.pid().compute(0.0, c.z[:3], c.z, c.z, c.z, c.z),
     ConfigError, r"q must have shape \(15,\), got \(3,\)"),
    ("ctrl-compute-nan", lambda c: c.pid().compute(0.0, c.z, c.z * NAN, c.z, c.z, c.z),
     ConfigError, r"v must be finite; entry 0 is nan"),
    # ---------------------------------------------------------------- scenarios
    ("scn-unknown-name", lambda c: da.load_scenario("nope"), ConfigError,
     r"unknown scenario 'nope'; shipped scenarios: auto-handling, baxter-free-tracking, .*"
     r"paper-nominal"),
    ("scn-missing-file", lambda c: da.load_scenario(c.tmp / "absent.toml"), ConfigError,
     r"scenario file not found: .*absent\.toml"),
    ("scn-malformed-toml", lambda c: da.load_scenario(c.scenario_file(
     'extends = "paper-nominal"\n[task\nbox_mass_kg = 3\n')), ConfigError,
     r"bad\.toml: malformed TOML: .*line 2"),
    ("scn-unknown-key", lambda c: da.load_scenario(c.scenario_file(
     'extends = "paper-nominal"\n[task]\nbox_mas_kg = 3.0\n')), ConfigError,
     r"bad\.toml: task\.box_mas_kg: unknown field; valid fields of \[task\]: kind, "),
    ("scn-wrong-type", lambda c: da.load_scenario(c.scenario_file(
     'extends = "paper-nominal"\n[task]\nbox_mass_kg = "heavy"\n')), ConfigError,
     r"bad\.toml: task\.box_mass_kg: Input should be a valid number \(got 'heavy'\)"),
    ("scn-missing-parent", lambda c: da.load_scenario(c.scenario_file(
     'extends = "paper-nope"\n')), ConfigError,
     r"bad\.toml: extends 'paper-nope': unknown scenario 'paper-nope'; shipped scenarios:"),
    ("scn-circular-extends", lambda c: (c.scenario_file('extends = "b.toml"\n', "a.toml"),
     da.load_scenario(c.scenario_file('extends = "a.toml"\n', "b.toml"))), ConfigError,
     r"circular extends: b\.toml -> a\.toml -> b\.toml"),
    ("scn-controller-table-gain-text", lambda c: da.load_scenario(c.scenario_file(
     'extends = "paper-nominal"\n[controllers.pid]\nkp = "big"\n')), ConfigError,
     r"bad\.toml: controllers\.pid\.kp: pid parameter kp must be a finite number"),
    # ---------------------------------------------------------------- overrides
    ("ovr-unknown-key", lambda c: c.override("task.box_mas_kg", 1.0), ConfigError,
     r"override 'task\.box_mas_kg': unknown key 'box_mas_kg'; valid keys of \[task\]: kind"),
    ("ovr-negative-mass", lambda c: c.override("task.box_mass_kg", -1.0), ConfigError,
     rf"{SCN}: task\.box_mass_kg: Input should be greater than 0 \(got -1\.0\) \[set by "
     r"override task\.box_mass_kg\]"),
    ("ovr-text-for-number", lambda c: c.override("task.box_mass_kg", "heavy"), ConfigError,
     r"task\.box_mass_kg: Input should be a valid number \(got 'heavy'\)"),
    ("ovr-nan", lambda c: c.override("task.box_mass_kg", NAN), ConfigError,
     r"task\.box_mass_kg: Input should be a finite number \(got nan\)"),
    ("ovr-inf", lambda c: c.override("disturbance.vibration.amplitude_mps2", math.inf),
     ConfigError, r"disturbance\.vibration\.amplitude_mps2: Input should be a finite number"),
    ("ovr-none", lambda c: c.override("task.box_mass_kg", None), ConfigError,
     r"task\.box_mass_kg: Input should be a valid number \(got None\)"),
    ("ovr-below-a-value", lambda c: c.override("task.box_mass_kg.x", 1.0), ConfigError,
     r"override 'task\.box_mass_kg\.x': task\.box_mass_kg in the file is 12\.0, not a table"),
    ("ovr-not-a-mapping", lambda c: da.load_scenario("paper-nominal", overrides=[("a", 1)]),
     ConfigError, r"overrides must be a mapping of dotted keys to values"),
    ("ovr-key-not-text", lambda c: c.override(1, 2), ConfigError,
     r"override key must be a non-empty dotted string, got 1"),
    ("ovr-empty-key-part", lambda c: c.override("task..box", 1), ConfigError,
     r"override 'task\.\.box': unknown key ''; valid keys of \[task\]: kind"),
    ("ovr-periods-not-dividing", lambda c: c.override("timing.control_dt_s", 0.0007),
     ConfigError, r"timing\.control_dt_s = 0\.0007 is not a multiple of timing\.physics_dt_s"),
    ("ovr-unknown-task-kind", lambda c: c.override("task.kind", "juggle"), ConfigError,
     r"task\.kind: unknown kind 'juggle'; valid: handling, free_tracking, auto_handling \[set "
     r"by override "
     r"task\.kind\]"),
    ("ovr-unknown-robot", lambda c: c.override("robot.name", "nope"), ConfigError,
     r"robot\.name: unknown robot 'nope'; valid: sda10, baxter"),
    ("ovr-controller-gain-text", lambda c: c.override("controllers.pid.kp", "big"), ConfigError,
     r"controllers\.pid\.kp: pid parameter kp must be a finite number.*\[set by override "
     r"controllers\.pid\.kp\]"),
    ("ovr-unknown-controller", lambda c: c.override("controllers.lqr.kp", 1.0), ConfigError,
     r"unknown key 'lqr'; valid keys of \[controllers\]: pid, computed_torque, smc"),
    ("ovr-short-waypoint", lambda c: c.override("task.waypoints", [[0, 0]]), ConfigError,
     r"task\.waypoints\[0\]\[2\]: missing entry: task\.waypoints\[0\] needs more than 2"),
    ("parse-no-equals", lambda c: parse_override("novalue"), ConfigError,
     r"override 'novalue' must be KEY=VALUE, e\.g\. task\.box_mass_kg=5\.0"),
    ("parse-empty-key", lambda c: parse_override("=3"), ConfigError,
     r"override '=3': the key must be dotted field names"),
    ("parse-line-break", lambda c: parse_override("a=1\n2"), ConfigError,
     r"override 'a': the value must be on one line"),
    # ---------------------------------------------------------------- simulate
    ("sim-unknown-controller", lambda c: da.simulate("paper-nominal", controller="lqr"),
     ConfigError, r"unknown controller 'lqr'; valid: pid, computed_torque"),
    ("sim-unknown-model", lambda c: da.simulate("paper-nominal", model="exact"), ConfigError,
     r"unknown model 'exact'; valid: nominal, fuzzy"),
    ("sim-negative-seed", lambda c: da.simulate("paper-nominal", seed=-1), ConfigError,
     r"seed must be a whole number >= 0, got -1"),
    ("sim-seed-text", lambda c: da.simulate("paper-nominal", seed="x"), ConfigError,
     r"seed must be a whole number >= 0, got 'x'"),
    ("sim-params-not-mapping", lambda c: da.simulate("paper-nominal", controller="pid",
     controller_params=[1]), ConfigError, r"controller_params must be a mapping"),
    ("sim-param-gain-text", lambda c: da.simulate("paper-nominal", controller="pid",
     controller_params={"kp": "big"}), ConfigError, r"pid parameter kp must be a finite"),
    # ---------------------------------------------------------------- sweeps
    ("sweep-unknown-field", lambda c: c.sweep(repeats=3), ConfigError,
     r"unknown field 'repeats'; valid fields: name, description, scenario, controllers"),
    ("sweep-grid-not-list", lambda c: c.sweep(grid={"disturbance.vibration.amplitude_mps2":
     0.5}), ConfigError, r"\[grid\] 'disturbance\.vibration\.amplitude_mps2': must be a "
     r"non-empty list"),
    ("sweep-grid-bad-value", lambda c: c.sweep(grid={"disturbance.vibration.amplitude_mps2":
     [0.5, -1.0]}), ConfigError, r"amplitude_mps2 = -1\.0\): .*greater than or equal to 0"),
    ("sweep-grid-unknown-key", lambda c: c.sweep(grid={"task.dwell": [0.1]}), ConfigError,
     r"unknown key 'dwell'; valid keys of \[task\]: kind"),
    ("sweep-negative-seed", lambda c: c.sweep(seeds=[0, -1]), ConfigError,
     r"seeds must be a count N >= 1 \(meaning 0 \.\. N-1\) or a non-empty list of ints >= 0"),
    ("sweep-controller-not-text", lambda c: c.sweep(controllers=[["pid"]]), ConfigError,
     r"controllers: unknown controller \['pid'\]; valid: pid, computed_torque"),
    ("sweep-plugin-not-module", lambda c: c.sweep(plugins=["no such"]), ConfigError,
     r"plugins: 'no such' is not a module name"),
    ("sweep-unknown-backend", lambda c: Backend("ray"), ConfigError,
     r"unknown backend 'ray'; valid: local, dask"),
    ("sweep-workers-zero", lambda c: Backend("local", workers=0), ConfigError,
     r"workers must be an int >= 1 \(or None: one per CPU\), got 0"),
    ("sweep-workers-text", lambda c: Backend("local", workers="two"), ConfigError,
     r"workers must be an int >= 1 \(or None: one per CPU\), got 'two'"),
    ("sweep-bad-address", lambda c: Backend("dask", address="localhost"), ConfigError,
     r"address must be a Dask scheduler address tcp://HOST:PORT, got 'localhost'"),
    ("sweep-not-a-sweep", lambda c: run_sweep({"name": "x"}, c.tmp / "out"), ConfigError,
     r"sweep must be a Sweep \(Sweep\.from_toml\(path\)\)"),
]  # fmt: skip


@pytest.mark.parametrize(("call", "error", "pattern"), [r[1:] for r in API_ROWS],
                         ids=[r[0] for r in API_ROWS])  # fmt: skip
def test_bad_api_input(robot, tmp_path, call, error, pattern):
    assert issubclass(error, DualArmError)
    with pytest.raises(DualArmError) as caught:
        call(Ctx(robot, tmp_path))
    assert type(caught.value) is error, repr(caught.value)
    assert re.search(pattern, str(caught.value), re.S), str(caught.value)


SWEEP_TOML = """name = "t"
scenario = "paper-vibration"
controllers = ["pid"]
[base]
"task.dwell_s" = [0.1, 0.1]
"""

# (id, argv (``{tmp}`` is the temp folder), pattern the output must match)
CLI_ROWS = [
    ("cli-set-no-equals", ["simulate", "paper-nominal", "--set", "novalue"],
     r"error: override 'novalue' must be KEY=VALUE"),
    ("cli-set-unknown-key", ["simulate", "paper-nominal", "--set", "task.nope=1"],
     r"unknown key 'nope'; valid keys of \[task\]: kind"),
    ("cli-set-bad-value", ["simulate", "paper-nominal", "--set", "task.box_mass_kg=-1"],
     r"task\.box_mass_kg: Input should be greater than 0"),
    ("cli-set-gain-text", ["simulate", "paper-nominal", "--set", "controllers.pid.kp=big"],
     r"pid parameter kp must be a finite number"),
    ("cli-simulate-unknown-controller", ["simulate", "paper-nominal", "--controller", "lqr"],
     r"unknown controller 'lqr'; valid: pid"),
    ("cli-simulate-unknown-scenario", ["simulate", "paper-nope"],
     r"unknown scenario 'paper-nope'; shipped scenarios:"),
    ("cli-plan-short-target", ["plan", "--to", "1,2,3"], r"--to needs 15 joint values, got 3"),
    ("cli-plan-text-target", ["plan", "--to", "up"],
     r"--to must be a named pose \(.*\) or 15 comma-separated joint values"),
    ("cli-plan-unknown-mode", ["plan", "--to", "ready", "--mode", "fast"],
     r"mode must be one of 'min_accel', 'fixed_accel'; got 'fast'"),
    ("cli-plan-accel-scale", ["plan", "--to", "ready", "--accel-scale", "2"],
     r"accel_scale must be in \(0, 1\], got 2\.0"),
    ("cli-models-unknown-robot", ["models", "nope"], r"unknown robot 'nope'; valid built-in"),
    ("cli-sweep-missing-file", ["sweep", "{tmp}/absent.toml", "--out", "{tmp}/out"],
     r"sweep file not found"),
    ("cli-sweep-unknown-backend", ["sweep", "{tmp}/s.toml", "--out", "{tmp}/out", "--backend",
     "ray"], r"unknown backend 'ray'; valid: local, dask"),
    ("cli-sweep-workers-zero", ["sweep", "{tmp}/s.toml", "--out", "{tmp}/out", "--workers",
     "0"], r"workers must be an int >= 1"),
]  # fmt: skip


@pytest.mark.parametrize(("argv", "pattern"), [r[1:] for r in CLI_ROWS],
                         ids=[r[0] for r in CLI_ROWS])  # fmt: skip
def test_bad_cli_input(tmp_path, argv, pattern):
    (tmp_path / "s.toml").write_text(SWEEP_TOML)
    args = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    result = runner.invoke(app, args, env={"COLUMNS": "400"})
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and not isinstance(result.exception, Exception)
    assert re.search(pattern, result.output, re.S), result.output
    assert not (tmp_path / "out").exists()


def test_the_table_is_large_and_distinct():
    ids = [r[0] for r in API_ROWS] + [r[0] for r in CLI_ROWS]
    assert len(ids) == len(set(ids)) and len(ids) >= 60
    groups = {i.split("-")[0] for i in ids}
    assert {"robot", "limits", "plan", "ctrl", "scn", "ovr", "sim", "sweep", "cli"} <= groups
