"""The paper's composite controller: sliding mode plus adaptive fuzzy compensation (eq. 29).

    e = q - q_d,   s = e' + Lambda e (+ sync coupling),
    a_nom   = a_d - Lambda e' - K sat(s / Phi)                   (eq. 20, the sliding law)
              (or sign, tanh, or super-twisting: :mod:`dualarm.control.sliding_mode`)
    theta_i = b_i + zeta(e_i, e'_i)^T Theta_i                    (eq. 25-26, the compensation)
    a_gov   = governor(a_nom):  |a_gov - theta + delta_hat| <= (1 - margin) a_max - reserve
    tau     = M_hat(q) (a_gov - theta) + C_hat(q, v) v + g_hat(q),  clipped to +-tau_max
    Theta_i' = Gamma_i zeta(e_i, e'_i) sigma_i,  b_i' = Gamma_i sigma_i,  both projected
    sigma_i = clip(s~_i, +-learn_limit Phi) + T_p (delta_hat_i - theta_i)
    p' = -Gamma_p Y(q, v, a_gov - theta)^T sigma  (model_adaptation: a fuzzy model's own law)

``theta`` estimates, in joint-acceleration units, what the model misses (``M^-1`` times the
unmodelled torques); subtracting it makes the plant's real acceleration approach ``a_gov``.
The governor therefore limits the sliding law's acceleration *before* the compensation: that
is the acceleration the joints will actually perform once the uncertainty is compensated,
while the compensation itself may need more model acceleration than a_max (holding an
unknown 12 kg box needs it).

Three additions to the paper's law make that bound hold on the executed acceleration, not
only on a_nom (docs/paper-mapping.md gives the measurements and the stability argument):

- **A constant basis** ``b_i`` beside the fuzzy rules (``compensator_bias``). The rules live
  on the error (e, e'), so a load that depends on the configuration (the box's weight) is
  learned by the rules of the error cell the joint happens to be in; when the error moves to
  another cell, theta collapses and the joint drops. The constant basis carries the load in
  every cell.
- **An observer-fed governor.** A disturbance observer (:mod:`dualarm.control.observer`)
  estimates ``delta``, the executed acceleration beyond the commanded ``a_gov - theta``, from
  the measured velocity. The governor bounds the predicted executed acceleration
  ``a_gov - theta + delta_hat`` (where theta is right, ``delta_hat = theta`` and this is the
  paper's bound on a_gov); ``margin`` (a fraction of a_max) and ``reserve`` (an absolute
  amount, for the observer's noise) keep room for what the prediction misses. A joint with
  observer bandwidth 0 keeps the plain bound on a_gov.
- **Composite adaptation** (Slotine and Li's term): the observer's measured uncertainty
  teaches theta too, through the prediction error ``delta_hat - theta`` weighted by
  ``T_p = prediction_weight_s``; it is not distorted by the governor, as s is.

Adaptation is frozen on joints whose torque saturated in that step, and frozen or hedged
(``limited_adaptation``, ``s~ = s - xi``) on joints the governor held back, since their s then
grows for a reason no estimate can fix. With every addition off (the defaults) the law is the
paper's as first implemented here.

With ``model_adaptation`` on, a fuzzy model (``M_hat``, ``C_hat``, ``g_hat`` a
:class:`~dualarm.fuzzy.FuzzyDynamics`) adapts its own parameters ``p`` online on the same
learning signal (paper section 3 (1); :mod:`dualarm.control.model_adaptation`).

Here ``q``, ``v`` are the measured state, ``q_d``, ``v_d``, ``a_d`` the reference, Phi the
boundary layer [rad/s] and ``M_hat``, ``C_hat``, ``g_hat`` the controller's model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.control.base import ControlInfo, DynamicsModel, SearchRange, per_joint
from dualarm.control.compensation import AdaptiveFuzzyCompensator
from dualarm.control.governor import GOVERNOR_MODES, AccelerationGovernor
from dualarm.control.model_adaptation import ModelAdaptation, check_model_adaptation
from dualarm.control.observer import AccelerationObserver
from dualarm.control.sliding_mode import ScaledSwitch, SlidingMode, SlidingModeParams
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel

__all__ = ["Composite", "CompositeParams"]

#: Below this |xi_i| [rad/s] on every joint the hedge is over (xi stops being integrated).
_XI_TOL = 1e-12


@dataclass(frozen=True)
class CompositeParams(SlidingModeParams):
    """The sliding-mode parameters plus compensation, governor and model.

    Attributes:
        gamma: adaptation gain Gamma_i [1/s^2] per unit of (rad/s) sliding variable.
        rho: projection radius of each Theta_i [rad/s^2]; bounds |theta_i|. "auto":
            ``tau_max_i / M_ii`` at the robot's ready (else home) pose, the largest
            acceleration-equivalent disturbance the joint's torque could fight.
        sigma: sigma-modification leak (0: projection only).
        e_range: error span of the fuzzy grid [rad]; de_range: error-rate span [rad/s].
        n_sets: memberships per input (n_sets^2 rules per joint; 5 gives 25).
        compensation: turn the adaptive fuzzy compensation on or off.
        governor: "clip", "scale" or "off".
        freeze_when_limited: stop adapting joints whose torque hit tau_max.
        limited_adaptation: what adaptation does on joints the governor holds back:
            "freeze" (stop adapting them) or "hedge" (adapt on s minus the part of s the
            governor caused).
        model_adaptation: adapt the parameters of a fuzzy model (``model="fuzzy"``) online
            with the paper's adaptive law (:mod:`dualarm.control.model_adaptation`); needs a
            FuzzyDynamics model and ``compensation``.
        model_gain_g: its gain on the ``g_hat`` parameters in acceleration units [1/s^2]
            (times each joint's inertia), >= 0.
        model_gain_m: its gain on the ``M_hat`` (hence ``C_hat``) parameters
            [kg m^2 s^2/rad^2], >= 0.
        model_radius_g: projection radius of the ``g_hat`` parameters around the offline fit
            [N m], > 0 (inf: none).
        model_radius_m: projection radius of the ``M_hat`` parameters [kg m^2], > 0; keep it
            small, a large one can make ``M_hat`` indefinite.
        learn_limit: the adaptation sees s clipped to +-learn_limit * Phi (Phi the boundary
            layer), so a large start-up
            or reaching error (which says nothing about the uncertainty) cannot teach the
            compensator a bias; inf turns it off.
        observer_bandwidth: bandwidth of the governor's disturbance observer [rad/s], one
            or per joint, each in [0, 1 / dt); 0 leaves a joint unobserved (all 0: off).
        governor_margin: fraction of a_max the governor keeps free, one or per joint, in
            [0, 1).
        governor_reserve: what the governor keeps free besides, [rad/s^2] >= 0, one or per
            joint (for the observer's noise: it is absolute, the same on every joint).
        compensator_bias: add the constant basis b_i to the fuzzy rules.
        prediction_weight_s: T_p [s] >= 0, the weight of the observer's prediction error in
            the adaptation (0: off; needs the observer).

    Search space (``dualarm tune``): the sliding mode's ``lam``, ``k``, ``boundary_layer``
    and the compensation's adaptation gain ``gamma``; the governor's per-joint settings stay
    as the gains file gives them.
    """

    SEARCH_SPACE: ClassVar[dict[str, SearchRange]] = {
        **SlidingModeParams.SEARCH_SPACE,
        "gamma": SearchRange(300.0, 30000.0, log=True),
    }

    gamma: float | ArrayLike = 5000.0
    rho: float | ArrayLike | str = "auto"
    sigma: float = 0.0
    e_range: float = 0.1
    de_range: float = 1.0
    n_sets: int = 5
    compensation: bool = True
    governor: str = "clip"
    freeze_when_limited: bool = True
    learn_limit: float = 1.0
    limited_adaptation: str = "hedge"
    observer_bandwidth: float | ArrayLike = 0.0
    governor_margin: float | ArrayLike = 0.0
    compensator_bias: bool = False
    prediction_weight_s: float = 0.0
    governor_reserve: float | ArrayLike = 0.0
    model_adaptation: bool = False
    model_gain_g: float = 1000.0
    model_gain_m: float = 0.05
    model_radius_g: float = 150.0
    model_radius_m: float = 0.5

    def __post_init__(self) -> None:
        super().__post_init__()
        check_model_adaptation(
            self.model_adaptation,
            (self.model_gain_g, self.model_gain_m),
            (self.model_radius_g, self.model_radius_m),
            self.compensation,
        )
        if self.governor not in (*GOVERNOR_MODES, "off"):
            raise ConfigError(
                f"governor must be one of {', '.join((*GOVERNOR_MODES, 'off'))}; "
                f"got {self.governor!r}"
            )
        for key in ("e_range", "de_range"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"{key} must be > 0, got {value!r}")
        if not (isinstance(self.n_sets, int) and self.n_sets >= 2):
            raise ConfigError(f"n_sets must be an integer >= 2, got {self.n_sets!r}")
        if self.limited_adaptation not in ("freeze", "hedge"):
            raise ConfigError(
                f"limited_adaptation must be one of freeze, hedge; got {self.limited_adaptation!r}"
            )
        if not (self.learn_limit > 0):
            raise ConfigError(f"learn_limit must be > 0 (inf: off), got {self.learn_limit!r}")
        if not (np.isfinite(self.sigma) and self.sigma >= 0):
            raise ConfigError(f"sigma must be >= 0, got {self.sigma!r}")
        if not (np.isfinite(self.prediction_weight_s) and self.prediction_weight_s >= 0):
            raise ConfigError(
                f"prediction_weight_s must be >= 0 [s] (0: off), got {self.prediction_weight_s!r}"
            )
        if not isinstance(self.compensator_bias, (bool, np.bool_)):
            raise ConfigError(
                f"compensator_bias must be true or false, got {self.compensator_bias!r}"
            )


class Composite(SlidingMode):
    """Sliding mode + adaptive fuzzy compensation + acceleration governor (the paper's method).

    See the module docstring for the control law. ``info.accel_limited`` marks the joints the
    governor held back in the last step; :attr:`theta_hat` is the last step's compensation and
    :attr:`a_gov` its governed acceleration [rad/s^2] (read them, do not change them).
    """

    name = "composite"
    Params = CompositeParams

    def __init__(
        self,
        robot: RobotModel,
        dt: float,
        model: DynamicsModel | None,
        params: CompositeParams,
    ) -> None:
        super().__init__(robot, dt, model, params)
        assert model is not None  # SlidingMode rejects None
        nv = robot.nv
        rho: float | ArrayLike
        if isinstance(params.rho, str):
            if params.rho != "auto":
                raise ConfigError(
                    f"rho must be a number, per-joint numbers or 'auto'; got {params.rho!r}"
                )
            pose = robot.poses.get("ready", robot.poses["home"])
            rho = np.asarray(robot.limits.tau_max) / np.diag(model.mass_matrix(pose))
        else:
            rho = params.rho
        self.compensator = AdaptiveFuzzyCompensator(
            nv,
            e_range=params.e_range,
            de_range=params.de_range,
            n_sets=params.n_sets,
            gamma=per_joint(params.gamma, "gamma", nv, allow_zero=True),
            rho=per_joint(rho, "rho", nv),
            sigma=params.sigma,
            bias=params.compensator_bias,
        )
        self.use_compensation = bool(params.compensation)
        bandwidth = per_joint(params.observer_bandwidth, "observer_bandwidth", nv, allow_zero=True)
        observed = params.governor != "off" and bool(np.any(bandwidth > 0))
        # the reserve is for the observer's noise: without an observer there is none to keep
        reserve = per_joint(params.governor_reserve, "governor_reserve", nv, allow_zero=True)
        self.governor = (
            None
            if params.governor == "off"
            else AccelerationGovernor(
                robot.limits.a_max,
                params.governor,
                per_joint(params.governor_margin, "governor_margin", nv, allow_zero=True),
                reserve if observed else 0.0,
            )
        )
        self.observer = AccelerationObserver(nv, bandwidth, dt) if observed else None
        self._prediction_weight = float(params.prediction_weight_s)
        # joints without an observer keep the plain bound (their offset is 0); None: all observed
        unobserved = None if self.observer is None else ~self.observer.observed
        self._unobserved = unobserved if unobserved is not None and unobserved.any() else None
        self._prediction_error_gain = self._prediction_weight * (
            np.zeros(nv) if self.observer is None else self.observer.observed.astype(float)
        )
        self.freeze_when_limited = bool(params.freeze_when_limited)
        self.limited_adaptation = params.limited_adaptation
        self._hedge = params.limited_adaptation == "hedge"
        self._learn_limit = params.learn_limit
        # With the saturation switch, K sat(s / Phi) = min(max(s K / Phi, -K), K) and the
        # compensator's input clip are one min/max pass over the rows of a work array:
        # (K/Phi s, K/Phi (s - xi), e, e') between (-K, -K, lo) and (K, K, hi).
        self._fused_clip = self.switching == "sat" and self.use_compensation
        if self._fused_clip:
            self._work = np.empty((4, nv))
            self._switch_rows = self._work[0:2]
            self._errors = self._work[2:4]  # the error rows live in the work array
            self._e_row, self._de_row = self._errors
            lo, hi = self.compensator.input_bounds
            self._work_lo = np.vstack((-self.k, -self.k, lo.T))
            self._work_hi = np.vstack((self.k, self.k, hi.T))
        self._use_boundary_layer(self.boundary_layer)
        # every joint adapts unless a torque saturates (freeze_when_limited) or the governor
        # holds joints back with limited_adaptation = "freeze"
        self._all_adapt = self._hedge and not self.freeze_when_limited
        self._xi_rows = np.zeros((2, nv))
        self._xi_active: bool | None = False  # None: not yet evaluated since xi last changed
        self._xi_tol = np.full(nv, _XI_TOL)
        self._dt_rows = np.full(nv, self.control_dt_s)
        self.theta_hat = np.zeros(nv)
        self.a_gov = np.zeros(nv)
        self.model_adaptation = (
            ModelAdaptation(
                model,
                self.control_dt_s,
                params.model_gain_g,
                params.model_gain_m,
                params.model_radius_g,
                params.model_radius_m,
            )
            if params.model_adaptation
            else None
        )

    def _use_boundary_layer(self, phi: NDArray[np.float64]) -> None:
        super()._use_boundary_layer(phi)
        self._s_learn_max = self._learn_limit * phi  # the adaptation's clip of s
        self._s_learn_min = -self._s_learn_max
        # hedging evaluates K sw(s) and K sw(s - xi) in one pass on the rows s - (0, xi)
        # (super-twisting: its k1 |s|^(1/2) sign(s) - w, on both rows)
        self._k_switch_rows = self.twisting or ScaledSwitch(self.switching, self.k, phi, rows=2)
        if self._fused_clip:
            self._k_over_phi_rows = np.tile(self.k / phi, (2, 1))

    def _reset(self) -> None:
        super()._reset()
        if self.observer is not None:
            self.observer.reset()
        if self.model_adaptation is not None:
            self.model_adaptation.reset()
        self.compensator.reset()
        self.theta_hat = np.zeros(self.nv)
        self.a_gov = np.zeros(self.nv)
        self._xi_rows = np.zeros((2, self.nv))
        self._xi_active = False

    @property
    def theta(self) -> NDArray[np.float64]:
        """The adapted fuzzy parameters, shape (nv, n_rules)."""
        return self.compensator.theta

    @property
    def xi(self) -> NDArray[np.float64]:
        """The hedge ``xi = s - s~`` [rad/s]: the part of s the governor caused, shape (nv,)."""
        return self._xi_rows[1]

    def _compute(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], ControlInfo]:
        s, r = self.surface.of_errors(self._errors_of(q, v, q_d, v_d))
        if self._fused_clip:
            # work rows K/Phi s, K/Phi (s - xi), e, e' (_errors_of wrote the error rows there)
            np.multiply(s - self._xi_rows, self._k_over_phi_rows, out=self._switch_rows)
            both = np.minimum(np.maximum(self._work, self._work_lo), self._work_hi)
            k_sw, errors = both[0:2], both[2:4]  # rows K sw(s), K sw(s - xi); clipped e, e'
        else:
            k_sw = self._k_switch_rows(s - self._xi_rows)  # rows K sw(s), K sw(s - xi)
            errors = self._errors
        a_ref = a_d - r  # the sliding law's acceleration before switching
        a_nom = a_ref - k_sw[0]
        compensator = self.compensator
        if self.use_compensation:
            theta_hat, w, total = compensator.estimate(errors.T, self._fused_clip)
            self.theta_hat = theta_hat
        observer = self.observer
        a_gov, limited, any_limited = self._governed(
            a_nom, v, theta_hat if self.use_compensation else None
        )
        self.a_gov = a_gov
        if not self.use_compensation:
            if observer is not None:
                observer.commanded(a_gov)
            return self._limited(self._torque(q, v, a_gov), s, limited)
        a_cmd = a_gov - theta_hat
        if observer is not None:
            observer.commanded(a_cmd)
        tau, info = self._limited(self._torque(q, v, a_cmd), s, limited)
        s = self._learning_signal(s, a_gov, a_ref, k_sw[1], any_limited, theta_hat)
        saturated = info.saturated
        if self._all_adapt or (self._hedge and not np.count_nonzero(saturated)):
            active = None  # the common case: every joint adapts
        else:
            active = self._adapting(limited, saturated)
        compensator.adapt(w, total, s, self.control_dt_s, active)
        if self.model_adaptation is not None:  # the fuzzy model's own law, on the same s
            self.model_adaptation.step(q, v, a_gov - theta_hat, s, active)
        return tau, info

    def _learning_signal(  # noqa: PLR0913 - the step's terms the hedge and the clip need
        self,
        s: NDArray[np.float64],
        a_gov: NDArray[np.float64],
        a_ref: NDArray[np.float64],
        k_sw_hedged: NDArray[np.float64],
        any_limited: bool,
        theta_hat: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """What the adaptation learns from: s hedged, clipped, plus the prediction error.

        ``k_sw_hedged`` is ``K sw(s - xi)``; the hedge's rate is formed only when it is active.
        """
        # the adaptation, on s hedged where the governor acted and clipped to the layer
        if self._hedge and (any_limited or self._xi_is_active()):
            # xi = s - s~, where s~ obeys the unconstrained sliding dynamics
            # s~' = -K sw(s~) + theta~; with s' = -K sw(s) + (a_gov - a_nom) + theta~:
            # xi' = (a_gov - a_nom) - K (sw(s) - sw(s - xi)) = a_gov - a_ref + K sw(s - xi),
            # as a_nom = a_ref - K sw(s)
            xi_rate = a_gov - a_ref
            xi_rate += k_sw_hedged
            xi_rate *= self._dt_rows  # an array: numpy's scalar operands cost more per call
            xi = self._xi_rows[1]
            xi += xi_rate
            self._xi_active = None
            s = s - xi
        # learn at most at the boundary layer's rate: a large s (a start-up error or a
        # reaching phase) says nothing about the uncertainty, and learning from it would leave
        # a bias behind
        s = np.minimum(np.maximum(s, self._s_learn_min), self._s_learn_max)
        observer = self.observer
        if observer is not None and self._prediction_weight > 0.0:
            # composite adaptation: the observer's measured uncertainty teaches theta too
            # (on observed joints; an unobserved joint's delta_hat is no measurement)
            s = s + self._prediction_error_gain * (observer.delta_hat - theta_hat)
        return s

    def _governed(
        self,
        a_nom: NDArray[np.float64],
        v: NDArray[np.float64],
        theta_hat: NDArray[np.float64] | None,
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], bool]:
        """The governor's ``(a_gov, limited, any_limited)`` (the law as is without one)."""
        governor, observer = self.governor, self.observer
        if governor is None:
            return a_nom, self._not_limited, False
        if observer is None:
            return governor.apply(a_nom)
        # the executed acceleration predicted beyond a_gov: delta_hat - theta
        delta_hat = observer.estimate(v)
        offset = delta_hat - theta_hat if theta_hat is not None else delta_hat.copy()
        if self._unobserved is not None:
            offset[self._unobserved] = 0.0  # joints without an observer: the plain bound
        return governor.apply(a_nom, offset)

    def _adapting(
        self, accel_limited: NDArray[np.bool_], saturated: NDArray[np.bool_]
    ) -> NDArray[np.bool_] | None:
        """The joints allowed to adapt this step (None: all)."""
        active = ~saturated if self.freeze_when_limited and np.count_nonzero(saturated) else None
        if not self._hedge and np.count_nonzero(accel_limited):
            active = ~accel_limited if active is None else active & ~accel_limited
        return active

    def _xi_is_active(self) -> bool:
        """Whether any ``|xi_i|`` exceeds the hedge's tolerance (cached until xi changes)."""
        if self._xi_active is None:
            self._xi_active = bool(np.count_nonzero(np.abs(self._xi_rows[1]) > self._xi_tol))
        return self._xi_active
