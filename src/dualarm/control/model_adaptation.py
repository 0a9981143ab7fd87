"""Online adaptation of the composite's fuzzy model ``A_hat``, ``B_hat`` (paper section 3 (1)).

The paper adapts the parameters ``phi`` of its fuzzy model (eq. 12-16) online with
``phi_hat' = Gamma zeta(x) gamma``. Here the model is a :class:`~dualarm.fuzzy.FuzzyDynamics`
(``M_hat``, ``C_hat`` derived from ``M_hat``, and ``g_hat``, which the paper folds into B),
and the composite's torque is linear in its parameters ``p``:

    tau = M_hat(q) a_c + C_hat(q, v) v + g_hat(q) = Y(q, v, a_c) p,   a_c = a_gov - theta_hat

(``a_c`` the acceleration the composite asks the model for). Each control step takes one
explicit Euler step of the gradient law

    p' = -Gamma Y(q, v, a_c)^T s~,   Gamma = diag(gain_m I_M, Gamma_g),
    Gamma_g = gain_g M_hat_jj(q_c) on the parameters of g_hat_j,

then projects the ``M_hat`` and ``g_hat`` parameter groups onto balls of radius ``radius_m``,
``radius_g`` around the offline fit (:meth:`FuzzyDynamics.adapt`). ``s~`` is the composite's
learning signal, the one its compensation adapts on: the sliding variable hedged where the
governor acted, clipped to ``+-learn_limit Phi``, and zero on the joints not adapting this step
(torque saturated). ``Gamma_g`` scales ``gain_g`` [1/s^2] by each joint's own inertia at
the centre ``q_c`` of the model's fitted box, so that, as the compensation's ``gamma``, it acts
in joint-acceleration units: one gain serves a 20 kg m^2 torso axis and a 0.05 kg m^2 wrist
(a single torque gain fast enough for the shoulders makes the wrists oscillate). It is
constant and positive definite, which the proof asks of Gamma. With ``e = q - q_d`` this sign makes
``V = 1/2 s^T M s + 1/2 p~^T Gamma^-1 p~`` lose the cross term ``s^T Y p~`` exactly, as in the
paper's proof (``p~ = p_hat - p*``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dualarm.dynamics import DynamicsModel
from dualarm.errors import ConfigError
from dualarm.fuzzy import FuzzyDynamics

__all__ = ["ModelAdaptation", "check_model_adaptation"]

#: (field, unit) of the gains and radii, in the order they are checked.
_GAINS = (("model_gain_g", "1/s^2"), ("model_gain_m", "kg m^2 s^2/rad^2"))
_RADII = (("model_radius_g", "N m"), ("model_radius_m", "kg m^2"))


def _is_real(value: object) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float))


def check_model_adaptation(
    on: object,
    gains: tuple[float, float],
    radii: tuple[float, float],
    compensation: bool,
) -> None:
    """ConfigError unless the composite's model-adaptation parameters are valid.

    Args:
        on: ``model_adaptation``, a bool.
        gains: ``(model_gain_g, model_gain_m)``, finite and >= 0 (one > 0 when on).
        radii: ``(model_radius_g, model_radius_m)``, > 0 (inf: no projection).
        compensation: the composite's ``compensation`` (needed when on: the law adapts on
            the compensation's learning signal).
    """
    if not isinstance(on, bool):
        raise ConfigError(f"model_adaptation must be true or false, got {on!r}")
    for (name, unit), value in zip(_GAINS, gains):
        if not (_is_real(value) and math.isfinite(value) and value >= 0):
            raise ConfigError(f"{name} must be finite and >= 0 [{unit}], got {value!r}")
    for (name, unit), value in zip(_RADII, radii):
        if not (_is_real(value) and value > 0):  # NaN fails too
            raise ConfigError(f"{name} must be > 0 [{unit}] (inf: no projection), got {value!r}")
    if on and not any(value > 0 for value in gains):
        raise ConfigError(
            "model_adaptation = true needs model_gain_g > 0 or model_gain_m > 0; got "
            f"model_gain_g = {gains[0]!r}, model_gain_m = {gains[1]!r}"
        )
    if on and not compensation:
        raise ConfigError(
            "model_adaptation = true adapts on the compensation's learning signal and needs "
            "compensation = true"
        )


class ModelAdaptation:
    """The adaptive law of the module docstring on one FuzzyDynamics, stepped in place.

    Args:
        model: the composite's model; only a :class:`~dualarm.fuzzy.FuzzyDynamics` adapts.
        dt: control period [s], > 0.
        gain_g: adaptation gain of the ``g_hat`` parameters in acceleration units [1/s^2],
            >= 0 (times ``M_hat_jj(q_c)`` on those of ``g_hat_j``).
        gain_m: adaptation gain of the ``M_hat`` (hence ``C_hat``) parameters
            [kg m^2 s^2/rad^2], >= 0.
        radius_g: ball radius of the ``g_hat`` parameters around the offline fit [N m], > 0.
        radius_m: ball radius of the ``M_hat`` parameters [kg m^2], > 0.

    Raises:
        ConfigError: ``model`` is not a FuzzyDynamics (e.g. the rigid-body ``Dynamics``).
    """

    def __init__(  # noqa: PLR0913 - the law's model, step, gains and radii
        self,
        model: DynamicsModel,
        dt: float,
        gain_g: float,
        gain_m: float,
        radius_g: float,
        radius_m: float,
    ) -> None:
        if not isinstance(model, FuzzyDynamics):
            raise ConfigError(
                "model_adaptation = true adapts a fuzzy model (model='fuzzy'); the "
                f"controller's model is a {type(model).__name__}"
            )
        self.model = model
        self.dt = float(dt)
        self.gain_g = float(gain_g)
        centre = np.array([0.5 * (g.centres[0] + g.centres[-1]) for g in model.grids])
        self.gains_g = self.gain_g * np.diag(model.mass_matrix(centre))  # Gamma_g per joint
        self.gains_g.setflags(write=False)
        self.gain_m = float(gain_m)
        self.radius_g = float(radius_g)
        self.radius_m = float(radius_m)

    def reset(self) -> None:
        """Undo all adaptation: the model's offline parameters back."""
        self.model.reset()

    def step(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        a_model: NDArray[np.float64],
        s_learn: NDArray[np.float64],
        active: NDArray[np.bool_] | None,
    ) -> None:
        """One Euler step of ``p' = -Gamma Y(q, v, a_model)^T s_learn`` with projection.

        Args:
            q: measured positions [rad], shape (nv,).
            v: measured velocities [rad/s].
            a_model: the acceleration the torque asked the model for, ``a_gov - theta_hat``
                [rad/s^2].
            s_learn: the composite's learning signal [rad/s] (hedged, clipped).
            active: joints adapting this step (None: all); the others' ``s`` counts as 0.
        """
        s = s_learn if active is None else s_learn * active
        self.model.adapt(
            q,
            s,
            self.dt,
            gain_g=self.gains_g,
            gain_m=self.gain_m,
            v=v,
            v_ref=v,
            a_ref=a_model,
            radius_g=self.radius_g,
            radius_m=self.radius_m,
        )
