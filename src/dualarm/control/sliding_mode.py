"""Sliding-mode control (paper eq. 17-22) and its sliding surface, shared with the composite.

    e = q - q_d,   s = e' + Lambda e (+ sync coupling),
    a_cmd = q_d'' - Lambda e' - K sw(s / Phi),   tau = M(q) a_cmd + C(q, v) v + g(q)

with ``q``, ``v`` the measured state and ``q_d``, ``q_d' = v_d``, ``q_d'' = a_d`` the
reference. ``sw`` is ``sign`` (the paper's eq. 22), ``sat`` (boundary layer of half-width
Phi, the parameter ``boundary_layer`` [rad/s], default: it removes chattering, the paper's own
future work) or ``tanh``. ``switching = "super_twisting"`` replaces ``-K sw(s / Phi)`` by the
second-order law ``-k1 |s|^(1/2) sign(s) + w``, ``w' = -k2 sign(s)``
(:mod:`dualarm.control.reaching`), the paper's future-work "new reaching law": a control
continuous in s (no sign discontinuity) that still rejects a Lipschitz disturbance exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.control.base import (
    ControlInfo,
    Controller,
    ControllerParams,
    DynamicsModel,
    SearchRange,
    per_joint,
    torque_function,
)
from dualarm.control.reaching import SuperTwisting, default_super_twisting_gains
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel

__all__ = [
    "SWITCHING",
    "ScaledSwitch",
    "SlidingMode",
    "SlidingModeParams",
    "SlidingSurface",
    "switch",
]

SWITCHING = ("sign", "sat", "tanh", "super_twisting")
"""The reaching laws: the memoryless ``sw`` of :func:`switch`, then the super-twisting law."""


def switch(
    kind: str, s: NDArray[np.float64], boundary_layer: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The switching function sw(s / Phi): sign, saturation or tanh, element-wise.

    Args:
        kind: "sign", "sat" or "tanh" (super-twisting has a state:
            :class:`~dualarm.control.reaching.SuperTwisting`).
        s: sliding variable [rad/s].
        boundary_layer: half-width Phi of the boundary layer [rad/s] (unused by sign).
    """
    if kind == "sat":
        return np.minimum(np.maximum(s / boundary_layer, -1.0), 1.0)
    if kind == "tanh":
        return np.tanh(s / boundary_layer)
    return np.sign(s)


class ScaledSwitch:
    """``K sw(s / Phi)`` element-wise, with the per-joint constants kept at full shape.

    ``sat`` is evaluated as ``min(max(s K / Phi, -K), K)`` (``K sat(s / Phi)`` for K >= 0), so
    one call costs three numpy operations and no broadcasting.

    Args:
        kind: "sign", "sat" or "tanh".
        k: switching gain K [rad/s^2] per joint, >= 0.
        boundary_layer: half-width Phi [rad/s] per joint, > 0.
        rows: the number of rows of the ``s`` arrays this is called on (shape (rows, nv); 1:
            shape (nv,)).
    """

    def __init__(
        self,
        kind: str,
        k: NDArray[np.float64],
        boundary_layer: NDArray[np.float64],
        rows: int = 1,
    ) -> None:
        def full(x: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.array(x, dtype=float) if rows == 1 else np.tile(x, (rows, 1))

        self.kind = kind
        self._k = full(k)
        self._neg_k = -self._k
        self._k_over_phi = full(k / boundary_layer)
        self._phi = full(boundary_layer)

    def __call__(self, s: NDArray[np.float64]) -> NDArray[np.float64]:
        """``K sw(s / Phi)`` [rad/s^2] for the sliding variable(s) ``s`` [rad/s]."""
        if self.kind == "sat":
            return np.minimum(np.maximum(s * self._k_over_phi, self._neg_k), self._k)
        return self._k * switch(self.kind, s, self._phi)


class SlidingSurface:
    """``s = e' + Lambda e`` plus an optional left/right coupling on paired joints.

    With ``sync_gain`` kappa > 0, paired joints (l, r) with mirror sign m share the error
    difference ``d = e_l - m e_r`` (zero when both arms are equally off): ``s_l += kappa d``
    and ``s_r -= m kappa d``, and the surface's rate term gains ``kappa d'`` likewise, so the
    sliding dynamics drive each arm's own error and the left/right difference to zero.
    """

    def __init__(self, robot: RobotModel, lam: NDArray[np.float64], sync_gain: float) -> None:
        self.lam = lam
        self.lam_rows = np.stack((lam, lam))  # Lambda at the shape of the error rows (e, e')
        self.sync_gain = float(sync_gain)
        pairs = np.array(robot.pairs, dtype=int).reshape(-1, 2)
        self._left, self._right = pairs[:, 0], pairs[:, 1]
        self._mirror = np.asarray(robot.mirror, dtype=float)

    def _coupling(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        d = x[self._left] - self._mirror * x[self._right]
        out = np.zeros_like(x)
        out[self._left] = self.sync_gain * d
        out[self._right] = -self._mirror * self.sync_gain * d
        return out

    def compute(
        self, e: NDArray[np.float64], de: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The surface s and its feedback rate term r, with s' = e'' + r.

        Args:
            e: position error ``q - q_d`` [rad], shape (nv,).
            de: velocity error ``v - v_d`` [rad/s], shape (nv,).

        Returns:
            (s, r): ``s = e' + Lambda e + coupling(e)`` [rad/s],
            ``r = Lambda e' + coupling(e')`` [rad/s^2].
        """
        return self.of_errors(np.stack((e, de)))

    def of_errors(
        self, errors: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`compute` for the errors stacked as rows ``(e, e')``, shape (2, nv)."""
        lam_errors = self.lam_rows * errors  # rows Lambda e, Lambda e'
        s = errors[1] + lam_errors[0]
        r = lam_errors[1]
        if self.sync_gain > 0.0:
            s = s + self._coupling(errors[0])
            r = r + self._coupling(errors[1])
        return s, r


@dataclass(frozen=True)
class SlidingModeParams(ControllerParams):
    """Sliding-mode parameters.

    Attributes:
    lam: surface slope Lambda [1/s] (scalar or per joint).
    k: switching gain K [rad/s^2] (scalar or per joint).
    boundary_layer: boundary-layer half-width Phi [rad/s] (used by sat and tanh).
    switching: "sign" (paper eq. 22), "sat" (default), "tanh" or "super_twisting".
    sync_gain: left/right coupling kappa [1/s] on paired joints; 0 turns it off.
    st_k1: super-twisting gain k1 on ``|s|^(1/2)`` [(rad/s)^(1/2)/s] (scalar or per joint,
        > 0); None: ``k / boundary_layer^(1/2)``. Used by "super_twisting" only.
    st_k2: super-twisting integral gain k2 [rad/s^3] (scalar or per joint, > 0); None:
        ``k^2 / boundary_layer``. Used by "super_twisting" only.

    Search space (``dualarm tune``): ``lam``, ``k`` and ``boundary_layer``. ``k`` reaches
    300 rad/s^2, above the uncertainty bound of the SDA10's wrists holding the box (about
    100 rad/s^2), so the tuner can meet the reaching condition K > |uncertainty|. On
    request (``--params st_k1,st_k2``, with ``switching = "super_twisting"``): ``st_k1``
    0.5-100 and ``st_k2`` 0.05-2000, log scales, independent of each other (the default
    mapping from k and Phi has ``k2 = k1^2``).
    """

    SEARCH_SPACE: ClassVar[dict[str, SearchRange]] = {
        "lam": SearchRange(5.0, 60.0, log=True),
        "k": SearchRange(1.0, 300.0, log=True),
        "boundary_layer": SearchRange(0.01, 1.0, log=True),
    }
    SEARCH_ON_REQUEST: ClassVar[dict[str, SearchRange]] = {
        "st_k1": SearchRange(0.5, 100.0, log=True),
        "st_k2": SearchRange(0.05, 2000.0, log=True),
    }

    lam: float | ArrayLike = 20.0
    k: float | ArrayLike = 4.0
    boundary_layer: float | ArrayLike = 0.05
    switching: str = "sat"
    sync_gain: float = 0.0
    st_k1: float | ArrayLike | None = None
    st_k2: float | ArrayLike | None = None

    def __post_init__(self) -> None:
        if self.switching not in SWITCHING:
            raise ConfigError(
                f"switching must be one of {', '.join(SWITCHING)}; got {self.switching!r}"
            )
        if not (np.isfinite(self.sync_gain) and self.sync_gain >= 0):
            raise ConfigError(f"sync_gain must be >= 0 [1/s], got {self.sync_gain!r}")


class SlidingMode(Controller):
    """Sliding-mode control on the controller's model (paper eq. 17-22).

        s = e' + Lambda e,   a_cmd = a_d - Lambda e' - K sw(s / Phi),
        tau = M(q) a_cmd + C(q, v) v + g(q)

    On an exact model the surface obeys ``s' = -K sw(s / Phi)``; with
    ``switching = "super_twisting"``, ``s' = -k1 |s|^(1/2) sign(s) + w``, ``w' = -k2 sign(s)``
    (:mod:`dualarm.control.reaching`; :attr:`twisting` holds k1, k2 and the state w, zeroed
    by :meth:`reset`). ``info.s`` is the last step's sliding variable.
    """

    name = "smc"
    Params = SlidingModeParams

    def __init__(
        self,
        robot: RobotModel,
        dt: float,
        model: DynamicsModel | None,
        params: SlidingModeParams,
    ) -> None:
        super().__init__(robot, dt, model, params)
        if model is None:
            raise ConfigError(f"{self.name} needs a dynamics model (e.g. a dualarm.Dynamics)")
        nv = robot.nv
        self.lam = per_joint(params.lam, "lam", nv)
        self.k = per_joint(params.k, "k", nv, allow_zero=True)
        self.boundary_layer = per_joint(params.boundary_layer, "boundary_layer", nv)
        self.surface = SlidingSurface(robot, self.lam, params.sync_gain)
        self.switching = params.switching
        self.twisting = self._super_twisting(params) if self.switching == "super_twisting" else None
        self._k_switch: ScaledSwitch | SuperTwisting = self.twisting or ScaledSwitch(
            self.switching, self.k, self.boundary_layer
        )
        self._torque = torque_function(model)
        self._errors = np.empty((2, nv))  # scratch rows (e, e') of the current step
        self._e_row, self._de_row = self._errors
        if self.twisting is not None:
            # chosen once here, so the memoryless laws' 1 kHz path carries no extra step
            self._compute = self._twisting_step  # type: ignore[method-assign]

    def _use_boundary_layer(self, phi: NDArray[np.float64]) -> None:
        """Use the boundary layer ``phi`` [rad/s] per joint from the next step on.

        Every term derived from Phi is derived again (a subclass adds its own); super-twisting's
        gains keep the values they were built with.
        """
        self.boundary_layer = phi
        self._k_switch = self.twisting or ScaledSwitch(self.switching, self.k, phi)

    def _super_twisting(self, params: SlidingModeParams) -> SuperTwisting:
        """The super-twisting law of ``params`` (defaults from k and the boundary layer)."""
        nv = self.nv
        k1, k2 = default_super_twisting_gains(self.k, self.boundary_layer)
        if params.st_k1 is not None:
            k1 = per_joint(params.st_k1, "st_k1", nv)
        if params.st_k2 is not None:
            k2 = per_joint(params.st_k2, "st_k2", nv)
        return SuperTwisting(k1, k2, self.control_dt_s)

    def _reset(self) -> None:
        if self.twisting is not None:
            self.twisting.reset()

    def _twisting_step(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], ControlInfo]:
        """The class's law with the super-twisting term, then one step of its integrator.

        The integrator holds on the joints the governor limited or whose torque saturated in
        this step (conditional integration: while the joint cannot follow the law, ``w`` would
        integrate ``-k2 sign(s)`` without bound, and the stored excess would overshoot when
        the limit lets go).
        """
        assert self.twisting is not None  # only installed with the super-twisting law
        tau, info = type(self)._compute(self, q, v, q_d, v_d, a_d)
        assert info.s is not None  # the sliding laws always record s
        self.twisting.integrate(info.s, info.accel_limited | info.saturated)
        return tau, info

    def nominal_acceleration(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """``a_d - r - K sw(s / Phi)`` [rad/s^2]: the acceleration the sliding law asks for.

        Args:
            q: measured positions [rad], shape (nv,).
            v: measured velocities [rad/s].
            q_d: reference positions [rad].
            v_d: reference velocities [rad/s].
            a_d: reference accelerations [rad/s^2].
        """
        return self._sliding_law(np.stack((q - q_d, v - v_d)), a_d)[0]

    def _sliding_law(
        self, errors: NDArray[np.float64], a_d: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(a_nom, s)`` for the errors as rows ``(e, e')`` (2, nv) and the reference a_d."""
        s, r = self.surface.of_errors(errors)
        return a_d - r - self._k_switch(s), s

    def _errors_of(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Rows ``(e, e') = (q - q_d, v - v_d)`` in this controller's scratch array (2, nv)."""
        np.subtract(q, q_d, out=self._e_row)
        np.subtract(v, v_d, out=self._de_row)
        return self._errors

    def _compute(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], ControlInfo]:
        a_cmd, s = self._sliding_law(self._errors_of(q, v, q_d, v_d), a_d)
        return self._limited(self._torque(q, v, a_cmd), s)
