"""The controller registry: ``make_controller(name, robot, dt, model=None, **params)``."""

from __future__ import annotations

from typing import Any

from dualarm.control.base import Controller, DynamicsModel
from dualarm.control.composite import Composite
from dualarm.control.computed_torque import ComputedTorque
from dualarm.control.pid import PID
from dualarm.control.sliding_mode import SlidingMode
from dualarm.control.slotine_li import SlotineLi
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel

__all__ = ["CONTROLLERS", "make_controller"]

CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls for cls in (PID, ComputedTorque, SlidingMode, Composite, SlotineLi)
}
MODEL_CHOICES = ("nominal", "fuzzy")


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
        dt: control period [s].
        model: the dynamics the controller believes in: a :class:`dualarm.Dynamics` (or any
            object with ``mass_matrix``, ``coriolis_matrix`` and ``gravity``), "nominal"
            (Pinocchio on the robot's description, the default), or "fuzzy" (a
            :class:`dualarm.fuzzy.FuzzyDynamics` fitted to the nominal model).
        **params: the controller's parameters (see its ``Params`` dataclass).

    Raises:
        ConfigError: unknown controller, unknown parameter (the message lists the valid ones),
            or an invalid value.
    """
    if name not in CONTROLLERS:
        raise ConfigError(f"unknown controller {name!r}; valid: {', '.join(CONTROLLERS)}")
    cls = CONTROLLERS[name]
    parsed = cls.Params.from_kwargs(name, **params)
    return cls(robot, dt, resolve_model(robot, model), parsed)


def resolve_model(robot: RobotModel, model: DynamicsModel | str | None) -> DynamicsModel:
    """Turn the ``model`` argument of :func:`make_controller` into a dynamics object."""
    from dualarm.dynamics import Dynamics

    if model is None or model == "nominal":
        return Dynamics(robot)
    if model == "fuzzy":
        from dualarm.fuzzy import FuzzyDynamics

        nominal = Dynamics(robot)
        lim = robot.limits
        return FuzzyDynamics.fit(nominal, lim.q_min, lim.q_max, lim.v_max, seed=0)
    if isinstance(model, str):
        raise ConfigError(
            f"unknown model {model!r}; valid: a Dynamics object, {', '.join(MODEL_CHOICES)}"
        )
    for attr in ("mass_matrix", "coriolis_matrix", "gravity"):
        if not hasattr(model, attr):
            raise ConfigError(f"model must provide {attr}(); got {type(model).__name__}")
    return model
