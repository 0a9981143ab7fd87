import json
import re

import pandas as pd
import pytest
from typer.testing import CliRunner

from dualarm._format import num
from dualarm.cli import app

runner = CliRunner()


def test_plan_prints_phases_and_plots(tmp_path):
    png = tmp_path / "plan.png"
    result = runner.invoke(
        app, ["plan", "--to", "ready", "--plot", str(png)], env={"COLUMNS": "200"}
    )
    assert result.exit_code == 0, result.output
    assert "tm = " in result.output and "arm_left_joint_2_l" in result.output
    # the limiting joint uses 0.8 of its acceleration limit
    assert "0.800" in result.output
    assert png.stat().st_size > 10_000


def test_plan_bad_target():
    result = runner.invoke(app, ["plan", "--to", "1,2,3"])
    assert result.exit_code == 2
    assert "--to needs 15 joint values, got 3" in result.output


def test_simulate_writes_results(tmp_path):
    out = tmp_path / "run"
    timing = ["--set", "task.segment_duration_s=[2.0, 3.0, 2.0]", "--set", "task.dwell_s=0.2"]
    argv = ["simulate", "paper-nominal", "--controller", "pid", "--seed", "3", *timing]
    result = runner.invoke(app, [*argv, "--out", str(out)], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    assert "tracking_error_mean_rad" in result.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["accel_limit_violations"] >= 0
    # the counts print as integers ("70", not "70.0"), every other metric to 3 digits
    rows = dict(re.findall(r"^ (\w+)\s+(\S+) *$", result.output, flags=re.MULTILINE))
    for name in ("accel_limit_violations", "accel_limit_violations_left"):
        assert rows[name] == str(int(metrics[name])), (name, rows[name])
    assert rows["accel_peak_ratio"] == num(metrics["accel_peak_ratio"])
    scenario = json.loads((out / "scenario.json").read_text())
    assert scenario["task"]["segment_duration_s"] == [2.0, 3.0, 2.0]
    frame = pd.read_parquet(out / "timeseries.parquet")
    # 2 + 3 + 2 s of motion and two 0.2 s dwells, recorded over (0, 7.4 s]
    assert frame["t"].iloc[-1] == pytest.approx(7.4) and frame["t"].iloc[0] == pytest.approx(1e-3)
    assert "q__arm_left_joint_2_l" in frame.columns


def test_simulate_bad_override():
    result = runner.invoke(app, ["simulate", "paper-nominal", "--set", "task.box_mass_kg=-1"])
    assert result.exit_code == 2
    assert "task.box_mass_kg" in result.output
