"""ROS 2 messages and MCAP files, written with ``rosbags`` (pure Python, no ROS install).

The one place that builds ROS messages: the plan export (:mod:`dualarm.planning.export`) and
the run bag (:mod:`dualarm.sim.bag`) both use it. ``rosbags`` is the optional ``ros`` extra; it
is imported when a message or a bag is first made, and a missing extra is a
:class:`~dualarm.errors.ConfigError` with the install hint.

Times are integer nanoseconds (``*_ns``), as ROS stores them: a ``builtin_interfaces`` Time or
Duration is ``(sec, nanosec)`` with ``0 <= nanosec < 1e9``. Message definitions are those of
ROS 2 Humble (identical in Jazzy for every type used here).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from dualarm._io import output_dir, output_error
from dualarm.errors import ConfigError, OutputError

__all__ = [
    "INSTALL_HINT",
    "McapBag",
    "RosMessages",
    "ns_from_s",
    "typestore",
]

INSTALL_HINT = 'pip install "dualarm[ros]"'
"""How to install the optional ROS dependencies (rosbags, pyyaml)."""

_NS_PER_S = 1_000_000_000


def ns_from_s(t_s: ArrayLike) -> Any:
    """Time(s) [s] as integer nanoseconds, rounded to the nearest (int64 array or int)."""
    out = np.rint(np.asarray(t_s, dtype=float) * _NS_PER_S).astype(np.int64)
    return int(out) if out.ndim == 0 else out


def typestore() -> Any:
    """The rosbags typestore of ROS 2 Humble; ConfigError with the install hint if missing."""
    try:
        from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415 - the ros extra
    except ImportError as exc:
        raise ConfigError(
            f"writing ROS 2 messages needs the rosbags package: {INSTALL_HINT}"
        ) from exc
    return get_typestore(Stores.ROS2_HUMBLE)


class RosMessages:
    """Builds the ROS 2 messages dualarm writes, as rosbags message objects.

    Args:
        store: a rosbags typestore (default :func:`typestore`).
    """

    def __init__(self, store: Any | None = None) -> None:
        self.store = store if store is not None else typestore()
        types = self.store.types
        self._time = types["builtin_interfaces/msg/Time"]
        self._duration = types["builtin_interfaces/msg/Duration"]
        self._header = types["std_msgs/msg/Header"]
        self._point = types["trajectory_msgs/msg/JointTrajectoryPoint"]
        self._trajectory = types["trajectory_msgs/msg/JointTrajectory"]
        self._joint_state = types["sensor_msgs/msg/JointState"]
        self._geometry = {
            name: types[f"geometry_msgs/msg/{name}"]
            for name in (
                "Point",
                "Quaternion",
                "Pose",
                "Vector3",
                "Wrench",
                "PoseStamped",
                "WrenchStamped",
                "PointStamped",
                "Vector3Stamped",
            )
        }
        self._multi = (
            types["std_msgs/msg/Float64MultiArray"],
            types["std_msgs/msg/MultiArrayLayout"],
            types["std_msgs/msg/MultiArrayDimension"],
        )

    def serialize(self, msg: Any) -> memoryview:
        """CDR bytes of a message (as written to a ROS 2 bag)."""
        return self.store.serialize_cdr(msg, msg.__msgtype__)

    def header(self, stamp_ns: int, frame_id: str = "") -> Any:
        """``std_msgs/Header`` at ``stamp_ns`` [ns] (>= 0)."""
        sec, nanosec = divmod(int(stamp_ns), _NS_PER_S)
        return self._header(stamp=self._time(sec=sec, nanosec=nanosec), frame_id=frame_id)

    def duration(self, t_ns: int) -> Any:
        """``builtin_interfaces/Duration`` of ``t_ns`` [ns]."""
        sec, nanosec = divmod(int(t_ns), _NS_PER_S)
        return self._duration(sec=sec, nanosec=nanosec)

    def trajectory_point(
        self, t_ns: int, q: ArrayLike, v: ArrayLike, a: ArrayLike | None = None
    ) -> Any:
        """``trajectory_msgs/JointTrajectoryPoint`` at ``time_from_start`` = ``t_ns`` [ns].

        Args:
            t_ns: time from start [ns].
            q: positions [rad or m], one per joint.
            v: velocities [rad/s or m/s], one per joint.
            a: accelerations, or None for an empty field (what a cubic interpolator reads).
        """
        empty = np.zeros(0)
        return self._point(
            positions=np.ascontiguousarray(q, dtype=np.float64),
            velocities=np.ascontiguousarray(v, dtype=np.float64),
            accelerations=empty if a is None else np.ascontiguousarray(a, dtype=np.float64),
            effort=empty,
            time_from_start=self.duration(t_ns),
        )

    def joint_trajectory(self, stamp_ns: int, names: Sequence[str], points: list[Any]) -> Any:
        """``trajectory_msgs/JointTrajectory`` of ``points`` for the joints ``names``."""
        return self._trajectory(
            header=self.header(stamp_ns), joint_names=list(names), points=points
        )

    def joint_state(
        self,
        stamp_ns: int,
        names: Sequence[str],
        q: ArrayLike | None = None,
        v: ArrayLike | None = None,
        effort: ArrayLike | None = None,
    ) -> Any:
        """``sensor_msgs/JointState``; a field given as None is left empty."""

        def arr(x: ArrayLike | None) -> Any:
            return np.zeros(0) if x is None else np.ascontiguousarray(x, dtype=np.float64)

        return self._joint_state(
            header=self.header(stamp_ns),
            name=list(names),
            position=arr(q),
            velocity=arr(v),
            effort=arr(effort),
        )

    def pose_stamped(self, stamp_ns: int, frame_id: str, pose: ArrayLike) -> Any:
        """``geometry_msgs/PoseStamped`` of ``(x, y, z, qw, qx, qy, qz)`` [m, unit quaternion]."""
        x, y, z, qw, qx, qy, qz = (float(c) for c in np.asarray(pose, dtype=float))
        g = self._geometry
        body = g["Pose"](
            position=g["Point"](x=x, y=y, z=z), orientation=g["Quaternion"](x=qx, y=qy, z=qz, w=qw)
        )
        return g["PoseStamped"](header=self.header(stamp_ns, frame_id), pose=body)

    def wrench_stamped(self, stamp_ns: int, frame_id: str, wrench: ArrayLike) -> Any:
        """``geometry_msgs/WrenchStamped`` of ``(fx, fy, fz, mx, my, mz)`` [N, N m]."""
        fx, fy, fz, mx, my, mz = (float(c) for c in np.asarray(wrench, dtype=float))
        g = self._geometry
        body = g["Wrench"](
            force=g["Vector3"](x=fx, y=fy, z=fz), torque=g["Vector3"](x=mx, y=my, z=mz)
        )
        return g["WrenchStamped"](header=self.header(stamp_ns, frame_id), wrench=body)

    def point_stamped(self, stamp_ns: int, frame_id: str, xyz: ArrayLike) -> Any:
        """``geometry_msgs/PointStamped`` of ``(x, y, z)`` [m]."""
        x, y, z = (float(c) for c in np.asarray(xyz, dtype=float))
        g = self._geometry
        return g["PointStamped"](
            header=self.header(stamp_ns, frame_id), point=g["Point"](x=x, y=y, z=z)
        )

    def vector3_stamped(self, stamp_ns: int, frame_id: str, xyz: ArrayLike) -> Any:
        """``geometry_msgs/Vector3Stamped`` of ``(x, y, z)``."""
        x, y, z = (float(c) for c in np.asarray(xyz, dtype=float))
        g = self._geometry
        return g["Vector3Stamped"](
            header=self.header(stamp_ns, frame_id), vector=g["Vector3"](x=x, y=y, z=z)
        )

    def float64_array(self, labels: Sequence[str], values: ArrayLike) -> Any:
        """``std_msgs/Float64MultiArray``, one dimension labelled with the column names."""
        multi, layout, dim = self._multi
        data = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
        label = ",".join(labels)
        return multi(
            layout=layout(dim=[dim(label=label, size=data.size, stride=data.size)], data_offset=0),
            data=data,
        )


class McapBag:
    """A ROS 2 bag in one MCAP file, written atomically: a context manager.

    The rosbags writer makes a bag folder (the ``.mcap`` file and its ``metadata.yaml``) in a
    temporary folder beside ``path``; on a clean exit the MCAP file is fsynced and moved to
    ``path`` (Foxglove, PlotJuggler, Rerun and ``rosbags`` read it directly). On an error
    nothing is left behind and an existing ``path`` is untouched.

    Every write goes through the checks of :mod:`dualarm._io`: the folder is created and
    checked first (:func:`~dualarm._io.output_dir`), and a write that fails later (a full
    disk mid-bag, a read-only filesystem) drops the partial bag and raises
    :class:`~dualarm.errors.OutputError` naming ``path`` and the reason.

    Args:
        path: the ``.mcap`` file to write; its folder is created.
        messages: the message builder (its typestore gives the message definitions).

    Raises:
        ConfigError: the path does not end in ``.mcap``, or rosbags is missing.
        OutputError: the folder cannot be created or written.
    """

    def __init__(self, path: str | Path, messages: RosMessages) -> None:
        try:
            from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: PLC0415 - the ros extra
        except ImportError as exc:  # pragma: no cover - typestore() above already needs it
            raise ConfigError(f"writing an MCAP bag needs rosbags: {INSTALL_HINT}") from exc
        self.path = Path(path).expanduser()
        if self.path.suffix != ".mcap":
            raise ConfigError(f"the bag path must end in .mcap, got {str(self.path)!r}")
        self.messages = messages
        folder = output_dir(self.path.parent, f"folder of {self.path.name}")
        try:
            self._tmp = Path(tempfile.mkdtemp(dir=folder, prefix=f".{self.path.name}."))
        except OSError as exc:
            raise output_error(self.path, exc) from None
        self._writer = Writer(self._tmp / "bag", version=9, storage_plugin=StoragePlugin.MCAP)
        self._connections: dict[str, Any] = {}
        self._open = False

    def _failed(self, exc: OSError) -> OutputError:
        """Drop the partial bag; the OutputError of ``exc`` naming ``path``."""
        self.abort()
        return output_error(self.path, exc)

    def open(self) -> McapBag:
        """Open the bag for writing (the ``with`` statement calls it)."""
        try:
            self._writer.open()
        except OSError as exc:
            raise self._failed(exc) from exc
        self._open = True
        return self

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Declare ``topic`` with its message type, e.g. ``"sensor_msgs/msg/JointState"``."""
        if topic in self._connections:
            raise ConfigError(f"topic {topic!r} is already in the bag")
        try:
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self.messages.store
            )
        except OSError as exc:
            raise self._failed(exc) from exc

    def write(self, topic: str, stamp_ns: int, msg: Any) -> None:
        """Write ``msg`` on ``topic`` with log time ``stamp_ns`` [ns].

        Raises:
            ConfigError: ``topic`` was not declared with :meth:`add_topic`.
            OutputError: the write failed (the partial bag is dropped).
        """
        if topic not in self._connections:
            raise ConfigError(
                f"topic {topic!r} is not in the bag; declared: "
                f"{', '.join(self._connections) or 'none'} (add_topic first)"
            )
        data = self.messages.serialize(msg)
        try:
            self._writer.write(self._connections[topic], int(stamp_ns), data)
        except OSError as exc:
            raise self._failed(exc) from exc

    def close(self) -> Path:
        """Finish the file, fsync it and move it to ``path``; returns ``path``.

        Raises:
            OutputError: the file could not be finished (nothing is left behind).
        """
        try:
            if self._open:
                self._writer.close()
                self._open = False
            done = self._tmp / "bag" / "bag.mcap"
            with done.open("rb") as fh:
                os.fsync(fh.fileno())
            done.replace(self.path)
        except OSError as exc:
            raise self._failed(exc) from exc
        finally:
            shutil.rmtree(self._tmp, ignore_errors=True)
        return self.path

    def abort(self) -> None:
        """Drop the partial bag (``path`` is not touched); never raises an ``OSError``."""
        if self._open:
            self._open = False
            with contextlib.suppress(OSError):
                self._writer.abort()
        shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> McapBag:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
