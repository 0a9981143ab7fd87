"""Controller parameter tables, ``[controllers.NAME]``: known controllers, known parameters.

The controllers own this part of a scenario: the same check serves a scenario's own tables
and a robot's gains file (:mod:`dualarm.config.gains`), composed into the scenario by
:mod:`dualarm.scenario`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Annotated, Any

from pydantic import BeforeValidator

from dualarm._schema import format_value
from dualarm.control.base import GROUP_NAMES, check_group_names
from dualarm.control.internal_force import LAYER_PARAMS
from dualarm.control.registry import CONTROLLERS
from dualarm.errors import ConfigError

__all__ = ["ControllerTables", "ParamValue", "check_controller_tables", "controller_keys"]

ParamValue = bool | int | float | str | list[bool | int | float | str] | dict[str, float]
"""One controller parameter: a TOML scalar, a list of them, or a per-group table of numbers
(``{torso = 10.0, left = 150.0, right = 150.0}``: resolved on the robot's groups when the
controller is built, :func:`dualarm.control.base.per_group`)."""


def _scalar(value: Any) -> bool | int | float | str | None:
    """A TOML scalar as a controller parameter value, or None when it is not one."""
    if isinstance(value, (bool, str, int)):
        return value
    if isinstance(value, float) and math.isfinite(value):
        return value
    return None


def _param(ctrl: str, key: str, item: Any) -> ParamValue:
    scalar = _scalar(item)
    if scalar is not None:
        return scalar
    if isinstance(item, (list, tuple)):
        entries = [_scalar(v) for v in item]
        if all(e is not None for e in entries):
            return [e for e in entries if e is not None]
    if isinstance(item, Mapping) and item:
        return _per_group(ctrl, key, item)
    raise ValueError(
        f"controllers.{ctrl}.{key}: must be a finite number, bool, string, a list of them or "
        f"a table of numbers by group ({', '.join(GROUP_NAMES)}); got {format_value(item)}"
    )


def _per_group(ctrl: str, key: str, item: Mapping[Any, Any]) -> dict[str, float]:
    """A per-group gain table: group names as keys, a finite number for each."""
    check_group_names(item, f"controllers.{ctrl}.{key}")
    out = {}
    for group, value in item.items():
        number = _scalar(value)
        if not isinstance(number, (int, float)) or isinstance(number, bool):
            raise ValueError(
                f"controllers.{ctrl}.{key}.{group}: must be a finite number (the gain of the "
                f"{group} group); got {format_value(value)}"
            )
        out[str(group)] = float(number)
    return out


def _params(ctrl: str, table: Any) -> dict[str, ParamValue]:
    if ctrl not in CONTROLLERS:
        raise ValueError(f"controllers.{ctrl}: unknown controller; valid: {', '.join(CONTROLLERS)}")
    if not isinstance(table, Mapping):
        raise ValueError(
            f"controllers.{ctrl}: must be a table of parameters; got {format_value(table)}"
        )
    valid = (*CONTROLLERS[ctrl].Params.field_names(), *LAYER_PARAMS)
    for key in table:
        if key not in valid:
            raise ValueError(
                f"controllers.{ctrl}.{key}: unknown parameter of controller {ctrl!r}; "
                f"valid: {', '.join(valid)}"
            )
    params = {str(key): _param(ctrl, key, item) for key, item in table.items()}
    build = CONTROLLERS[ctrl].Params.from_kwargs
    # the controller's own checks that need no robot (types, options, ranges): each key
    # alone first, so that a message names it, then the table as a whole; the layer's
    # parameters (internal_force) are checked where the run composes the layer
    own = {key: item for key, item in params.items() if key not in LAYER_PARAMS}
    for key, item in own.items():
        try:
            build(ctrl, **{key: item})
        except ConfigError as exc:
            raise ValueError(f"controllers.{ctrl}.{key}: {exc}") from None
    try:
        build(ctrl, **own)
    except ConfigError as exc:
        raise ValueError(f"controllers.{ctrl}: {exc}") from None
    return params


def check_controller_tables(value: Any) -> dict[str, dict[str, ParamValue]]:
    """``{controller: {parameter: value}}`` checked against the controller registry.

    Raises:
        ValueError: not a table of tables, an unknown controller or parameter (the message
            names ``controllers.NAME[.KEY]`` and lists the valid names), a value that is
            not a finite number, bool, string or a list of them, or one the controller's
            ``Params`` rejects (a gain given as text, an unknown switching function, ...).
    """
    if not isinstance(value, Mapping):
        raise ValueError(f"must be a table of controller tables; got {format_value(value)}")
    return {str(ctrl): _params(str(ctrl), table) for ctrl, table in value.items()}


ControllerTables = Annotated[
    dict[str, dict[str, ParamValue]], BeforeValidator(check_controller_tables)
]
"""A validated ``[controllers]`` table (see :func:`check_controller_tables`)."""


def controller_keys() -> dict[str, tuple[str, ...]]:
    """The valid keys of each ``[controllers.NAME]`` table: its ``Params`` and the layers'."""
    return {name: (*cls.Params.field_names(), *LAYER_PARAMS) for name, cls in CONTROLLERS.items()}
