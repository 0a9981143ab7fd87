"""Joint limits: the paper's eq. 3 plus torque limits."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm._validation import as_finite_vector
from dualarm.errors import LimitsError

__all__ = ["JointLimits"]


@dataclass(frozen=True, eq=False)
class JointLimits:
    """Per-joint limits, validated on construction (paper eq. 3).

    Attributes:
        q_min: lower joint position limit [rad or m], shape (nv,).
        q_max: upper joint position limit [rad or m], shape (nv,), > q_min.
        v_max: symmetric velocity limit [rad/s or m/s], > 0.
        a_max: symmetric acceleration limit [rad/s^2 or m/s^2], > 0.
        tau_max: symmetric effort limit [N m or N], > 0.
        names: optional joint names, used in error messages.

    """

    q_min: NDArray[np.float64]
    q_max: NDArray[np.float64]
    v_max: NDArray[np.float64]
    a_max: NDArray[np.float64]
    tau_max: NDArray[np.float64]
    names: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        q_min = as_finite_vector(self.q_min, "q_min", error=LimitsError)
        n = q_min.shape[0]
        if n == 0:
            raise LimitsError("limits must cover at least one joint, got 0")
        arrays = {"q_min": q_min}
        for key in ("q_max", "v_max", "a_max", "tau_max"):
            arrays[key] = as_finite_vector(getattr(self, key), key, size=n, error=LimitsError)
        names = tuple(self.names) if self.names else tuple(f"joint{i}" for i in range(n))
        if len(names) != n:
            raise LimitsError(f"names must have length {n}, got {len(names)}")
        bad = np.flatnonzero(arrays["q_min"] >= arrays["q_max"])
        if bad.size:
            i = int(bad[0])
            raise LimitsError(
                f"q_min must be < q_max; joint {names[i]!r} has q_min={q_min[i]:g} >= "
                f"q_max={arrays['q_max'][i]:g}"
            )
        for key in ("v_max", "a_max", "tau_max"):
            bad = np.flatnonzero(arrays[key] <= 0.0)
            if bad.size:
                i = int(bad[0])
                raise LimitsError(
                    f"{key} must be > 0; joint {names[i]!r} has {key}={arrays[key][i]:g}"
                )
        for key, arr in arrays.items():
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        object.__setattr__(self, "names", names)

    @property
    def nv(self) -> int:
        """Number of joints."""
        return int(self.q_min.shape[0])

    def subset(self, indices: Any) -> JointLimits:
        """Limits of the joints at ``indices`` (in that order)."""
        idx = np.asarray(indices, dtype=int)
        return JointLimits(
            self.q_min[idx],
            self.q_max[idx],
            self.v_max[idx],
            self.a_max[idx],
            self.tau_max[idx],
            tuple(self.names[i] for i in idx),
        )

    def replace(self, **changes: Any) -> JointLimits:
        """A copy with some fields replaced (validated again)."""
        fields = {
            "q_min": self.q_min,
            "q_max": self.q_max,
            "v_max": self.v_max,
            "a_max": self.a_max,
            "tau_max": self.tau_max,
            "names": self.names,
        }
        unknown = set(changes) - set(fields)
        if unknown:
            raise LimitsError(f"unknown field(s) {sorted(unknown)}; valid: {sorted(fields)}")
        fields.update(changes)
        return JointLimits(**fields)  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, list[float] | list[str]]:
        """Plain-Python form, for JSON."""
        return {
            "names": list(self.names),
            "q_min": self.q_min.tolist(),
            "q_max": self.q_max.tolist(),
            "v_max": self.v_max.tolist(),
            "a_max": self.a_max.tolist(),
            "tau_max": self.tau_max.tolist(),
        }
