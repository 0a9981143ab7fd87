"""The building blocks of every validated configuration table (pydantic).

Strict scalars: a TOML string or bool is never silently read as a number; ints are accepted
where floats are expected (TOML ``5`` for ``5.0``); NaN and infinity are rejected. Every
table forbids unknown keys and is immutable once validated.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "NonNegativeReal",
    "Pose6",
    "PositiveReal",
    "Real",
    "Section",
    "Vector3",
    "format_value",
    "is_number",
]

Real = Annotated[float, Field(strict=True, allow_inf_nan=False)]
PositiveReal = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
NonNegativeReal = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
Vector3 = tuple[Real, Real, Real]
Pose6 = tuple[Real, Real, Real, Real, Real, Real]


class Section(BaseModel):
    """Base of every configuration table: unknown keys are errors, instances are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def is_number(value: Any) -> bool:
    """Whether ``value`` is an int or float (a bool is not a number here)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def format_value(value: Any) -> str:
    """A short, readable rendering of an input value for error messages."""
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return repr(value)
