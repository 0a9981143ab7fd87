"""Input checks shared by every module: finite arrays of the right shape, named in errors."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import DualArmError

__all__ = ["as_finite_vector"]


def as_finite_vector(
    value: Any,
    name: str,
    size: int | None = None,
    error: type[DualArmError] = DualArmError,
) -> NDArray[np.float64]:
    """Return ``value`` as a 1-D float array, or raise ``error`` naming ``name``.

    Args:
        value: anything ``numpy.asarray`` accepts.
        name: the field name used in the error message.
        size: the required length, or None for any length.
        error: the DualArmError subclass to raise.

    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(f"{name} must be a vector of numbers, got {value!r}") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise error(f"{name} must be a 1-D vector, got shape {arr.shape}")
    if size is not None and arr.shape[0] != size:
        raise error(f"{name} must have length {size}, got length {arr.shape[0]}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise error(f"{name} must be finite; entry {int(bad[0])} is {arr[bad[0]]}")
    return arr
