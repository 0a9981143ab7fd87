"""What disturbs the plant: base motion (vibration, shock) and a step in a body's mass.

Built from ``[disturbance]`` by :meth:`Disturbance.from_section`; the plant evaluates them at
the start of every physics step (:meth:`~dualarm.sim.plant.Plant.step`).

- The base acceleration ``a_base(t)`` [m/s^2] of a translating base is a time-varying gravity
  ``g_eff(t) = g - a_base(t)``, exact since everything in the world is inside the moving
  frame: :class:`Vibration` ``A sin(2 pi f t) d`` plus :class:`Shock`, one half-sine pulse
  ``A sin(pi (t - t0) / T) d`` on ``[t0, t0 + T]``.
- :class:`PayloadStep`: at ``t0`` a body's mass and rotational inertia are multiplied by a
  factor (the plant changes ``model.body_mass``/``body_inertia`` and recomputes MuJoCo's
  derived constants, see :meth:`~dualarm.sim.plant.Plant.step`).

Every time is a record time (t = 0 is the start of the recording; the settle phase before it
runs at negative times, see :meth:`~dualarm.sim.loop.Episode.reset`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dualarm.sim.config import (
    DisturbanceSection,
    PayloadStepSection,
    ShockSection,
    VibrationSection,
)

__all__ = ["EVENT_TIME_TOL_S", "Disturbance", "PayloadStep", "Shock", "Vibration"]

EVENT_TIME_TOL_S = 1e-9
"""How far before its time an event still counts as due [s]: the plant's clock is a sum of
physics steps, so the step meant to start at ``t0`` may start a rounding error before it."""


@dataclass(frozen=True)
class Vibration:
    """Base vibration ``a_base(t) = A sin(2 pi f t) d`` (built by :meth:`from_section`).

    Attributes:
        amplitude_mps2: A [m/s^2], >= 0 (0: none).
        frequency_hz: f [Hz], > 0.
        direction: d, a unit vector in the world frame.
    """

    amplitude_mps2: float
    frequency_hz: float
    direction: tuple[float, float, float]

    @classmethod
    def from_section(cls, section: VibrationSection) -> Vibration:
        """The vibration a validated ``[disturbance.vibration]`` table describes."""
        return cls(
            float(section.amplitude_mps2), float(section.frequency_hz), section.unit_direction
        )

    @classmethod
    def none(cls) -> Vibration:
        """No vibration."""
        return cls.from_section(VibrationSection(amplitude_mps2=0.0))

    @property
    def active(self) -> bool:
        """Whether the base vibrates."""
        return self.amplitude_mps2 > 0.0

    def base_acceleration(self, t: float) -> NDArray[np.float64]:
        """a_base(t) [m/s^2] in the world frame, at record time t [s]."""
        d = np.asarray(self.direction, dtype=float)
        return self.amplitude_mps2 * np.sin(2.0 * np.pi * self.frequency_hz * t) * d


@dataclass(frozen=True)
class Shock:
    """A half-sine base shock ``a_base(t) = A sin(pi (t - t0) / T) d`` on ``[t0, t0 + T]``.

    Zero outside that window (built by :meth:`from_section`).

    Attributes:
        peak_mps2: A [m/s^2], >= 0 (0: none).
        duration_s: T [s], > 0.
        at_s: t0, the record time the pulse starts [s].
        direction: d, a unit vector in the world frame.
    """

    peak_mps2: float
    duration_s: float
    at_s: float
    direction: tuple[float, float, float]

    @classmethod
    def from_section(cls, section: ShockSection) -> Shock:
        """The shock a validated ``[disturbance.shock]`` table describes."""
        return cls(
            float(section.peak_mps2),
            float(section.duration_s),
            float(section.at_s),
            section.unit_direction,
        )

    @classmethod
    def none(cls) -> Shock:
        """No shock."""
        return cls.from_section(ShockSection())

    @property
    def active(self) -> bool:
        """Whether there is a pulse."""
        return self.peak_mps2 > 0.0

    def base_acceleration(self, t: float) -> NDArray[np.float64]:
        """a_base(t) [m/s^2] in the world frame, at record time t [s] (0 outside the pulse)."""
        d = np.asarray(self.direction, dtype=float)
        tau = t - self.at_s
        if not (0.0 <= tau <= self.duration_s) or not self.active:
            return np.zeros(3)
        return self.peak_mps2 * np.sin(np.pi * tau / self.duration_s) * d


@dataclass(frozen=True)
class PayloadStep:
    """At record time ``at_s`` the mass and inertia of ``body`` are multiplied by a factor.

    Attributes:
        body: the body's name in the plant's MuJoCo model.
        mass_factor: the factor [-], > 0 (1: none).
        at_s: the record time of the step [s].
    """

    body: str
    mass_factor: float
    at_s: float

    @classmethod
    def from_section(cls, section: PayloadStepSection) -> PayloadStep:
        """The step a validated ``[disturbance.payload_step]`` table describes."""
        return cls(str(section.body), float(section.mass_factor), float(section.at_s))

    @classmethod
    def none(cls) -> PayloadStep:
        """No payload step."""
        return cls.from_section(PayloadStepSection())

    @property
    def active(self) -> bool:
        """Whether the mass changes."""
        return self.mass_factor != 1.0

    def is_due(self, t: float) -> bool:
        """Whether a physics step starting at record time t [s] is at or after ``at_s``."""
        return t >= self.at_s - EVENT_TIME_TOL_S


@dataclass(frozen=True)
class Disturbance:
    """Everything ``[disturbance]`` makes act on the plant (each part may be inactive).

    Attributes:
        vibration: the base vibration.
        shock: the base shock.
        payload_step: the step in a body's mass.
    """

    vibration: Vibration
    shock: Shock
    payload_step: PayloadStep

    @classmethod
    def from_section(cls, section: DisturbanceSection) -> Disturbance:
        """The disturbances a validated ``[disturbance]`` table describes."""
        return cls(
            Vibration.from_section(section.vibration),
            Shock.from_section(section.shock),
            PayloadStep.from_section(section.payload_step),
        )

    @classmethod
    def none(cls) -> Disturbance:
        """Nothing disturbs the plant."""
        return cls(Vibration.none(), Shock.none(), PayloadStep.none())

    @property
    def moves_base(self) -> bool:
        """Whether the base accelerates at some time (vibration or shock)."""
        return self.vibration.active or self.shock.active

    def base_acceleration(self, t: float) -> NDArray[np.float64]:
        """The base acceleration a_base(t) [m/s^2], vibration plus shock, at record time t."""
        return self.vibration.base_acceleration(t) + self.shock.base_acceleration(t)
