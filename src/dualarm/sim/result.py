"""SimResult: the recorded time series of one simulation run, and its Parquet file.

One row per recorded control step. The arrays are read-only copies; the dict fields
(``scenario``, ``metrics``, ``info``) are plain JSON data (normalised on construction, so a
Parquet round trip gives back equal dicts).

File layout written by :meth:`SimResult.to_parquet` (one Parquet file):

- columns, one per scalar series, float64 unless noted, in this order:
  ``t``; for each of ``q``, ``v``, ``a``, ``tau``, ``tau_saturated`` (bool),
  ``accel_limited`` (bool), ``q_ref``,
  ``v_ref``, ``a_ref``, ``q_meas``, ``v_meas`` the columns ``<field>__<joint name>`` in joint
  order; for each task channel ``<channel>__<column>`` (e.g. ``box_pose__x``, as the task
  names its columns); ``compute_time_s``.
- schema key-value metadata, each value a UTF-8 JSON document:
  ``dualarm.format`` (``{"name": "dualarm.SimResult", "version": 2}``),
  ``dualarm.robot`` (``joint_names``, ``groups``, ``pairs``, ``mirror``, ``a_max``, ``v_max``,
  ``tau_max``), ``dualarm.run`` (``controller``, ``seed``, ``control_dt_s``),
  ``dualarm.channels`` (channel name -> its column names, in order), ``dualarm.scenario``,
  ``dualarm.metrics``, ``dualarm.info``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from dualarm._io import atomic_write
from dualarm.errors import ConfigError

__all__ = [
    "POSE_COLUMNS",
    "FORMAT_VERSION",
    "POSITION_COLUMNS",
    "ResultFiles",
    "SimResult",
    "WRENCH_COLUMNS",
]

FORMAT_VERSION = 2
"""Version of the Parquet layout written by :meth:`SimResult.to_parquet`."""

POSE_COLUMNS = ("x", "y", "z", "qw", "qx", "qy", "qz")
"""Column suffixes of a pose: position [m] then unit quaternion (w, x, y, z)."""

POSITION_COLUMNS = ("x", "y", "z")
"""Column suffixes of a position [m]."""

WRENCH_COLUMNS = ("fx", "fy", "fz", "mx", "my", "mz")
"""Column suffixes of a wrench: force [N] then moment [N m]."""

# Per-joint series, (T, nv), in file column order.
_JOINT_SERIES = (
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
_BOOL_SERIES = ("tau_saturated", "accel_limited")
_SEP = "__"
_META_PREFIX = "dualarm."
_FORMAT_NAME = "dualarm.SimResult"
TIMESERIES_FILE = "timeseries.parquet"
METRICS_FILE = "metrics.json"


class ResultFiles(NamedTuple):
    """Paths written by :meth:`SimResult.write`.

    Attributes:
        timeseries: the Parquet file with every series and the run's facts.
        metrics: the metrics JSON file.
    """

    timeseries: Path
    metrics: Path


@dataclass(frozen=True, eq=False)
class SimResult:
    """The time series of one simulation, plus the robot facts and run identity metrics need.

    ``T`` is the number of recorded control steps, ``nv = len(joint_names)``. Per-joint arrays
    are in controller joint order.

    Attributes:
        t: the end of each recorded control period [s], shape (T,): row k is the state after
            period k (``t = (k + 1) control_dt_s``) and the reference at that same time.
        q: true joint position at ``t`` (the plant's) [rad or m], shape (T, nv).
        v: true joint velocity at ``t`` [rad/s or m/s], shape (T, nv).
        a: the plant's executed joint acceleration over the period ending at ``t``: per joint,
            the physics substep of largest magnitude, with its sign (``Plant.a``)
            [rad/s^2 or m/s^2], shape (T, nv).
        tau: joint torque commanded for (and held over) the period [N m or N], shape (T, nv).
        tau_saturated: True where the command was clipped at +-tau_max, bool, shape (T, nv).
        accel_limited: True where the controller's acceleration governor held the joint back
            (``Controller.info.accel_limited``; all False without a governor), bool, (T, nv).
        q_ref: reference position at ``t`` [rad or m], shape (T, nv).
        v_ref: reference velocity [rad/s or m/s], shape (T, nv).
        a_ref: reference acceleration [rad/s^2 or m/s^2], shape (T, nv).
        q_meas: the joint position the controller saw at the start of the period (the
            sensor's reading: noise and delay included) [rad or m], shape (T, nv).
        v_meas: the joint velocity the controller saw [rad/s or m/s], shape (T, nv).
        channels: the task's recorded channels, name -> array of shape (T, k) (for the
            handling task: ``box_pose``, ``tool_pos_left``, ``tool_pos_right``,
            ``wrench_left``, ``wrench_right``).
        channel_columns: channel name -> its k column names (``("x", "y", "z", ...)``).
        compute_time_s: wall time of each controller call [s], shape (T,).
        joint_names: the nv joint names, unique.
        groups: group name -> joint index tuple; has "left" and "right" (and usually "torso",
            maybe "carrier").
        pairs: ((left_i, right_i), ...) corresponding joints.
        mirror: per pair, +1 or -1 (q_left = mirror * q_right is the mirror pose),
            shape (n_pairs,).
        a_max: acceleration limit [rad/s^2 or m/s^2], shape (nv,), > 0.
        v_max: velocity limit [rad/s or m/s], shape (nv,), > 0.
        tau_max: torque limit [N m or N], shape (nv,), > 0.
        controller: the controller's registry name.
        seed: the run's random seed.
        control_dt_s: control period [s], > 0.
        scenario: the resolved scenario, JSON data.
        metrics: metric name -> value (filled by the caller, e.g. with
            :func:`dualarm.metrics.compute_all` and :meth:`with_metrics`).
        info: free-form JSON data (termination reason, safety stop, ...).

    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    tau: NDArray[np.float64]
    tau_saturated: NDArray[np.bool_]
    accel_limited: NDArray[np.bool_]
    q_ref: NDArray[np.float64]
    v_ref: NDArray[np.float64]
    a_ref: NDArray[np.float64]
    q_meas: NDArray[np.float64]
    v_meas: NDArray[np.float64]
    channels: dict[str, NDArray[np.float64]]
    channel_columns: dict[str, tuple[str, ...]]
    compute_time_s: NDArray[np.float64]
    joint_names: tuple[str, ...]
    groups: dict[str, tuple[int, ...]]
    pairs: tuple[tuple[int, int], ...]
    mirror: NDArray[np.float64]
    a_max: NDArray[np.float64]
    v_max: NDArray[np.float64]
    tau_max: NDArray[np.float64]
    controller: str
    seed: int
    control_dt_s: float
    scenario: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = self._check_joint_names(self.joint_names)
        nv = len(names)
        t = _as_array(self.t, "t", float)
        if t.ndim != 1:
            raise ConfigError(f"t must have shape (T,), got shape {t.shape}")
        n_steps = t.shape[0]
        arrays: dict[str, np.ndarray] = {"t": t}
        for key in _JOINT_SERIES:
            dtype = bool if key in _BOOL_SERIES else float
            arrays[key] = _as_array(getattr(self, key), key, dtype, (n_steps, nv), "(T, nv)")
        self._check_channels(n_steps)
        arrays["compute_time_s"] = _as_array(
            self.compute_time_s, "compute_time_s", float, (n_steps,), "(T,)"
        )
        for key in ("a_max", "v_max", "tau_max"):
            arr = _as_array(getattr(self, key), key, float, (nv,), "(nv,)")
            bad = np.flatnonzero(~(arr > 0.0))
            if bad.size:
                i = int(bad[0])
                raise ConfigError(
                    f"{key} must be > 0 for every joint; joint {names[i]!r} has {key}={arr[i]!r}"
                )
            arrays[key] = arr
        groups = self._check_groups(self.groups, nv)
        pairs = self._check_pairs(self.pairs, nv)
        mirror = _as_array(self.mirror, "mirror", float, (len(pairs),), "(n_pairs,)")
        if not np.all(np.abs(mirror) == 1.0):
            raise ConfigError(f"mirror entries must be +1 or -1, got {mirror.tolist()}")
        arrays["mirror"] = mirror
        for key, arr in arrays.items():
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "groups", groups)
        object.__setattr__(self, "pairs", pairs)
        if not isinstance(self.controller, str) or not self.controller:
            raise ConfigError(f"controller must be a non-empty str, got {self.controller!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise ConfigError(f"seed must be an int, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        try:
            dt = float(self.control_dt_s)
        except (TypeError, ValueError):
            dt = math.nan
        if not (math.isfinite(dt) and dt > 0.0):
            raise ConfigError(
                f"control_dt_s must be a finite number > 0 [s], got {self.control_dt_s!r}"
            )
        object.__setattr__(self, "control_dt_s", dt)
        for key in ("scenario", "info"):
            object.__setattr__(self, key, _json_dict(getattr(self, key), key))
        object.__setattr__(self, "metrics", _metrics_dict(self.metrics))

    # ------------------------------------------------------------------ validation helpers

    def _check_channels(self, n_steps: int) -> None:
        if not isinstance(self.channels, Mapping) or not isinstance(self.channel_columns, Mapping):
            raise ConfigError("channels and channel_columns must be dicts keyed by channel name")
        if set(self.channels) != set(self.channel_columns):
            raise ConfigError(
                f"channels {sorted(self.channels)} and channel_columns "
                f"{sorted(self.channel_columns)} must name the same channels"
            )
        channels: dict[str, np.ndarray] = {}
        columns: dict[str, tuple[str, ...]] = {}
        for name, value in self.channels.items():
            if not isinstance(name, str) or not name or _SEP in name:
                raise ConfigError(f"channel names must be non-empty str without {_SEP!r}: {name!r}")
            cols = tuple(str(c) for c in self.channel_columns[name])
            if not cols or len(set(cols)) != len(cols):
                raise ConfigError(f"channel {name!r} needs unique column names, got {cols}")
            arr = _as_array(
                value, f"channels[{name!r}]", float, (n_steps, len(cols)), f"(T, {len(cols)})"
            )
            arr.setflags(write=False)
            channels[name], columns[name] = arr, cols
        object.__setattr__(self, "channels", channels)
        object.__setattr__(self, "channel_columns", columns)

    @staticmethod
    def _check_joint_names(value: Any) -> tuple[str, ...]:
        if isinstance(value, str) or not isinstance(value, Sequence):
            raise ConfigError(f"joint_names must be a sequence of str, got {value!r}")
        names = tuple(value)
        if not names:
            raise ConfigError("joint_names must name at least one joint, got none")
        for name in names:
            if not isinstance(name, str) or not name:
                raise ConfigError(f"joint_names entries must be non-empty str, got {name!r}")
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ConfigError(f"joint_names must be unique; repeated: {', '.join(dup)}")
        return names

    @staticmethod
    def _check_index(value: Any, what: str, nv: int) -> int:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ConfigError(f"{what} must be a joint index (int), got {value!r}")
        if not 0 <= int(value) < nv:
            raise ConfigError(f"{what} must be a joint index in [0, {nv - 1}], got {value}")
        return int(value)

    @classmethod
    def _check_groups(cls, value: Any, nv: int) -> dict[str, tuple[int, ...]]:
        if not isinstance(value, Mapping):
            raise ConfigError(f"groups must be a mapping name -> joint indices, got {value!r}")
        groups: dict[str, tuple[int, ...]] = {}
        for name, indices in value.items():
            if not isinstance(name, str):
                raise ConfigError(f"groups keys must be str, got {name!r}")
            if isinstance(indices, (str, bytes)) or not isinstance(indices, Iterable):
                raise ConfigError(f"groups[{name!r}] must be joint indices, got {indices!r}")
            groups[name] = tuple(
                cls._check_index(i, f"groups[{name!r}] entry", nv) for i in indices
            )
        missing = [k for k in ("left", "right") if k not in groups]
        if missing:
            raise ConfigError(
                f"groups must have the keys 'left' and 'right'; missing {', '.join(missing)} "
                f"(given: {', '.join(groups) or 'none'})"
            )
        return groups

    @classmethod
    def _check_pairs(cls, value: Any, nv: int) -> tuple[tuple[int, int], ...]:
        if not isinstance(value, Iterable):
            raise ConfigError(f"pairs must be a sequence of (left_i, right_i), got {value!r}")
        pairs = []
        for pair in value:
            items = tuple(pair) if isinstance(pair, Iterable) else ()
            if len(items) != 2:
                raise ConfigError(f"pairs entries must be (left_i, right_i), got {pair!r}")
            pairs.append(
                (
                    cls._check_index(items[0], "pairs left index", nv),
                    cls._check_index(items[1], "pairs right index", nv),
                )
            )
        return tuple(pairs)

    # ------------------------------------------------------------------ properties

    @property
    def n_steps(self) -> int:
        """Number of recorded control steps T."""
        return int(self.t.shape[0])

    @property
    def nv(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def arm_joints(self) -> tuple[int, ...]:
        """Indices of the left then right arm joints."""
        return tuple(self.groups["left"]) + tuple(self.groups["right"])

    @property
    def duration_s(self) -> float:
        """Time span covered by the record, ``t[-1] - t[0]`` [s] (0 for fewer than 2 steps)."""
        if self.n_steps < 2:
            return 0.0
        return float(self.t[-1] - self.t[0])

    def with_metrics(self, metrics: Mapping[str, float]) -> SimResult:
        """A copy of this result with ``metrics`` merged over the existing metrics."""
        return replace(self, metrics={**self.metrics, **dict(metrics)})

    # ------------------------------------------------------------------ files

    def to_parquet(self, path: str | os.PathLike[str]) -> Path:
        """Write every per-step series and the run's facts to one Parquet file, atomically.

        The data go to a temporary file in the target's folder, which then replaces ``path``
        (``os.replace``), so readers never see a partial file. The layout is in the module
        docstring. Returns the path written.
        """
        columns: dict[str, np.ndarray] = {"t": self.t}
        for key in _JOINT_SERIES:
            arr = getattr(self, key)
            for j, name in enumerate(self.joint_names):
                columns[f"{key}{_SEP}{name}"] = arr[:, j]
        for key, suffixes in self.channel_columns.items():
            arr = self.channels[key]
            for j, suffix in enumerate(suffixes):
                columns[f"{key}{_SEP}{suffix}"] = arr[:, j]
        columns["compute_time_s"] = self.compute_time_s
        table = pa.table({k: pa.array(np.ascontiguousarray(v)) for k, v in columns.items()})
        table = table.replace_schema_metadata(
            {k.encode(): _dumps(v).encode() for k, v in self._metadata().items()}
        )
        target = Path(path)
        atomic_write(target, lambda fh: pq.write_table(table, fh))
        return target

    def _metadata(self) -> dict[str, Any]:
        return {
            _META_PREFIX + "format": {"name": _FORMAT_NAME, "version": FORMAT_VERSION},
            _META_PREFIX + "robot": {
                "joint_names": list(self.joint_names),
                "groups": {k: list(v) for k, v in self.groups.items()},
                "pairs": [list(p) for p in self.pairs],
                "mirror": self.mirror.tolist(),
                "a_max": self.a_max.tolist(),
                "v_max": self.v_max.tolist(),
                "tau_max": self.tau_max.tolist(),
            },
            _META_PREFIX + "run": {
                "controller": self.controller,
                "seed": self.seed,
                "control_dt_s": self.control_dt_s,
            },
            _META_PREFIX + "channels": {k: list(v) for k, v in self.channel_columns.items()},
            _META_PREFIX + "scenario": self.scenario,
            _META_PREFIX + "metrics": self.metrics,
            _META_PREFIX + "info": self.info,
        }

    @classmethod
    def from_parquet(cls, path: str | os.PathLike[str]) -> SimResult:
        """Read a file written by :meth:`to_parquet`; gives back an identical SimResult."""
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"no SimResult file at {str(path)!r}")
        try:
            table = pq.read_table(path)
        except Exception as exc:  # pyarrow raises several unrelated types for bad files
            raise ConfigError(f"{str(path)!r} is not a readable Parquet file: {exc}") from exc
        raw = table.schema.metadata or {}
        meta: dict[str, Any] = {}
        for key in ("format", "robot", "run", "channels", "scenario", "metrics", "info"):
            blob = raw.get((_META_PREFIX + key).encode())
            if blob is None:
                raise ConfigError(
                    f"{str(path)!r} is not a dualarm SimResult file: metadata key "
                    f"{_META_PREFIX + key!r} is missing"
                )
            meta[key] = json.loads(blob.decode())
        fmt = meta["format"]
        if fmt.get("name") != _FORMAT_NAME or fmt.get("version") != FORMAT_VERSION:
            raise ConfigError(
                f"{str(path)!r}: unsupported format {fmt!r}; this dualarm reads "
                f"{_FORMAT_NAME} version {FORMAT_VERSION}"
            )
        robot, run = meta["robot"], meta["run"]
        names = tuple(robot["joint_names"])
        available = set(table.column_names)

        def column(name: str) -> np.ndarray:
            if name not in available:
                raise ConfigError(f"{str(path)!r}: column {name!r} is missing")
            return table.column(name).to_numpy()

        def stack(key: str, suffixes: Sequence[str]) -> np.ndarray:
            cols = [column(f"{key}{_SEP}{s}") for s in suffixes]
            return np.stack(cols, axis=1) if cols else np.empty((table.num_rows, 0))

        series: dict[str, Any] = {"t": column("t"), "compute_time_s": column("compute_time_s")}
        for key in _JOINT_SERIES:
            series[key] = stack(key, names)
        channel_columns = {k: tuple(v) for k, v in meta["channels"].items()}
        return cls(
            **series,
            channels={k: stack(k, cols) for k, cols in channel_columns.items()},
            channel_columns=channel_columns,
            joint_names=names,
            groups={k: tuple(v) for k, v in robot["groups"].items()},
            pairs=tuple(tuple(p) for p in robot["pairs"]),
            mirror=np.asarray(robot["mirror"], dtype=float),
            a_max=np.asarray(robot["a_max"], dtype=float),
            v_max=np.asarray(robot["v_max"], dtype=float),
            tau_max=np.asarray(robot["tau_max"], dtype=float),
            controller=run["controller"],
            seed=run["seed"],
            control_dt_s=run["control_dt_s"],
            scenario=meta["scenario"],
            metrics=meta["metrics"],
            info=meta["info"],
        )

    def write(self, out_dir: str | os.PathLike[str]) -> ResultFiles:
        """Write ``timeseries.parquet`` then ``metrics.json`` into ``out_dir`` (created).

        Both files are written atomically and in that order, so a present ``metrics.json``
        means the run's files are complete. ``metrics.json`` holds the ``metrics`` dict as
        pretty, strict JSON: non-finite values are written as ``null``.
        """
        folder = Path(out_dir)
        folder.mkdir(parents=True, exist_ok=True)
        timeseries = self.to_parquet(folder / TIMESERIES_FILE)
        metrics_path = folder / METRICS_FILE
        strict = {k: (v if math.isfinite(v) else None) for k, v in self.metrics.items()}
        text = json.dumps(strict, indent=2, allow_nan=False) + "\n"
        atomic_write(metrics_path, lambda fh: fh.write(text.encode()))
        return ResultFiles(timeseries=timeseries, metrics=metrics_path)

    @classmethod
    def read(cls, out_dir: str | os.PathLike[str]) -> SimResult:
        """Read the result a :meth:`write` put in ``out_dir`` (its ``timeseries.parquet``)."""
        return cls.from_parquet(Path(out_dir) / TIMESERIES_FILE)

    def __repr__(self) -> str:
        return (
            f"SimResult(controller={self.controller!r}, seed={self.seed}, "
            f"steps={self.n_steps}, nv={self.nv}, duration_s={self.duration_s:g})"
        )


def _as_array(
    value: Any,
    name: str,
    dtype: type,
    shape: tuple[int, ...] | None = None,
    shape_text: str = "",
) -> np.ndarray:
    """A fresh array copy of ``value``, or ConfigError naming ``name`` and the shapes."""
    try:
        raw = np.asarray(value)
        if dtype is bool and raw.dtype != np.bool_:
            numbers = np.asarray(raw, dtype=float)
            if not np.all((numbers == 0.0) | (numbers == 1.0)):
                raise ValueError("entries must be True/False (or 0/1)")
        arr: np.ndarray = np.array(raw, dtype=dtype)
    except (TypeError, ValueError) as exc:
        kind = "bool" if dtype is bool else "number"
        raise ConfigError(f"{name} must be an array of {kind}s: {exc}") from exc
    if shape is not None and arr.shape != shape:
        raise ConfigError(f"{name} must have shape {shape_text} = {shape}, got shape {arr.shape}")
    return arr


def _to_json_data(value: Any) -> Any:
    """``json.dumps`` fallback: numpy scalars and arrays, paths and tuples-as-lists."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise TypeError(f"{type(value).__name__} is not JSON data")


def _dumps(value: Any) -> str:
    return json.dumps(value, default=_to_json_data, sort_keys=False)


def _json_dict(value: Any, name: str) -> dict[str, Any]:
    """A deep JSON-normalised copy of a dict (tuples become lists, numpy becomes Python)."""
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name} must be a dict of JSON data, got {type(value).__name__}")
    try:
        text = _dumps(dict(value))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must hold JSON data only (str keys): {exc}") from exc
    out = json.loads(text)
    if set(out) != set(value):  # non-str keys were converted by json
        raise ConfigError(f"{name} keys must be str, got {sorted(map(repr, value))}")
    return out


def _metrics_dict(value: Any) -> dict[str, float]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"metrics must be a dict name -> float, got {type(value).__name__}")
    out: dict[str, float] = {}
    for key, number in value.items():
        if not isinstance(key, str):
            raise ConfigError(f"metrics keys must be str, got {key!r}")
        try:
            out[key] = float(number)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"metrics[{key!r}] must be a number, got {number!r}") from exc
    return out
