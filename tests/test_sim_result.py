import dataclasses
import json
import math
import pickle

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from dualarm.errors import ConfigError
from dualarm.sim import SimResult
from dualarm.sim.result import POSE_COLUMNS, POSITION_COLUMNS, WRENCH_COLUMNS

NAMES = ("l1", "l2", "r1", "r2", "t1")


def make_result(n_steps=50, rng=None, **overrides):
    """A synthetic result: nv=5 (2 left, 2 right, 1 torso), random series."""
    rng = np.random.default_rng(0) if rng is None else rng
    nv = len(overrides.get("joint_names", NAMES))
    quat = rng.normal(size=(n_steps, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    kwargs = dict(
        t=np.arange(n_steps) * 0.001,
        q=rng.normal(size=(n_steps, nv)),
        v=rng.normal(size=(n_steps, nv)),
        a=rng.normal(size=(n_steps, nv)),
        tau=rng.normal(size=(n_steps, nv)),
        tau_saturated=rng.random((n_steps, nv)) < 0.2,
        accel_limited=rng.random((n_steps, nv)) < 0.1,
        q_ref=rng.normal(size=(n_steps, nv)),
        v_ref=rng.normal(size=(n_steps, nv)),
        a_ref=rng.normal(size=(n_steps, nv)),
        q_meas=rng.normal(size=(n_steps, nv)),
        v_meas=rng.normal(size=(n_steps, nv)),
        channels={
            "box_pose": np.hstack([rng.normal(size=(n_steps, 3)), quat]),
            "tool_pos_left": rng.normal(size=(n_steps, 3)),
            "tool_pos_right": rng.normal(size=(n_steps, 3)),
            "wrench_left": rng.normal(size=(n_steps, 6)),
            "wrench_right": rng.normal(size=(n_steps, 6)),
        },
        channel_columns={
            "box_pose": POSE_COLUMNS,
            "tool_pos_left": POSITION_COLUMNS,
            "tool_pos_right": POSITION_COLUMNS,
            "wrench_left": WRENCH_COLUMNS,
            "wrench_right": WRENCH_COLUMNS,
        },
        compute_time_s=rng.uniform(1e-5, 1e-4, size=n_steps),
        joint_names=NAMES,
        groups={"left": (0, 1), "right": (2, 3), "torso": (4,)},
        pairs=((0, 2), (1, 3)),
        mirror=np.array([1.0, -1.0]),
        a_max=np.array([3.0, 4.0, 3.0, 4.0, 1.5]),
        v_max=np.array([2.0, 2.0, 2.0, 2.0, 1.0]),
        tau_max=np.array([300.0, 150.0, 300.0, 150.0, 600.0]),
        controller="composite",
        seed=7,
        control_dt_s=0.001,
        scenario={"name": "paper-nominal", "box": {"mass_kg": 12.0, "com_offset_m": [0.08, 0, 0]}},
        metrics={"tracking_error_max_rad": 0.08},
        info={"termination": "completed", "safety_stop": None},
    )
    kwargs.update(overrides)
    return SimResult(**kwargs)


def assert_identical(a, b):
    for f in dataclasses.fields(SimResult):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "channels":
            assert list(x) == list(y)
            for key in x:
                np.testing.assert_array_equal(x[key], y[key], err_msg=key, strict=True)
        elif isinstance(x, np.ndarray):
            assert isinstance(y, np.ndarray), f.name
            assert x.dtype == y.dtype, f.name
            assert x.shape == y.shape, f.name
            np.testing.assert_array_equal(x, y, err_msg=f.name, strict=True)
        else:
            assert type(x) is type(y), f.name
            assert x == y, f.name


def test_properties():
    res = make_result(n_steps=11)
    assert res.nv == 5
    assert res.n_steps == 11
    assert res.arm_joints == (0, 1, 2, 3)
    assert res.duration_s == pytest.approx(0.010)
    assert make_result(n_steps=1).duration_s == 0.0
    assert "composite" in repr(res)


def test_arrays_are_read_only_copies():
    q = np.zeros((5, 5))
    res = make_result(n_steps=5, q=q)
    q[0, 0] = 1.0
    assert res.q[0, 0] == 0.0
    with pytest.raises(ValueError):
        res.q[0, 0] = 2.0
    assert res.tau_saturated.dtype == np.bool_
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.seed = 3


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("t", np.zeros((50, 1)), "(T,)"),
        ("q", np.zeros((50, 4)), "(T, nv) = (50, 5)"),
        ("v", np.zeros((49, 5)), "(T, nv) = (50, 5)"),
        ("a", np.zeros(50), "(T, nv)"),
        ("tau", np.zeros((50, 6)), "(T, nv)"),
        ("tau_saturated", np.zeros((50, 4), dtype=bool), "(T, nv)"),
        ("q_ref", np.zeros((50, 4)), "(T, nv)"),
        ("v_ref", np.zeros((50, 4)), "(T, nv)"),
        ("a_ref", np.zeros((50, 4)), "(T, nv)"),
        ("q_meas", np.zeros((50, 4)), "(T, nv)"),
        ("v_meas", np.zeros((49, 5)), "(T, nv)"),
        ("compute_time_s", np.zeros(49), "(T,) = (50,)"),
        ("mirror", np.ones(3), "(n_pairs,)"),
        ("a_max", np.ones(4), "(nv,) = (5,)"),
        ("v_max", np.ones(6), "(nv,)"),
        ("tau_max", np.ones((5, 1)), "(nv,)"),
    ],
)
def test_shape_validation_names_field(field, value, expected):
    with pytest.raises(ConfigError) as exc:
        make_result(**{field: value})
    msg = str(exc.value)
    assert msg.startswith(f"{field} must have shape"), msg
    assert expected in msg
    assert "got shape" in msg


def test_channel_validation_names_the_channel():
    good = make_result()
    bad_shape = {**good.channels, "box_pose": np.zeros((50, 6))}
    with pytest.raises(ConfigError, match=r"channels\['box_pose'\] must have shape \(T, 7\)"):
        make_result(channels=bad_shape)
    with pytest.raises(ConfigError, match="must name the same channels"):
        make_result(channel_columns={"box_pose": POSE_COLUMNS})
    with pytest.raises(ConfigError, match="unique column names"):
        make_result(channels={"p": np.zeros((50, 2))}, channel_columns={"p": ("x", "x")})
    none = make_result(channels={}, channel_columns={})
    assert none.channels == {}


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        ({"a_max": np.array([3.0, 0.0, 3.0, 4.0, 1.5])}, "a_max must be > 0"),
        ({"tau_max": np.array([3.0, 1.0, -3.0, 4.0, 1.5])}, "joint 'r1'"),
        ({"v_max": np.array([np.nan, 1.0, 1.0, 1.0, 1.0])}, "v_max"),
        ({"mirror": np.array([1.0, 0.5])}, "mirror entries must be +1 or -1"),
        ({"groups": {"left": (0, 1), "torso": (4,)}}, "missing right"),
        ({"groups": {"left": (0, 1), "right": (2, 9)}}, "groups['right'] entry"),
        ({"pairs": ((0, 2), (1, 5))}, "pairs right index must be a joint index in [0, 4]"),
        ({"pairs": ((0, 2, 3), (1, 3))}, "pairs entries"),
        ({"pairs": (0, 2)}, "pairs entries must be (left_i, right_i), got 0"),
        ({"pairs": 3}, "pairs must be a sequence"),
        ({"groups": {"left": 0, "right": (2, 3)}}, "groups['left'] must be joint indices"),
        ({"groups": [(0, 1)]}, "groups must be a mapping"),
        ({"joint_names": ("l1", "l1", "r1", "r2", "t1")}, "repeated: l1"),
        ({"joint_names": ()}, "joint_names"),
        ({"tau_saturated": np.full((50, 5), 0.5)}, "tau_saturated"),
        ({"q": np.full((50, 5), "x")}, "q must be an array of numbers"),
        ({"control_dt_s": 0.0}, "control_dt_s must be a finite number > 0"),
        ({"control_dt_s": "fast"}, "control_dt_s"),
        ({"seed": 1.5}, "seed must be an int"),
        ({"controller": ""}, "controller"),
        ({"scenario": {"x": object()}}, "scenario must hold JSON data"),
        ({"info": {1: "a"}}, "info keys must be str"),
        ({"info": ["a"]}, "info must be a dict"),
        ({"metrics": {"m": "high"}}, "metrics['m'] must be a number"),
    ],
)
def test_bad_fields_raise_config_error(overrides, needle):
    with pytest.raises(ConfigError) as exc:
        make_result(**overrides)
    assert needle in str(exc.value)


def test_json_fields_normalised_and_copied():
    scenario = {"box": {"offset": (0.1, 0.0)}, "n": np.int64(3), "arr": np.arange(2.0)}
    metrics = {"m": np.float32(0.5), "count": 3}
    res = make_result(scenario=scenario, metrics=metrics)
    assert res.scenario == {"box": {"offset": [0.1, 0.0]}, "n": 3, "arr": [0.0, 1.0]}
    assert type(res.scenario["n"]) is int
    assert res.metrics == {"m": 0.5, "count": 3.0}
    assert all(type(v) is float for v in res.metrics.values())
    scenario["box"]["offset"] = "changed"
    assert res.scenario["box"]["offset"] == [0.1, 0.0]


def test_with_metrics_merges_and_keeps_arrays():
    res = make_result()
    new = res.with_metrics({"accel_limit_violations": 2})
    assert new.metrics == {"tracking_error_max_rad": 0.08, "accel_limit_violations": 2.0}
    assert res.metrics == {"tracking_error_max_rad": 0.08}
    np.testing.assert_array_equal(new.q, res.q)


def test_parquet_round_trip_identical(tmp_path):
    res = make_result(
        n_steps=123,
        metrics={"a": 1.0, "b": float("nan"), "c": float("inf")},
        info={"termination": "safety_stop", "reason": "accel", "t_s": 3.25, "joints": [1, 2]},
    )
    path = res.to_parquet(tmp_path / "run.parquet")
    back = SimResult.from_parquet(path)
    metrics = dict(back.metrics)
    assert math.isnan(metrics.pop("b"))
    assert metrics == {"a": 1.0, "c": math.inf}
    assert_identical(dataclasses.replace(res, metrics={}), dataclasses.replace(back, metrics={}))
    assert list(tmp_path.iterdir()) == [path]


def test_parquet_round_trip_with_carrier_and_awkward_floats(tmp_path):
    names = ("carrier_x", "carrier_y", "carrier_yaw", "torso", "L_1", "L_2", "R 1", "R/2")
    nv = len(names)
    rng = np.random.default_rng(3)
    tricky = rng.normal(size=(7, nv)) * 10.0 ** rng.integers(-300, 300, size=(7, nv))
    tricky[0, 0] = -0.0
    tricky[1, 1] = np.nan
    tricky[2, 2] = 5e-324
    res = make_result(
        n_steps=7,
        rng=rng,
        joint_names=names,
        groups={"carrier": (0, 1, 2), "torso": (3,), "left": (4, 5), "right": (6, 7)},
        pairs=((4, 6), (5, 7)),
        mirror=np.array([-1.0, 1.0]),
        a_max=rng.uniform(1, 2, nv) / 3.0,
        v_max=rng.uniform(1, 2, nv),
        tau_max=rng.uniform(1, 2, nv),
        q=tricky,
        seed=2**40,
        control_dt_s=1.0 / 3.0,
        metrics={},
        scenario={},
        info={},
    )
    back = SimResult.from_parquet(res.to_parquet(tmp_path / "x.parquet"))
    assert_identical(res, back)
    assert np.signbit(back.q[0, 0])
    assert back.groups == res.groups and list(back.groups) == list(res.groups)


def test_parquet_empty_record_round_trips(tmp_path):
    res = make_result(n_steps=0)
    back = SimResult.from_parquet(res.to_parquet(tmp_path / "e.parquet"))
    assert_identical(res, back)


def test_parquet_layout(tmp_path):
    res = make_result(n_steps=4)
    path = res.to_parquet(tmp_path / "run.parquet")
    table = pq.read_table(path)
    cols = table.column_names
    assert cols[0] == "t"
    joint_series = (
        "q",
        "v",
        "a",
        "tau",
        "tau_saturated",
        "accel_limited",
        "q_ref",
        "v_ref",
        "a_ref",
        "q_meas",
        "v_meas",
    )
    for key in joint_series:
        for name in NAMES:
            assert f"{key}__{name}" in cols
    assert [c for c in cols if c.startswith("box_pose__")] == [
        f"box_pose__{s}" for s in POSE_COLUMNS
    ]
    assert [c for c in cols if c.startswith("wrench_left__")] == [
        f"wrench_left__{s}" for s in WRENCH_COLUMNS
    ]
    assert {"tool_pos_left__x", "tool_pos_right__z", "compute_time_s"} <= set(cols)
    assert len(cols) == 1 + 11 * 5 + 7 + 3 + 3 + 6 + 6 + 1
    assert table.schema.field("tau_saturated__l1").type == pa.bool_()
    assert table.schema.field("accel_limited__r2").type == pa.bool_()
    np.testing.assert_array_equal(table.column("q__r1").to_numpy(), res.q[:, 2])
    np.testing.assert_array_equal(
        table.column("wrench_right__mz").to_numpy(), res.channels["wrench_right"][:, 5]
    )
    meta = {k.decode(): json.loads(v) for k, v in table.schema.metadata.items()}
    assert meta["dualarm.format"] == {"name": "dualarm.SimResult", "version": 2}
    assert meta["dualarm.channels"]["box_pose"] == list(POSE_COLUMNS)
    assert meta["dualarm.robot"]["joint_names"] == list(NAMES)
    assert meta["dualarm.robot"]["pairs"] == [[0, 2], [1, 3]]
    assert meta["dualarm.run"]["controller"] == "composite"
    assert meta["dualarm.run"]["seed"] == 7
    assert meta["dualarm.scenario"] == res.scenario
    assert meta["dualarm.metrics"] == res.metrics
    assert meta["dualarm.info"] == res.info
    # pandas reads it as a plain table
    frame = pq.read_table(path).to_pandas()
    assert frame.shape == (4, len(cols))


def test_write_folder(tmp_path):
    res = make_result(metrics={"x_m": 0.5, "bad": float("nan"), "n": 3})
    out = tmp_path / "trials" / "seed-7"
    files = res.write(out)
    assert files.timeseries == out / "timeseries.parquet"
    assert files.metrics == out / "metrics.json"
    timeseries, metrics = files
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "timeseries.parquet"]
    text = metrics.read_text()
    assert json.loads(text) == {"x_m": 0.5, "bad": None, "n": 3.0}
    assert "\n  " in text  # pretty
    assert "NaN" not in text
    assert_identical(
        dataclasses.replace(SimResult.read(out), metrics={}),
        dataclasses.replace(res, metrics={}),
    )
    # overwrite in place: still exactly the two files
    res2 = make_result(metrics={"x_m": 1.5})
    res2.write(out)
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "timeseries.parquet"]
    assert json.loads(metrics.read_text()) == {"x_m": 1.5}
    assert SimResult.from_parquet(timeseries).metrics == {"x_m": 1.5}


def test_failed_write_leaves_old_file_and_no_temp(tmp_path, monkeypatch):
    res = make_result()
    path = res.to_parquet(tmp_path / "run.parquet")
    before = path.read_bytes()

    def broken(table, where, **kwargs):
        where.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(pq, "write_table", broken)
    with pytest.raises(OSError, match="disk full"):
        make_result(seed=8).to_parquet(path)
    assert path.read_bytes() == before
    assert list(tmp_path.iterdir()) == [path]


def test_from_parquet_rejects_foreign_files(tmp_path):
    with pytest.raises(ConfigError, match="no SimResult file"):
        SimResult.from_parquet(tmp_path / "missing.parquet")
    foreign = tmp_path / "foreign.parquet"
    pq.write_table(pa.table({"t": [0.0, 1.0]}), foreign)
    with pytest.raises(ConfigError, match="not a dualarm SimResult file"):
        SimResult.from_parquet(foreign)
    junk = tmp_path / "junk.parquet"
    junk.write_bytes(b"not parquet at all")
    with pytest.raises(ConfigError, match="not a readable Parquet file"):
        SimResult.from_parquet(junk)


def test_pickle_round_trip():
    res = make_result()
    assert_identical(res, pickle.loads(pickle.dumps(res)))
