"""What the controller measures: noisy encoders, a filtered-difference velocity, a delay.

q_m[k]  = q[k] + n_k,             n_k ~ N(0, sigma^2)        (encoder noise)
v_raw   = (q_m[k] - q_m[k-1]) / dt
v_m[k]  = alpha v_m[k-1] + (1 - alpha) v_raw,   alpha = exp(-2 pi f_c dt)
the controller sees (q_m, v_m) from ``delay_steps`` control periods ago.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm.sim.config import SensingSection

__all__ = ["ForceTorqueSensor", "IdealSensor", "Sensor"]

_NOISE_BLOCK = 1000  # control periods of encoder noise drawn at once


class Sensor:
    """Encoder noise, filtered-difference velocity and an optional delay of k periods.

    Build it with :meth:`from_section`: the ``[sensing]`` table holds the defaults and the
    checks of these values.

    Args:
        nv: number of joints.
        control_dt_s: control period [s].
        encoder_noise_rad: standard deviation of the encoder noise [rad], >= 0.
        velocity_filter_hz: cutoff of the first-order low-pass on the difference [Hz], > 0.
        delay_steps: measurement delay in control periods, >= 0.
        rng: the noise generator.
    """

    def __init__(
        self,
        nv: int,
        control_dt_s: float,
        encoder_noise_rad: float,
        velocity_filter_hz: float,
        delay_steps: int,
        rng: np.random.Generator,
    ) -> None:
        self.nv = nv
        self.control_dt_s = float(control_dt_s)
        self.sigma = float(encoder_noise_rad)
        self.alpha = float(np.exp(-2.0 * np.pi * velocity_filter_hz * control_dt_s))
        self.delay_steps = int(delay_steps)
        self.rng = rng
        self._q_prev: NDArray[np.float64] | None = None
        self._v = np.zeros(nv)
        self._queue: deque[tuple[NDArray[np.float64], NDArray[np.float64]]] = deque()
        self._noise_rows = np.empty((0, nv))
        self._noise_row = 0

    @classmethod
    def from_section(
        cls, section: SensingSection, nv: int, control_dt_s: float, rng: np.random.Generator
    ) -> Sensor:
        """The sensor a validated ``[sensing]`` table describes, for nv joints."""
        return cls(
            nv,
            control_dt_s,
            section.encoder_noise_rad,
            section.velocity_filter_hz,
            section.delay_steps,
            rng,
        )

    def reset(
        self,
        q0: NDArray[np.float64],
        v0: NDArray[np.float64] | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        """Start from a known state (the filter at v0, the delay line full of it).

        Args:
            q0: true joint positions [rad] to start from.
            v0: the velocity estimate to start from (default 0).
            rng: a new noise generator (None: keep the current one).
        """
        if rng is not None:
            self.rng = rng
            self._noise_rows = np.empty((0, self.nv))
        self._q_prev = np.array(q0, dtype=float)
        self._v = np.zeros(self.nv) if v0 is None else np.array(v0, dtype=float)
        self._queue = deque([(self._q_prev.copy(), self._v.copy())] * self.delay_steps)

    def _noise(self) -> NDArray[np.float64]:
        """The next row of encoder noise (drawn in blocks: the same numbers, fewer calls)."""
        if self._noise_row >= self._noise_rows.shape[0]:
            self._noise_rows = self.rng.normal(0.0, self.sigma, (_NOISE_BLOCK, self.nv))
            self._noise_row = 0
        row = self._noise_rows[self._noise_row]
        self._noise_row += 1
        return row

    def measure(
        self, q_true: NDArray[np.float64], v_true: NDArray[np.float64] | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One control period's measurement ``(q_m, v_m)`` of the true joint positions ``q_true``.

        Returns measured positions [rad] and the filtered-difference velocity [rad/s], as the
        controller sees them (``delay_steps`` periods old). The encoders measure positions
        only: ``v_true`` is not used.
        """
        q_m = q_true + self._noise() if self.sigma > 0 else q_true + 0.0
        q_prev = q_m if self._q_prev is None else self._q_prev
        if self._q_prev is None:
            self.reset(q_m)
        v_raw = (q_m - q_prev) / self.control_dt_s
        self._v = self.alpha * self._v + (1.0 - self.alpha) * v_raw
        self._q_prev = q_m
        if self.delay_steps == 0:
            return q_m, self._v.copy()
        self._queue.append((q_m, self._v.copy()))
        return self._queue.popleft()


class IdealSensor:
    """The controller sees the true state: no noise, no filter, no delay (for analysis).

    Args:
        nv: number of joints.
    """

    def __init__(self, nv: int) -> None:
        self.nv = nv

    def reset(
        self,
        q0: NDArray[np.float64],
        v0: NDArray[np.float64] | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        """Nothing to reset."""

    def measure(
        self, q_true: NDArray[np.float64], v_true: NDArray[np.float64] | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Copies of the true ``(q, v)`` [rad, rad/s]."""
        if v_true is None:
            raise ValueError("IdealSensor.measure needs the true velocity")
        return np.array(q_true), np.array(v_true)


class ForceTorqueSensor:
    """Wrist force/torque sensors: MuJoCo ``force`` and ``torque`` sensors, noise and a filter.

    Each sensor pair reads the wrench its site's body receives from its parent body, in the
    site's frame (MuJoCo's convention): for a massless pad body at the tool frame, the wrench
    the pad exerts on what it touches. Each reading gets Gaussian noise and a first-order
    low-pass, ``y[k] = alpha y[k-1] + (1 - alpha) (x[k] + n_k)``, ``alpha = exp(-2 pi f_c dt)``.

    Args:
        model: the compiled MuJoCo model.
        data: its data (read at every :meth:`measure`).
        sensors: per sensor pair, the names of its force and its torque sensor.
        noise_n: force noise standard deviation [N] >= 0.
        noise_nm: torque noise standard deviation [N m] >= 0.
        filter_hz: low-pass cutoff [Hz] > 0.
        control_dt_s: how often :meth:`measure` is called [s].
        seed: seeds the noise; :meth:`reset` starts it again.
    """

    def __init__(  # noqa: PLR0913 - the sensors and their noise
        self,
        model: Any,
        data: Any,
        sensors: tuple[tuple[str, str], ...],
        noise_n: float,
        noise_nm: float,
        filter_hz: float,
        control_dt_s: float,
        seed: int = 0,
    ) -> None:
        self.data = data
        rows: list[int] = []
        for force, torque in sensors:
            for name in (force, torque):
                sensor = model.sensor(name)
                rows.extend(range(int(sensor.adr[0]), int(sensor.adr[0]) + 3))
        self._rows = np.asarray(rows, dtype=np.int_)
        self._sigma = np.tile(np.r_[np.full(3, noise_n), np.full(3, noise_nm)], len(sensors))
        self.alpha = float(np.exp(-2.0 * np.pi * filter_hz * control_dt_s))
        self.seed = int(seed)
        self._n = len(sensors)
        self.reset()

    def reset(self) -> None:
        """Restart the noise from the seed; the filter starts at the next raw reading."""
        self.rng = np.random.default_rng(self.seed)
        self._y: NDArray[np.float64] | None = None

    def measure(self) -> NDArray[np.float64]:
        """The filtered, noisy wrenches, each in its site's frame, shape (n, 6) [N, N m]."""
        raw = self.data.sensordata[self._rows] + self.rng.normal(0.0, 1.0, self._rows.size) * (
            self._sigma
        )
        y = raw if self._y is None else self.alpha * self._y + (1.0 - self.alpha) * raw
        self._y = y
        return y.reshape(self._n, 6).copy()
