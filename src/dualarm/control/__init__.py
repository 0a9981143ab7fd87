"""Controllers: PID, computed torque, sliding mode, the paper's composite, Slotine-Li."""

from dualarm.control.base import ControlInfo, Controller, ControllerParams, per_joint, saturate
from dualarm.control.compensation import AdaptiveFuzzyCompensator
from dualarm.control.composite import Composite, CompositeParams
from dualarm.control.computed_torque import ComputedTorque, ComputedTorqueParams
from dualarm.control.governor import AccelerationGovernor, GovernedAcceleration
from dualarm.control.pid import PID, PIDParams
from dualarm.control.reaching import SuperTwisting, reaching_time_bound, tolerated_disturbance_rate
from dualarm.control.registry import CONTROLLERS, make_controller, register_controller
from dualarm.control.sliding_mode import SlidingMode, SlidingModeParams, SlidingSurface
from dualarm.control.slotine_li import SlotineLi, SlotineLiParams

__all__ = [
    "CONTROLLERS",
    "PID",
    "AccelerationGovernor",
    "AdaptiveFuzzyCompensator",
    "Composite",
    "CompositeParams",
    "ComputedTorque",
    "ComputedTorqueParams",
    "ControlInfo",
    "Controller",
    "ControllerParams",
    "GovernedAcceleration",
    "PIDParams",
    "SlidingMode",
    "SlidingModeParams",
    "SlidingSurface",
    "SlotineLi",
    "SlotineLiParams",
    "SuperTwisting",
    "make_controller",
    "per_joint",
    "reaching_time_bound",
    "register_controller",
    "saturate",
    "tolerated_disturbance_rate",
]
