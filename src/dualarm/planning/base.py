"""The trajectory interface shared by every planner: a sampled reference ``(q, v, a)`` in time.

A planner builds a trajectory once (``plan_synchronized``, ``plan_path``) and the controller or
simulator samples it as often as it likes. ``sample`` is vectorised over time: a float gives
arrays of shape ``(nv,)``, an array of times of shape ``(T,)`` gives arrays of shape ``(T, nv)``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["TrajectoryBase", "TrajectorySample"]


class TrajectorySample(NamedTuple):
    """Reference state at one or more times.

    Attributes:
        q: position [rad or m], shape ``t.shape + (nv,)``.
        v: velocity [rad/s or m/s], same shape.
        a: acceleration [rad/s^2 or m/s^2], same shape.
    """

    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]


class TrajectoryBase(ABC):
    """What every planned trajectory offers: a duration and vectorised sampling.

    Subclasses also carry ``names``, the joint names in column order of the sampled arrays
    (a dataclass field, so it is not declared here).
    """

    names: tuple[str, ...]

    @property
    @abstractmethod
    def duration(self) -> float:
        """Total duration [s]."""

    @abstractmethod
    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Reference ``(q, v, a)`` at time(s) ``t`` [s]; shape ``t.shape + (nv,)``."""

    @property
    def nv(self) -> int:
        """Number of joints."""
        return len(self.names)
