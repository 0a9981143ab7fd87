"""What watches the loop: the :class:`Hook` interface, the :class:`Step` it sees, progress."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from dualarm.sim.stop import Stop

if TYPE_CHECKING:
    from dualarm.sim.loop import Episode

__all__ = ["RUN", "SETTLE", "Hook", "ProgressHook", "Step"]

SETTLE = "settle"
"""``Step.phase`` before t = 0: simulated, not recorded."""
RUN = "run"
"""``Step.phase`` of the recorded steps."""


class Step(NamedTuple):
    """One control step, as the hooks see it.

    Attributes:
        k: index of the step in the record (negative during the settle phase).
        t_s: time of the step [s] (the reference's time; negative while settling).
        phase: "settle" (not recorded) or "run".
        q_meas, v_meas: what the controller saw [rad, rad/s].
        tau: the commanded torques [N m].
        compute_s: wall time of the controller call [s].
        channels: the task's channels after the step (empty while settling).
        stop: the stop condition this step raised, or None.
    """

    k: int
    t_s: float
    phase: str
    q_meas: NDArray[np.float64]
    v_meas: NDArray[np.float64]
    tau: NDArray[np.float64]
    compute_s: float
    channels: Mapping[str, NDArray[np.float64]]
    stop: Stop | None


class Hook:
    """Something that watches the loop: override any of the three methods.

    ``on_step`` sees every control step, the settle phase included (``step.phase``). A hook
    may report an event with ``episode.request_stop(Stop(...))``: it is recorded like a
    safety event, and ends the run when the safety rules stop on events. A hook that raises
    stops the run with a :class:`~dualarm.errors.HookError` naming the hook, the step and the
    error.
    """

    def on_reset(self, episode: Episode) -> None:
        """Called once the episode is reset, before its first step."""

    def on_step(self, episode: Episode, step: Step) -> None:
        """Called after every control step."""

    def on_end(self, episode: Episode) -> None:
        """Called once the episode has ended."""


class ProgressHook(Hook):
    """Calls ``progress(step, n_steps)`` every ``every`` recorded steps and at the end."""

    def __init__(self, progress: Callable[[int, int], None], every: int = 100) -> None:
        self.progress = progress
        self.every = int(every)

    def on_step(self, episode: Episode, step: Step) -> None:
        """Report every ``every`` recorded steps."""
        if step.phase == RUN and step.k % self.every == 0:
            self.progress(step.k, episode.n_steps)

    def on_end(self, episode: Episode) -> None:
        """Report completion."""
        self.progress(episode.n_steps, episode.n_steps)
