"""A named reason to stop a run."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

from dualarm.errors import ConfigError

__all__ = ["Stop", "as_stop"]


class Stop(NamedTuple):
    """Why a run stops (or would stop): a safety event or a task's own condition.

    Attributes:
        reason: a short name, e.g. "acceleration", "torque_saturation", "grip_force".
        where: the joint, gripper or part concerned ("" when none).
        value: the offending value in its own units (NaN when none).
    """

    reason: str
    where: str = ""
    value: float = math.nan


def as_stop(value: Any, source: str) -> Stop | None:
    """A task's ``should_stop`` answer as a :class:`Stop` (a bare str names the reason).

    Raises:
        ConfigError: anything but None, a non-empty str or a Stop with a non-empty reason.
    """
    if value is None or isinstance(value, Stop):
        if isinstance(value, Stop) and not (isinstance(value.reason, str) and value.reason):
            raise ConfigError(f"{source} returned a Stop without a reason name: {value!r}")
        return value
    if isinstance(value, str) and value:
        return Stop(value)
    raise ConfigError(
        f"{source} must return None, a reason name (str) or a dualarm.sim.Stop; got "
        f"{type(value).__name__} {value!r}"
    )
