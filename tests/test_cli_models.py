import json

from typer.testing import CliRunner

from dualarm.cli import app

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
