import json

from typer.testing import CliRunner

from dualarm.cli import app
from dualarm.errors import ModelError
from test_robot_tree import LEGS, humanoid_urdf, numbered_urdf, write

runner = CliRunner()


def test_models_table_lists_builtin_robots():
    result = runner.invoke(app, ["models"], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    assert "sda10" in result.output and "baxter" in result.output
    assert "torso_joint_b1" in result.output


def test_models_json():
    result = runner.invoke(app, ["models", "sda10", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["nv"] == 15
    assert len(data["groups"]["left"]) == 7
    assert data["limits"]["tau_max"][-1] == 31.4


def test_models_unknown_robot_is_a_clear_error():
    result = runner.invoke(app, ["models", "ur5"])
    assert result.exit_code == 2
    assert "sda10" in result.output and "baxter" in result.output


# ------------------------------------------------------------------------------ models check
def test_models_lists_the_shipped_robots_with_units():
    result = runner.invoke(app, ["models", "tiago_pro"], env={"COLUMNS": "80"})
    assert result.exit_code == 0, result.output
    lift = next(line for line in result.output.splitlines() if "torso_lift_joint" in line)
    assert " m " in lift and "0 .. 0.350" in lift
    assert max(len(line) for line in result.output.splitlines()) <= 80


def test_models_check_humanoid(tmp_path):
    path = write(tmp_path, "humanoid", humanoid_urdf())
    result = runner.invoke(app, ["models", "check", str(path)], env={"COLUMNS": "80"})
    assert result.exit_code == 0, result.output
    out = result.output
    assert "left (3): left_shoulder_joint, left_elbow_joint, left_wrist_joint" in out
    assert "torso (1): waist_joint" in out
    assert "tool frames: left left_hand, right right_hand" in out
    assert "the arms part at body 'chest'" in out
    assert "left_knee_joint" in out and "on no path from the root" in out
    assert "a_max estimated for 7 joint(s)" in out
    assert max(len(line) for line in out.splitlines()) <= 80


def test_models_check_json(tmp_path):
    path = write(tmp_path, "humanoid", humanoid_urdf())
    result = runner.invoke(app, ["models", "check", str(path), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["ok"] is True and data["error"] is None
    assert data["groups"]["torso"] == ["waist_joint"]
    assert data["tools"] == {"left": "left_hand", "right": "right_hand"}
    assert set(data["locked"]) == LEGS | {"neck_joint"}
    assert {j["sources"]["a_max"] for j in data["joints"]} == {"estimate"}
    assert {j["sources"]["tau_max"] for j in data["joints"]} == {"urdf"}
    assert {j["kind"] for j in data["joints"]} == {"revolute"}


def test_models_check_no_two_arms_exits_nonzero_naming_what_it_saw(tmp_path):
    path = write(tmp_path, "numbered", numbered_urdf())
    result = runner.invoke(app, ["models", "check", str(path)], env={"COLUMNS": "200"})
    assert result.exit_code == 1
    assert "no two arms found" in result.output and "j_arm1_1" in result.output
    data = json.loads(runner.invoke(app, ["models", "check", str(path), "--json"]).output)
    assert data["ok"] is False and "joints seen: j_torso, j_arm1_1" in data["error"]
    given = runner.invoke(
        app, ["models", "check", str(path), "--tools", "arm2_end", "arm1_end", "--json"]
    )
    assert given.exit_code == 0, given.output
    assert json.loads(given.output)["groups"]["left"] == ["j_arm2_1", "j_arm2_2", "j_arm2_3"]


def test_models_check_warns_of_missing_inertia(tmp_path):
    path = write(tmp_path, "humanoid", humanoid_urdf(hand_mass=None))
    (tmp_path / "humanoid.limits.toml").write_text(
        "[joints]\nleft_wrist_joint = { a_max = 5.0 }\nright_wrist_joint = { a_max = 5.0 }\n"
    )
    result = runner.invoke(app, ["models", "check", str(path), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert "joint 'left_wrist_joint' moves a body with no inertia" in " ".join(data["warnings"])
    wrist = next(j for j in data["joints"] if j["name"] == "left_wrist_joint")
    assert wrist["sources"]["a_max"] == "sidecar" and wrist["limits"]["a_max"] == 5.0


def test_models_check_zero_effort(tmp_path):
    text = humanoid_urdf().replace('effort="50.0"', 'effort="0"')
    path = write(tmp_path, "humanoid", text)
    result = runner.invoke(app, ["models", "check", str(path), "--json"])
    assert result.exit_code == 1
    data = json.loads(result.output)
    assert data["ok"] is False and "tau_max must be > 0" in data["error"]
    assert any("zero effort" in w for w in data["warnings"])
    assert data["groups"]["left"] == ["left_shoulder_joint", "left_elbow_joint", "left_wrist_joint"]


def test_models_check_missing_file_raises_the_library_error(tmp_path):
    result = runner.invoke(
        app, ["models", "check", str(tmp_path / "nope.urdf")], env={"COLUMNS": "300"}
    )
    assert result.exit_code == 2  # the root group turns the ModelError into a message
    assert not isinstance(result.exception, Exception)
    assert "error: robot description file not found" in result.output
    assert "nope.urdf" in result.output and "Traceback" not in result.output
    debug = runner.invoke(app, ["--debug", "models", "check", str(tmp_path / "nope.urdf")])
    assert isinstance(debug.exception, ModelError) and "not found" in str(debug.exception)


def test_models_check_arguments():
    assert runner.invoke(app, ["models", "check"]).exit_code == 2
    wide = {"COLUMNS": "200"}
    result = runner.invoke(app, ["models", "sda10", "extra.urdf"], env=wide)
    assert result.exit_code == 2 and "apply only to 'models check FILE'" in result.output
    result = runner.invoke(app, ["models", "sda10", "--tools", "a", "b"], env=wide)
    assert result.exit_code == 2 and "--tools applies only" in result.output


def test_models_check_of_the_shipped_sda10_file_reads_its_limits(tmp_path):
    from dualarm.robot.loader import DESCRIPTIONS

    shipped = DESCRIPTIONS / "sda10.urdf"
    result = runner.invoke(app, ["models", "check", str(shipped), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    a_max = [j["limits"]["a_max"] for j in report["joints"]]
    assert (min(a_max), max(a_max)) == (1.5, 8.0)  # sda10.toml's, as `models check sda10`
    assert {j["sources"]["a_max"] for j in report["joints"]} == {"sidecar"}
    assert "the shipped sda10 description: its limits from sda10.toml" in report["decisions"][0]
    assert not any("estimated" in w for w in report["warnings"])
    by_name = json.loads(runner.invoke(app, ["models", "check", "sda10", "--json"]).output)
    assert report["joints"] == by_name["joints"] and report["groups"] == by_name["groups"]
    text = runner.invoke(app, ["models", "check", str(shipped)], env={"COLUMNS": "200"}).output
    assert "the shipped sda10 description: its limits from sda10.toml" in text
    # a copy elsewhere, without a sidecar, is a user's file: estimated, with the warning
    copy = tmp_path / "sda10.urdf"
    copy.write_text(shipped.read_text())
    result = runner.invoke(app, ["models", "check", str(copy)], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    assert "a_max estimated for 15 joint(s)" in result.output
    assert "is the shipped" not in result.output
