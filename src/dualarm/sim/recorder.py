"""The built-in recording hook: every run-phase step of an episode into a SimResult."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from dualarm.sim.hooks import RUN, Hook, Step
from dualarm.sim.result import SimResult

if TYPE_CHECKING:
    from dualarm.sim.loop import Episode

__all__ = ["Recorder"]


class Recorder(Hook):
    """Records every step of the run phase into arrays and builds the :class:`SimResult`.

    :func:`dualarm.sim.loop.run` puts one before the caller's hooks.
    """

    def __init__(self, episode: Episode) -> None:
        n, nv = episode.n_steps, episode.plant.robot.nv
        self._joint = {name: np.zeros((n, nv)) for name in ("q", "v", "a", "tau", "qm", "vm")}
        self._sat = np.zeros((n, nv), dtype=bool)
        self._compute_s = np.zeros(n)
        self._columns = {k: tuple(v) for k, v in episode.task.channels.items()}
        self._channels = {k: np.zeros((n, len(v))) for k, v in self._columns.items()}
        self._rows = 0

    def on_step(self, episode: Episode, step: Step) -> None:
        """Store the true state after the step, what the controller saw and the channels."""
        if step.phase != RUN:
            return
        k = step.k
        plant, rec = episode.plant, self._joint
        rec["q"][k], rec["v"][k], rec["a"][k] = plant.joint_views()
        rec["tau"][k], rec["qm"][k], rec["vm"][k] = step.tau, step.q_meas, step.v_meas
        self._sat[k] = episode.controller.info.saturated
        self._compute_s[k] = step.compute_s
        for name, value in step.channels.items():
            self._channels[name][k] = value
        self._rows = k + 1

    def result(self, episode: Episode, scenario: Mapping[str, Any] | None = None) -> SimResult:
        """The record of the episode (rows up to its last step)."""
        robot = episode.plant.robot
        lim = robot.limits
        cut = slice(0, self._rows)
        rec, ref = self._joint, episode.ref
        return SimResult(
            t=episode.t_grid[cut],
            q=rec["q"][cut],
            v=rec["v"][cut],
            a=rec["a"][cut],
            tau=rec["tau"][cut],
            tau_saturated=self._sat[cut],
            q_ref=ref.q[cut],
            v_ref=ref.v[cut],
            a_ref=ref.a[cut],
            q_meas=rec["qm"][cut],
            v_meas=rec["vm"][cut],
            channels={k: v[cut] for k, v in self._channels.items()},
            channel_columns=self._columns,
            compute_time_s=self._compute_s[cut],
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
