"""Record a run as a ROS 2 bag (one MCAP file) from the loop, for Foxglove, PlotJuggler, Rerun.

:class:`BagHook` is a loop hook: it writes every recorded control step while the run goes,
stamped with simulated time (t = 0 is the start of the record), and moves the finished file
into place at the end of the run (a run that raises leaves no file). Topics, with ``/dualarm``
as the prefix (row k of the :class:`~dualarm.sim.result.SimResult` has ``t = (k + 1) dt``):

==================================  ====================================  ==================
topic                               message                               stamp of row k
==================================  ====================================  ==================
``/dualarm/joint_states``           ``sensor_msgs/JointState``: true q, v  ``t``
``/dualarm/joint_states_measured``  ``sensor_msgs/JointState``: q_meas,    ``t - dt`` (when
                                    v_meas                                the controller
                                                                          read them)
``/dualarm/torque``                 ``sensor_msgs/JointState``: effort =   ``t - dt`` (when
                                    tau                                   commanded; held
                                                                          until ``t``)
``/dualarm/reference``              ``trajectory_msgs/JointTrajectory``,   ``t``
                                    one point: q_ref, v_ref, a_ref
``/dualarm/<channel>``              by the channel's columns (below)      ``t``
==================================  ====================================  ==================

A task channel's message follows its column names (so the loop needs to know no task): a
pose ``(x, y, z, qw, qx, qy, qz)`` is a ``geometry_msgs/PoseStamped``, a wrench ``(fx, fy, fz,
mx, my, mz)`` a ``geometry_msgs/WrenchStamped``, a position ``(x, y, z)`` a
``geometry_msgs/PointStamped``, a force ``(fx, fy, fz)`` a ``geometry_msgs/Vector3Stamped``,
any other a ``std_msgs/Float64MultiArray`` labelled with its columns. Stamped messages carry
``frame_id`` (default ``"world"``, the MuJoCo world frame). Each message's log time is its
header stamp (the reference's and the channels' too).
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm._ros import McapBag, RosMessages, ns_from_s
from dualarm.errors import ConfigError
from dualarm.sim.episode import Episode
from dualarm.sim.hooks import RUN, Hook, Step
from dualarm.sim.result import POSE_COLUMNS, POSITION_COLUMNS, WRENCH_COLUMNS

__all__ = ["BAG_TOPICS", "BagHook", "channel_msgtype"]

BAG_TOPICS = {
    "joint_states": "sensor_msgs/msg/JointState",
    "joint_states_measured": "sensor_msgs/msg/JointState",
    "torque": "sensor_msgs/msg/JointState",
    "reference": "trajectory_msgs/msg/JointTrajectory",
}
"""The joint topics of every bag (name under the prefix -> message type)."""

_FORCE_COLUMNS = WRENCH_COLUMNS[:3]
_CHANNEL_TYPES: dict[tuple[str, ...], str] = {
    tuple(POSE_COLUMNS): "geometry_msgs/msg/PoseStamped",
    tuple(WRENCH_COLUMNS): "geometry_msgs/msg/WrenchStamped",
    tuple(POSITION_COLUMNS): "geometry_msgs/msg/PointStamped",
    tuple(_FORCE_COLUMNS): "geometry_msgs/msg/Vector3Stamped",
}
_FALLBACK = "std_msgs/msg/Float64MultiArray"


def channel_msgtype(columns: tuple[str, ...]) -> str:
    """The message type a channel with these columns is written as."""
    return _CHANNEL_TYPES.get(tuple(columns), _FALLBACK)


class BagHook(Hook):
    """Writes the run to a ROS 2 bag (MCAP) as it goes; see the module docstring.

    Args:
        path: the ``.mcap`` file to write (replaced at the end of the run).
        frame_id: ``header.frame_id`` of the pose, point and wrench messages.
        prefix: the topic prefix.

    Raises:
        ConfigError: the path does not end in ``.mcap``, the prefix does not start with "/",
            or the ``ros`` extra is missing (with the install hint).
    """

    def __init__(self, path: str | Path, frame_id: str = "world", prefix: str = "/dualarm"):
        self.path = Path(path)
        if self.path.suffix != ".mcap":
            raise ConfigError(f"the bag path must end in .mcap, got {str(self.path)!r}")
        if not prefix.startswith("/") or prefix.endswith("/"):
            raise ConfigError(f"prefix must start with '/' and not end with one, got {prefix!r}")
        self.frame_id = frame_id
        self.prefix = prefix
        self.messages = RosMessages()
        self._bag: McapBag | None = None
        self._names: tuple[str, ...] = ()
        self._channel_writers: dict[str, Callable[[int, NDArray[np.float64]], Any]] = {}
        self._stamp_end: NDArray[np.int64] = np.zeros(0, dtype=np.int64)
        self._stamp_start: NDArray[np.int64] = np.zeros(0, dtype=np.int64)
        self.written: Path | None = None

    def topic(self, name: str) -> str:
        """The full topic of ``name`` (a joint topic or a channel)."""
        return f"{self.prefix}/{name}"

    def on_reset(self, episode: Episode) -> None:
        """Open the bag and declare its topics (the task's channels from their columns)."""
        if self._bag is not None:
            self._bag.abort()
        bag = McapBag(self.path, self.messages).open()
        self._bag = bag
        weakref.finalize(self, bag.abort)  # a run that raises leaves no temporary folder
        self._names = tuple(episode.plant.robot.joint_names)
        for name, msgtype in BAG_TOPICS.items():
            bag.add_topic(self.topic(name), msgtype)
        self._channel_writers = {}
        for name, columns in episode.task.channels.items():
            msgtype = channel_msgtype(tuple(columns))
            bag.add_topic(self.topic(name), msgtype)
            self._channel_writers[name] = self._channel_writer(msgtype, tuple(columns))
        self._stamp_end = ns_from_s(episode.t_record)
        self._stamp_start = ns_from_s(episode.t_grid)

    def _channel_writer(
        self, msgtype: str, columns: tuple[str, ...]
    ) -> Callable[[int, NDArray[np.float64]], Any]:
        m, frame = self.messages, self.frame_id
        builders: Mapping[str, Callable[[int, NDArray[np.float64]], Any]] = {
            "geometry_msgs/msg/PoseStamped": lambda ns, x: m.pose_stamped(ns, frame, x),
            "geometry_msgs/msg/WrenchStamped": lambda ns, x: m.wrench_stamped(ns, frame, x),
            "geometry_msgs/msg/PointStamped": lambda ns, x: m.point_stamped(ns, frame, x),
            "geometry_msgs/msg/Vector3Stamped": lambda ns, x: m.vector3_stamped(ns, frame, x),
        }
        return builders.get(msgtype, lambda ns, x: m.float64_array(columns, x))

    def on_step(self, episode: Episode, step: Step) -> None:
        """Write the recorded step's joint states, torque, reference and channels."""
        if step.phase != RUN or self._bag is None:
            return
        bag, m, names, k = self._bag, self.messages, self._names, step.k
        end, start = int(self._stamp_end[k]), int(self._stamp_start[k])
        q, v, _ = episode.plant.joint_views()
        bag.write(self.topic("joint_states"), end, m.joint_state(end, names, q, v))
        bag.write(
            self.topic("joint_states_measured"),
            start,
            m.joint_state(start, names, step.q_meas, step.v_meas),
        )
        bag.write(self.topic("torque"), start, m.joint_state(start, names, effort=step.tau))
        ref = episode.ref_record
        point = m.trajectory_point(0, ref.q[k], ref.v[k], ref.a[k])
        bag.write(self.topic("reference"), end, m.joint_trajectory(end, names, [point]))
        for name, write in self._channel_writers.items():
            bag.write(self.topic(name), end, write(end, step.channels[name]))

    def on_end(self, episode: Episode) -> None:
        """Finish the file and move it to ``path``."""
        if self._bag is not None:
            self.written = self._bag.close()
            self._bag = None
