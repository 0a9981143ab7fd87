"""The library's own error classes.

Every error dualarm raises on purpose derives from :class:`DualArmError`. Each subclass also
derives from the builtin that fits (``ValueError`` for bad input, ``RuntimeError`` for things
that go wrong while running), so callers may catch either.
"""

from __future__ import annotations

__all__ = [
    "ArmsNotFound",
    "ConfigError",
    "DualArmError",
    "ExportError",
    "HookError",
    "InfeasibleTrajectory",
    "LimitsError",
    "ModelError",
    "OutputError",
    "SimulationDiverged",
    "UnreachablePose",
    "WorkerLost",
]


class DualArmError(Exception):
    """Base class of every error raised by dualarm."""


class ModelError(DualArmError, ValueError):
    """A robot description cannot be loaded or does not fit what was asked of it."""


class ArmsNotFound(ModelError):
    """No two arms can be found in a robot description (the message names what was seen)."""


class LimitsError(DualArmError, ValueError):
    """Joint limits are malformed (inverted, non-positive, NaN or of the wrong length)."""


class InfeasibleTrajectory(DualArmError, ValueError):
    """A requested motion cannot be met within the joint limits."""


class ExportError(InfeasibleTrajectory):
    """A goal to export breaks the target controller's rules or the joint limits."""


class UnreachablePose(DualArmError, ValueError):
    """Inverse kinematics cannot reach a requested pose."""


class ConfigError(DualArmError, ValueError):
    """A scenario, controller or run configuration is invalid."""


class SimulationDiverged(DualArmError, RuntimeError):
    """The physics simulation blew up (NaN, or a joint velocity far beyond its limit)."""


class HookError(DualArmError, RuntimeError):
    """A loop hook raised: the run stopped there (the hook's error is the cause)."""


class OutputError(DualArmError, OSError):
    """An output file or folder cannot be written; the message names the path and why.

    Raised for a folder that cannot exist (under ``/proc``, below a regular file), a read-only
    filesystem, missing permission or a full disk. The write that failed leaves nothing
    partial behind.
    """


class WorkerLost(DualArmError, RuntimeError):
    """A worker process died (segfault, exit, out-of-memory kill) while it ran a trial."""
