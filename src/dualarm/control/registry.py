"""The controller registry: ``make_controller(name, robot, dt, model=None, **params)``."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from dualarm.control.base import Controller, ControllerParams, DynamicsModel, per_group
from dualarm.control.composite import Composite
from dualarm.control.computed_torque import ComputedTorque
from dualarm.control.pid import PID
from dualarm.control.sliding_mode import SlidingMode
from dualarm.control.slotine_li import SlotineLi
from dualarm.dynamics import Dynamics
from dualarm.errors import ConfigError
from dualarm.fuzzy import FuzzyDynamics
from dualarm.robot.model import RobotModel

__all__ = [
    "CONTROLLERS",
    "fit_fuzzy_model",
    "make_controller",
    "register_controller",
    "resolve_model",
]

CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls for cls in (PID, ComputedTorque, SlidingMode, Composite, SlotineLi)
}
MODEL_CHOICES = ("nominal", "fuzzy")


def register_controller(cls: type[Controller]) -> type[Controller]:
    """Add a controller class of one's own to :data:`CONTROLLERS` (also as a decorator).

    Then ``make_controller(cls.name, ...)``, scenarios' ``[controllers.NAME]`` tables and
    sweeps know it. A sweep's worker processes know it when the sweep lists the module that
    registers it in ``plugins``. Registering the same class again (a module imported twice)
    does nothing.

    Raises:
        ConfigError: not a :class:`Controller` subclass, no valid ``name`` or ``Params``, or
            the name is already taken by another class.
    """
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ConfigError(f"register_controller needs a Controller subclass, got {cls!r}")
    name = cls.name
    if not (isinstance(name, str) and name.isidentifier()):
        raise ConfigError(
            f"controller {cls.__qualname__}: name must be an identifier, got {name!r}"
        )
    if not (isinstance(cls.Params, type) and issubclass(cls.Params, ControllerParams)):
        raise ConfigError(f"controller {name!r}: Params must be a ControllerParams subclass")
    taken = CONTROLLERS.get(name)
    if taken is not None and (taken.__module__, taken.__qualname__) != (
        cls.__module__,
        cls.__qualname__,
    ):
        raise ConfigError(
            f"controller name {name!r} is taken by {taken.__module__}.{taken.__qualname__}; "
            f"taken names: {', '.join(CONTROLLERS)}"
        )
    CONTROLLERS[name] = cls
    return cls


def make_controller(
    name: str,
    robot: RobotModel,
    dt: float,
    model: DynamicsModel | str | None = None,
    **params: Any,
) -> Controller:
    """Build a registered controller.

    Args:
        name: one of ``CONTROLLERS`` ("pid", "computed_torque", "smc", "composite",
            "slotine_li").
        robot: the robot to control.
        dt: control period [s] (the documented public keyword; controllers keep it as
            ``control_dt_s``).
        model: the dynamics the controller believes in: a :class:`dualarm.Dynamics` (or any
            object with ``mass_matrix``, ``coriolis_matrix`` and ``gravity``), "nominal"
            (Pinocchio on the robot's description, the default), or "fuzzy" (a
            :class:`dualarm.fuzzy.FuzzyDynamics` fitted to the nominal model).
        **params: the controller's parameters (see its ``Params`` dataclass).

    Raises:
        ConfigError: unknown controller, a robot that is not a RobotModel, unknown parameter
            (the message lists the valid ones), or an invalid value.
    """
    if not isinstance(name, str) or name not in CONTROLLERS:
        raise ConfigError(f"unknown controller {name!r}; valid: {', '.join(CONTROLLERS)}")
    if not isinstance(robot, RobotModel):
        raise ConfigError(
            f"robot must be a RobotModel (dualarm.load_robot(...)), got {type(robot).__name__} "
            f"{robot!r}"
        )
    cls = CONTROLLERS[name]
    params = {
        key: (
            per_group(value, f"{name} parameter {key}", robot)
            if isinstance(value, Mapping)
            else value
        )
        for key, value in params.items()
    }
    parsed = cls.Params.from_kwargs(name, **params)
    return cls(robot, dt, resolve_model(robot, model), parsed)


FUZZY_BOX_RAD = 0.6  # half-width of the default fitting box around the ready pose [rad]


def fit_fuzzy_model(
    robot: RobotModel,
    nominal: DynamicsModel,
    q_lo: Any = None,
    q_hi: Any = None,
    seed: int = 0,
) -> DynamicsModel:
    """A :class:`FuzzyDynamics` fitted to ``nominal`` over a joint box.

    The fuzzy model is accurate only over the box it is fitted on (over the SDA10's full joint
    ranges its M has ~23 % error; over +-0.5 rad, 0.5 %), so the default box is the robot's
    ready (else home) pose +- 0.6 rad, clipped to the limits; a task passes its own range.
    """
    lim = robot.limits
    centre = robot.poses.get("ready", robot.poses["home"])
    lo = centre - FUZZY_BOX_RAD if q_lo is None else np.asarray(q_lo, dtype=float)
    hi = centre + FUZZY_BOX_RAD if q_hi is None else np.asarray(q_hi, dtype=float)
    lo, hi = np.maximum(lo, lim.q_min), np.minimum(hi, lim.q_max)
    return FuzzyDynamics.fit(nominal, lo, hi, lim.v_max, seed=seed)


def resolve_model(robot: RobotModel, model: DynamicsModel | str | None) -> DynamicsModel:
    """Turn the ``model`` argument of :func:`make_controller` into a dynamics object."""
    if model is None or model == "nominal":
        return Dynamics(robot)
    if model == "fuzzy":
        return fit_fuzzy_model(robot, Dynamics(robot))
    if isinstance(model, str):
        raise ConfigError(
            f"unknown model {model!r}; valid: a Dynamics object, {', '.join(MODEL_CHOICES)}"
        )
    for attr in ("mass_matrix", "coriolis_matrix", "gravity"):
        if not hasattr(model, attr):
            raise ConfigError(f"model must provide {attr}(); got {type(model).__name__}")
    return model
