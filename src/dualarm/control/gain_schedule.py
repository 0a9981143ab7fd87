"""The composite with its adaptive law's gains scheduled online (the paper's section 5 idea).

The paper's first future direction is reinforcement learning that adjusts the adaptive fuzzy
model's parameters. :class:`ScheduledComposite` is the composite controller
(:class:`~dualarm.control.composite.Composite`, the same law and state) whose adaptation gain
Gamma and boundary layer Phi can be changed between control steps, by a schedule or an agent::

    Gamma_i(t) = Gamma0_i * factor_gamma(t),    Phi_i(t) = Phi0_i * factor_phi(t)

A new Phi changes the switching term ``K sat(s / Phi)`` and the adaptation's clip of s at
``+-learn_limit Phi``; a new Gamma the rate of ``Theta_i' = Gamma_i zeta_i sigma_i``. The fuzzy
parameters adapted so far are kept. :meth:`Controller.reset` restores the constructed gains.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.control.base import DynamicsModel, per_joint
from dualarm.control.composite import Composite, CompositeParams
from dualarm.robot.model import RobotModel

__all__ = ["ScheduledComposite"]


class ScheduledComposite(Composite):
    """The composite controller with :meth:`set_gains` (see the module docstring).

    Built like :class:`Composite`; :meth:`from_composite` builds one with the parameters and
    model of an existing composite.

    Attributes:
        base_gamma: Gamma0 per joint, the constructed adaptation gain.
        base_boundary_layer: Phi0 per joint [rad/s], the constructed boundary layer.
    """

    def __init__(
        self,
        robot: RobotModel,
        dt: float,
        model: DynamicsModel | None,
        params: CompositeParams,
    ) -> None:
        super().__init__(robot, dt, model, params)
        self.base_gamma = np.array(self.compensator.gamma)
        self.base_boundary_layer = np.array(self.boundary_layer)

    @classmethod
    def from_composite(cls, composite: Composite) -> ScheduledComposite:
        """A scheduled composite with ``composite``'s robot, period, model and parameters."""
        params = composite.params
        assert isinstance(params, CompositeParams)
        return cls(composite.robot, composite.control_dt_s, composite.model, params)

    @property
    def gamma(self) -> NDArray[np.float64]:
        """The adaptation gain Gamma in use, per joint."""
        return np.array(self.compensator.gamma)

    def set_gains(
        self,
        gamma: float | ArrayLike | None = None,
        boundary_layer: float | ArrayLike | None = None,
    ) -> None:
        """Use these gains from the next :meth:`compute` on (None: keep the one in use).

        Args:
            gamma: adaptation gain Gamma, >= 0, one or per joint.
            boundary_layer: boundary layer Phi [rad/s], > 0, one or per joint.

        Raises:
            ConfigError: a wrong length, a non-finite value, gamma < 0 or Phi <= 0.
        """
        nv = self.nv
        if gamma is not None:
            self.compensator.set_gamma(per_joint(gamma, "gamma", nv, allow_zero=True))
        if boundary_layer is not None:
            self._use_boundary_layer(per_joint(boundary_layer, "boundary_layer", nv))

    def _reset(self) -> None:
        super()._reset()
        self.set_gains(self.base_gamma, self.base_boundary_layer)
