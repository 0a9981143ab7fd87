"""The built-in recording hook: every run-phase step of an episode into a SimResult."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from dualarm.sim.episode import Episode
from dualarm.sim.hooks import Hook
from dualarm.sim.result import SimResult
from dualarm.sim.step import RUN, Step

__all__ = ["Recorder"]

_FIELDS = (
    "q",
    "v",
    "a",
    "tau",
    "q_meas",
    "v_meas",
    "tau_saturated",
    "accel_limited",
    "compute_time_s",
    "channels",
)


class Recorder(Hook):
    """Records every step of the run phase into arrays and builds the :class:`SimResult`.

    :func:`dualarm.sim.loop.run` puts one before the caller's hooks.
    """

    def __init__(self, episode: Episode) -> None:
        self._nv = episode.plant.robot.nv
        self._columns = {k: tuple(v) for k, v in episode.task.channels.items()}
        # one tuple per recorded step (in _FIELDS order), stacked into arrays once at the end:
        # appending is cheaper on the 1 kHz path than writing a dozen array rows
        self._rows: list[tuple[Any, ...]] = []

    def on_step(self, episode: Episode, step: Step) -> None:
        """Store the true state after the step, what the controller saw and the channels."""
        if step.phase != RUN:
            return
        q, v, a = episode.plant.joint_views()
        info = episode.controller.info
        self._rows.append(
            (
                q.copy(),
                v.copy(),
                a.copy(),
                np.array(step.tau),
                step.q_meas,
                step.v_meas,
                info.saturated,
                info.accel_limited,
                step.compute_s,
                step.channels,
            )
        )

    def _stacked(self) -> tuple[dict[str, Any], dict[str, Any]]:
        rows, nv = self._rows, self._nv
        columns = list(zip(*rows)) if rows else [()] * len(_FIELDS)
        series: dict[str, Any] = {}
        for name, column in zip(_FIELDS, columns):
            if name == "channels":
                continue
            dtype = bool if name in ("tau_saturated", "accel_limited") else float
            shape = (0,) if name == "compute_time_s" else (0, nv)
            series[name] = np.array(column, dtype=dtype) if rows else np.zeros(shape, dtype)
        channels = {
            name: (
                np.array([r[-1][name] for r in rows], dtype=float)
                if rows
                else np.zeros((0, len(cols)))
            )
            for name, cols in self._columns.items()
        }
        return series, channels

    def result(self, episode: Episode, scenario: Mapping[str, Any] | None = None) -> SimResult:
        """The record of the episode (rows up to its last step)."""
        robot = episode.plant.robot
        lim = robot.limits
        cut = slice(0, len(self._rows))
        ref = episode.ref_record
        series, channels = self._stacked()
        return SimResult(
            t=episode.t_record[cut],
            q_ref=ref.q[cut],
            v_ref=ref.v[cut],
            a_ref=ref.a[cut],
            **series,
            channels=channels,
            channel_columns=self._columns,
            joint_names=robot.joint_names,
            groups={k: tuple(v) for k, v in robot.groups.items()},
            pairs=robot.pairs,
            mirror=np.asarray(robot.mirror),
            a_max=np.asarray(lim.a_max),
            v_max=np.asarray(lim.v_max),
            tau_max=np.asarray(lim.tau_max),
            controller=episode.controller.name,
            seed=episode.seed,
            control_dt_s=episode.control_dt_s,
            scenario=dict(scenario or {}),
            info={
                "safety_stop": episode.safety_event,
                "completed": episode.completed,
                "physics_dt_s": episode.timing.physics_dt_s,
                "settle_s": episode.timing.settle_s,
                "mass_factors": episode.plant.mass_factors,
                "controller": episode.controller.describe(),
                "task": episode.task.info(),
            },
        )
