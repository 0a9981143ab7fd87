"""The validated configuration of the simulation layer (the scenario tables it reads).

The plant, the sensor, the loop's timing and the safety rules are built from these tables.

Each table is read once (pydantic, strict) and the runtime objects are built from it with
``from_section`` (:class:`~dualarm.sim.disturbance.Disturbance` and its parts,
:class:`~dualarm.sim.sensing.Sensor`, :class:`~dualarm.sim.timing.Timing`,
:class:`~dualarm.sim.safety.SafetyLimits`): the defaults and the checks live here only.

Times of events (``at_s``) are record times: t = 0 is the start of the recording, after the
unrecorded settle phase (``[timing] settle_s``), and the plant's clock runs on the same time
(:meth:`~dualarm.sim.loop.Episode.reset` starts it at ``-settle_s``).
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field, StrictBool, StrictInt, StrictStr, field_validator, model_validator

from dualarm._schema import NonNegativeReal, PositiveReal, Section, Vector3, format_value

__all__ = [
    "PAYLOAD_BODY",
    "DisturbanceSection",
    "MismatchSection",
    "PayloadStepSection",
    "SafetySection",
    "SensingSection",
    "ShockSection",
    "TimingSection",
    "VibrationSection",
]

_DT_MULTIPLE_RTOL = 1e-9


def _nonzero_direction(value: tuple[float, float, float]) -> tuple[float, float, float]:
    """A direction of nonzero length, as given (the shared check of ``direction`` fields)."""
    if math.hypot(*value) <= 1e-12:
        raise ValueError(f"must have a nonzero length; got {format_value(value)}")
    return value


def _unit(value: tuple[float, float, float]) -> tuple[float, float, float]:
    """``value`` scaled to unit length."""
    n = math.hypot(*value)
    x, y, z = (c / n for c in value)
    return (x, y, z)


class VibrationSection(Section):
    """``[disturbance.vibration]``: base vibration ``a_base(t) = A sin(2 pi f t) d``.

    ``t`` is the record time (the phase is zero at the start of the recording).

    Attributes:
        amplitude_mps2: A [m/s^2] >= 0 (0 switches the vibration off).
        frequency_hz: f [Hz] > 0.
        direction: d in the world frame, any nonzero length (normalised when used, kept as
            given here; see :attr:`unit_direction`).
    """

    amplitude_mps2: NonNegativeReal = 0.0
    frequency_hz: PositiveReal = 5.0
    direction: Vector3 = (0.0, 0.0, 1.0)

    _nonzero = field_validator("direction")(_nonzero_direction)

    @property
    def unit_direction(self) -> tuple[float, float, float]:
        """``direction`` scaled to unit length."""
        return _unit(self.direction)


class ShockSection(Section):
    """``[disturbance.shock]``: one half-sine pulse of base acceleration.

    ``a_base(t) = A sin(pi (t - t0) / T) d`` for ``t0 <= t <= t0 + T``, zero otherwise (a
    base that is knocked and comes to rest again: its velocity changes by ``2 A T / pi``).

    Attributes:
        peak_mps2: A [m/s^2] >= 0 (0, the default, switches the shock off).
        duration_s: T [s] > 0.
        at_s: t0 [s] >= 0, the record time the pulse starts.
        direction: d in the world frame (default vertical, up), any nonzero length
            (normalised when used; see :attr:`unit_direction`).
    """

    peak_mps2: NonNegativeReal = 0.0
    duration_s: PositiveReal = 0.05
    at_s: NonNegativeReal = 0.0
    direction: Vector3 = (0.0, 0.0, 1.0)

    _nonzero = field_validator("direction")(_nonzero_direction)

    @property
    def unit_direction(self) -> tuple[float, float, float]:
        """``direction`` scaled to unit length."""
        return _unit(self.direction)


PAYLOAD_BODY = "box"
"""The default body of ``[disturbance.payload_step]``: the handling task's box
(:data:`dualarm.tasks.box.BOX_BODY`)."""


class PayloadStepSection(Section):
    """``[disturbance.payload_step]``: a body's mass and inertia change at one instant.

    At the first physics step that starts at or after ``at_s`` the plant multiplies the body's
    mass and its rotational inertia by ``mass_factor`` (a uniform change of density: the
    centre of mass and the principal axes stay); :meth:`~dualarm.sim.plant.Plant.reset` puts
    them back. The controller's model is not told.

    Attributes:
        body: the name of a body of the plant's MuJoCo model with mass > 0 (default
            ``"box"``, the handling task's box).
        mass_factor: the factor [-] > 0 (1, the default, switches the step off; 1.5: the
            box gains half its mass).
        at_s: the record time of the step [s] >= 0.
    """

    body: Annotated[StrictStr, Field(min_length=1)] = PAYLOAD_BODY
    mass_factor: PositiveReal = 1.0
    at_s: NonNegativeReal = 0.0


class DisturbanceSection(Section):
    """``[disturbance]``: disturbances acting on the plant, each off by default.

    Attributes:
        vibration: sinusoidal base vibration (``[disturbance.vibration]``).
        shock: a half-sine base shock (``[disturbance.shock]``).
        payload_step: a step in a body's mass (``[disturbance.payload_step]``).
    """

    vibration: VibrationSection = VibrationSection()
    shock: ShockSection = ShockSection()
    payload_step: PayloadStepSection = PayloadStepSection()


class MismatchSection(Section):
    """``[mismatch]``: how the plant differs from the controller's model.

    Attributes:
        payload_known: whether the controller's model includes the box.
        mass_scale_range: (low, high), 0 < low <= high: the plant's link masses and inertias
            are scaled by seeded random factors drawn from this range.
        viscous_damping_nms: viscous joint friction in the plant [N m s/rad] >= 0.
        coulomb_friction_nm: Coulomb joint friction in the plant [N m] >= 0.
    """

    payload_known: StrictBool = False
    mass_scale_range: tuple[PositiveReal, PositiveReal] = (0.9, 1.1)
    viscous_damping_nms: NonNegativeReal = 0.0
    coulomb_friction_nm: NonNegativeReal = 0.0

    @field_validator("mass_scale_range")
    @classmethod
    def _ordered(cls, value: tuple[float, float]) -> tuple[float, float]:
        if value[0] > value[1]:
            raise ValueError(f"must be (low, high) with 0 < low <= high; got {format_value(value)}")
        return value


class SensingSection(Section):
    """``[sensing]``: what the controller measures.

    Attributes:
        encoder_noise_rad: standard deviation of the joint angle noise [rad] >= 0.
        velocity_filter_hz: cutoff [Hz] > 0 of the first-order low-pass filter on the
            finite-difference velocity.
        delay_steps: measurement delay in control periods, >= 0.
    """

    encoder_noise_rad: NonNegativeReal = 1e-5
    velocity_filter_hz: PositiveReal = 50.0
    delay_steps: Annotated[StrictInt, Field(ge=0)] = 0


class TimingSection(Section):
    """``[timing]``: physics step and control period (a whole number of physics steps).

    Attributes:
        physics_dt_s: MuJoCo time step [s] > 0.
        control_dt_s: control period [s] > 0, an integer multiple of ``physics_dt_s``.
        settle_s: the controller holds the start pose this long before t = 0 [s] >= 0,
            simulated but not recorded: the run starts from the robot at rest at its start
            pose. A task whose load appears during the run must take it after the settle
            (the handling task's box rests on a table until the grippers close at t = 0,
            so its weight comes onto the arms in the recorded lift).
    """

    physics_dt_s: PositiveReal = 0.0005
    control_dt_s: PositiveReal = 0.001
    settle_s: NonNegativeReal = 2.0

    @model_validator(mode="after")
    def _control_spans_whole_steps(self) -> TimingSection:
        n = round(self.control_dt_s / self.physics_dt_s)
        if n < 1 or abs(self.control_dt_s - n * self.physics_dt_s) > (
            _DT_MULTIPLE_RTOL * self.control_dt_s
        ):
            raise ValueError(
                f"timing.control_dt_s = {self.control_dt_s:g} is not a multiple of "
                f"timing.physics_dt_s = {self.physics_dt_s:g} (ratio "
                f"{self.control_dt_s / self.physics_dt_s:.6g}); the control period must be a "
                "whole number (>= 1) of physics steps"
            )
        return self

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_dt_s / self.physics_dt_s)


class SafetySection(Section):
    """``[safety]``: conditions that stop a run (a trial that stops is not *placed*).

    Attributes:
        accel_stop_ratio: stop when a measured |a| exceeds this times ``a_max``; > 1.
        torque_saturation_stop_s: stop when a joint torque stays saturated this long [s] > 0.
        grip_force_limit_n: stop when a gripper force exceeds this slip limit [N] > 0.
    """

    accel_stop_ratio: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=1)] = 1.5
    torque_saturation_stop_s: PositiveReal = 0.1
    grip_force_limit_n: PositiveReal = 200.0
