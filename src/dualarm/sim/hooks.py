"""What watches the loop: the :class:`Hook` interface, the :class:`Step` it sees, progress."""

from __future__ import annotations

from collections.abc import Callable

from dualarm.sim.episode import Episode
from dualarm.sim.step import RUN, SETTLE, Step

__all__ = ["RUN", "SETTLE", "Hook", "ProgressHook", "Step"]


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
