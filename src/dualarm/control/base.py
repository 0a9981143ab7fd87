"""The controller interface, parameter handling and torque limiting shared by every controller.

A controller is a function of state it does not own: each control period it reads the
measured state ``(t, q, v)`` and the reference ``(q_d, v_d, a_d)`` and returns joint torques.
It never sees the plant; what it knows of the robot is its model (a :class:`dualarm.Dynamics`,
possibly different from the plant). What the last call did (which joints saturated, which
the acceleration governor held back, the sliding variable) is its :attr:`Controller.info`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import types
import typing
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dualarm.dynamics import DynamicsModel, InverseDynamicsModel
from dualarm.errors import ConfigError
from dualarm.robot.model import RobotModel

__all__ = [
    "GROUP_NAMES",
    "ControlInfo",
    "Controller",
    "ControllerLayer",
    "ControllerParams",
    "DynamicsModel",
    "SearchRange",
    "check_group_names",
    "check_param_type",
    "per_group",
    "per_joint",
    "saturate",
    "torque_function",
]

_INPUT_NAMES = ("q", "v", "q_d", "v_d", "a_d")
_F8 = np.dtype(np.float64)

TorqueFunction = Callable[
    [NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]
]


GROUP_NAMES = ("carrier", "torso", "left", "right")
"""The joint groups a per-group gain may name (a robot has left and right, maybe the rest)."""


def check_group_names(table: Mapping[Any, Any], name: str) -> None:
    """Raise :class:`ConfigError` naming ``name`` if a key of ``table`` is no group name."""
    unknown = [str(k) for k in table if k not in GROUP_NAMES]
    if unknown:
        raise ConfigError(
            f"{name}: unknown group(s) {', '.join(map(repr, unknown))}; valid: "
            f"{', '.join(GROUP_NAMES)}"
        )


def per_group(value: Mapping[str, Any], name: str, robot: RobotModel) -> list[float]:
    """A per-group gain ``{group: number}`` as one value per joint, in the robot's order.

    Gains files give per-joint gains by group, so one file serves the robot with and without
    its carrier: every group the robot has must be given; a group it lacks (``carrier`` on a
    fixed base, ``torso`` on Baxter) is allowed and unused.

    Raises:
        ConfigError: a key that is no group name, a group of the robot left out, a value
            that is not a finite number, or joints in no group.
    """
    check_group_names(value, name)
    missing = [g for g in robot.groups if g not in value]
    if missing:
        raise ConfigError(
            f"{name}: robot {robot.name!r} has group(s) {', '.join(missing)} not given (its "
            f"groups: {', '.join(robot.groups)})"
        )
    out = [math.nan] * robot.nv
    for group, joints in robot.groups.items():
        given = value[group]
        if not _is_real(given) or not math.isfinite(float(given)):
            raise ConfigError(f"{name}.{group} must be a finite number, got {given!r}")
        for i in joints:
            out[i] = float(given)
    loose = [robot.joint_names[i] for i, x in enumerate(out) if math.isnan(x)]
    if loose:
        raise ConfigError(f"{name}: joints {', '.join(loose)} are in no group of {robot.name!r}")
    return out


def per_joint(
    value: float | ArrayLike, name: str, nv: int, positive: bool = True, allow_zero: bool = False
) -> NDArray[np.float64]:
    """Broadcast a scalar or per-joint gain to shape (nv,), validated.

    Raises:
        ConfigError: wrong length, NaN, or not > 0 (>= 0 with ``allow_zero``).
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(nv, float(arr))
    if arr.shape != (nv,):
        raise ConfigError(f"{name} must be a scalar or have length {nv}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()}")
    if positive:
        bad = arr < 0 if allow_zero else arr <= 0
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            bound = ">= 0" if allow_zero else "> 0"
            raise ConfigError(f"{name} must be {bound}; entry {i} is {arr[i]:g}")
    arr.setflags(write=False)
    return arr


def saturate(
    tau: NDArray[np.float64],
    tau_max: NDArray[np.float64],
    neg_tau_max: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The one definition of torque saturation: ``(tau limited to +-tau_max, saturated)``.

    A joint is saturated when limiting changed its torque (``|tau| > tau_max``; a NaN torque
    counts as saturated).

    Args:
        tau: unlimited joint torques [N m], shape (nv,).
        tau_max: per-joint limit [N m], > 0.
        neg_tau_max: ``-tau_max``, if the caller keeps it (the 1 kHz path need not negate).
    """
    lower = -tau_max if neg_tau_max is None else neg_tau_max
    limited = np.minimum(np.maximum(tau, lower), tau_max)
    return limited, limited != tau


@dataclasses.dataclass(frozen=True, init=False)
class ControlInfo:
    """What one :meth:`Controller.compute` call did (the simulation loop records it).

    Attributes:
        saturated: per joint, whether the torque was limited to +-tau_max, shape (nv,).
        accel_limited: per joint, whether the acceleration governor held back the acceleration
            the control law asked for, shape (nv,); all False for controllers without one.
        s: the sliding variable ``e' + Lambda e`` [rad/s] (plus any synchronisation coupling),
            shape (nv,), or None for a controller without one.
    """

    saturated: NDArray[np.bool_]
    accel_limited: NDArray[np.bool_]
    s: NDArray[np.float64] | None = None

    def __init__(
        self,
        saturated: NDArray[np.bool_],
        accel_limited: NDArray[np.bool_],
        s: NDArray[np.float64] | None = None,
    ) -> None:
        # one record per control step: fill the instance dict directly, which skips the
        # frozen dataclass's object.__setattr__ per field (half the construction time)
        fields = self.__dict__
        fields["saturated"] = saturated
        fields["accel_limited"] = accel_limited
        fields["s"] = s


def torque_function(model: DynamicsModel) -> TorqueFunction:
    """``(q, v, a) -> M(q) a + C(q, v) v + g(q)`` with the model's fastest path.

    Its :meth:`~dualarm.dynamics.InverseDynamicsModel.rnea` when it has one (Pinocchio's RNEA
    for :class:`dualarm.Dynamics`, the fused evaluation of a fuzzy model), else the product of
    the three matrices.
    """
    if isinstance(model, InverseDynamicsModel):
        return model.rnea

    def from_matrices(
        q: NDArray[np.float64], v: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        return model.mass_matrix(q) @ a + model.coriolis_matrix(q, v) @ v + model.gravity(q)

    return from_matrices


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _expected(members: tuple[Any, ...], array: bool, text: bool) -> str:
    """What a parameter of these union members accepts, in words."""
    words = []
    if bool in members:
        words.append("true or false")
    if int in members and float not in members and not array:
        words.append("a whole number")
    elif float in members or array:
        words.append("a finite number")
    if array:
        words.append("a list of numbers (one per joint), a table of numbers by group")
    if text:
        words.append("a string")
    if type(None) in members:
        words.append("None (automatic)")
    return ", ".join(words[:-1]) + " or " + words[-1] if len(words) > 1 else words[0]


def check_param_type(name: str, value: Any, hint: Any, default: Any = None) -> None:
    """Raise :class:`ConfigError` unless ``value`` is of a kind the type ``hint`` allows.

    Numbers must be real and not booleans (an ``int`` field takes whole numbers only), flags
    must be booleans, text must be a string; an ``ArrayLike`` gain takes a number or a list
    of numbers (text only where its default is text, e.g. ``rho = "auto"``). Ranges and
    lengths are checked where the controller is built.

    Args:
        name: the parameter as messages name it ("pid parameter kp").
        value: the given value.
        hint: the field's resolved type.
        default: the field's default.
    """
    union = typing.get_origin(hint) in (typing.Union, types.UnionType)
    members = typing.get_args(hint) if union else (hint,)
    array = any(getattr(m, "__module__", "").startswith("numpy") for m in members)
    text = isinstance(default, str) or (str in members and not array)
    expected = _expected(members, array, text)
    if value is None:
        ok = type(None) in members
    elif isinstance(value, (bool, np.bool_)):
        ok = bool in members
    elif isinstance(value, str):
        ok = text
    elif _is_real(value):
        whole = int in members and float not in members and not array
        ok = (float in members or int in members or array) and (
            not whole or float(value).is_integer()
        )
        ok = ok and (math.isfinite(float(value)) or float in members or array)
    elif array and isinstance(value, Mapping):  # per group: resolved on the robot
        ok = bool(value) and all(isinstance(k, str) and _is_real(v) for k, v in value.items())
    elif array and isinstance(value, (list, tuple, np.ndarray)):
        try:
            arr = np.asarray(value)
        except ValueError:  # ragged
            ok = False
        else:
            ok = arr.ndim == 1 and arr.size > 0 and arr.dtype.kind in "iuf"
    else:
        ok = False
    if not ok:
        raise ConfigError(f"{name} must be {expected}, got {value!r}")


class SearchRange(NamedTuple):
    """Where a tuner may search one scalar parameter: ``[low, high]``, optionally log-scaled.

    A per-joint parameter searched this way takes one value for every joint.

    Attributes:
        low: the smallest value, in the parameter's unit.
        high: the largest value, > low.
        log: sample on a log scale (needs low > 0).
    """

    low: float
    high: float
    log: bool = False


@dataclasses.dataclass(frozen=True)
class ControllerParams:
    """Base of every controller's parameter dataclass (fields are the valid keywords).

    ``SEARCH_SPACE`` declares, per tunable parameter, the range a tuner searches
    (:class:`SearchRange`); ``dualarm tune`` reads it, so a controller's tunable parameters
    and their ranges live with the controller, not in the tuner. ``SEARCH_ON_REQUEST``
    declares ranges of parameters searched only when a study names them (``--params``): ones
    that act only in some configuration (super-twisting's gains, with that switching law).
    """

    SEARCH_SPACE: ClassVar[Mapping[str, SearchRange]] = {}
    SEARCH_ON_REQUEST: ClassVar[Mapping[str, SearchRange]] = {}

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The valid parameter names."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_kwargs(cls, controller: str, **kwargs: Any) -> ControllerParams:
        """Build from keywords, rejecting unknown ones with the list of valid names.

        The parameters' own checks (``__post_init__``, with their ranges) run first; then
        every value is checked against its field's type (:func:`check_param_type`), so a gain
        given as text or a table is a :class:`ConfigError` naming the parameter, not a
        ``ValueError`` later or a value silently kept.
        """
        valid = cls.field_names()
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise ConfigError(
                f"unknown parameter(s) {', '.join(map(repr, unknown))} for controller "
                f"{controller!r}; valid: {', '.join(valid)}"
            )
        hints = typing.get_type_hints(cls)
        defaults = {f.name: f.default for f in dataclasses.fields(cls)}

        def check_types() -> None:
            for key, value in kwargs.items():
                check_param_type(f"{controller} parameter {key}", value, hints[key], defaults[key])

        try:
            params = cls(**kwargs)
        except ConfigError:
            raise
        except (TypeError, ValueError, ArithmeticError) as exc:  # a check met a wrong type
            check_types()
            raise ConfigError(f"invalid parameters for controller {controller!r}: {exc}") from None
        check_types()
        return params

    @classmethod
    def search_space(cls, on_request: bool = False) -> dict[str, SearchRange]:
        """The declared search space, checked: known fields, ``low < high``, log needs low > 0.

        ``on_request`` adds the ``SEARCH_ON_REQUEST`` ranges (what a study may name).

        Raises:
            ConfigError: a declared name is not a field, or a range is malformed.
        """
        valid = cls.field_names()
        out = {}
        declared = {**cls.SEARCH_SPACE, **(cls.SEARCH_ON_REQUEST if on_request else {})}
        for name, spec in declared.items():
            rng = SearchRange(*spec)
            if name not in valid:
                raise ConfigError(
                    f"{cls.__name__}.SEARCH_SPACE names {name!r}, which is not a parameter; "
                    f"valid: {', '.join(valid)}"
                )
            ok = math.isfinite(rng.low) and math.isfinite(rng.high) and rng.low < rng.high
            if not ok or (rng.log and rng.low <= 0):
                raise ConfigError(
                    f"{cls.__name__}.SEARCH_SPACE[{name!r}] = {tuple(rng)} must have finite "
                    "low < high (and low > 0 on a log scale)"
                )
            out[name] = rng
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form (arrays as lists), for logs and reports."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out


class Controller(ABC):
    """Base class: ``tau = compute(t, q, v, q_d, v_d, a_d)``, limited to +-tau_max.

    Args:
        robot: the robot (its limits bound the torques).
        dt: control period [s], > 0 (the documented public keyword; stored as
            :attr:`control_dt_s`).
        model: the dynamics the controller believes in (may differ from the plant).
        params: the controller's parameter dataclass.

    Attributes:
        control_dt_s: the control period [s].
        info: the :class:`ControlInfo` of the last :meth:`compute` call (after construction
            or :meth:`reset`: nothing saturated or limited, no sliding variable).

    Writing a subclass:

    * ``__init__`` may set the subclass's own state before or after calling
      ``super().__init__``: the base constructor never calls a subclass method. It must leave
      the controller in its reset state; :meth:`_reset` restores that state (and only
      :meth:`reset` calls it).
    * :meth:`_compute` gets the validated measured state and reference as finite float arrays
      of shape (nv,) (the caller's own arrays when they already are such: never write to
      them) and returns ``self._limited(tau, ...)``: the torques limited to +-tau_max and the
      step's :class:`ControlInfo`, both from :func:`saturate`.
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type[ControllerParams]] = ControllerParams

    def __init__(
        self,
        robot: RobotModel,
        dt: float,
        model: DynamicsModel | None,
        params: ControllerParams,
    ) -> None:
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt must be a finite control period > 0 [s], got {dt!r}")
        self.robot = robot
        self.nv = robot.nv
        self.control_dt_s = float(dt)
        self.model = model
        self.params = params
        self.tau_max = np.array(robot.limits.tau_max)
        self._neg_tau_max = -self.tau_max
        self.a_max = np.array(robot.limits.a_max)
        self._shape = (self.nv,)
        self._not_limited = np.zeros(self.nv, dtype=bool)
        self._not_limited.setflags(write=False)
        self.info = self._initial_info()

    def _initial_info(self) -> ControlInfo:
        return ControlInfo(self._not_limited, self._not_limited, None)

    @property
    def saturated(self) -> NDArray[np.bool_]:
        """Per joint, whether the last torque was limited (``info.saturated``), read-only."""
        return self.info.saturated

    def reset(self) -> None:
        """Restore the initial internal state (integrators, adapted parameters, filters)."""
        self.info = self._initial_info()
        self._reset()

    def _reset(self) -> None:  # noqa: B027 - optional hook
        """Restore a subclass's own state to what its ``__init__`` left."""

    def compute(
        self,
        t: float,
        q: ArrayLike,
        v: ArrayLike,
        q_d: ArrayLike,
        v_d: ArrayLike,
        a_d: ArrayLike,
    ) -> NDArray[np.float64]:
        """Joint torques [N m] for the measured state and the reference at time t [s].

        Args:
            t: time [s] (no controller's law depends on it explicitly).
            q: measured joint positions [rad], shape (nv,).
            v: measured joint velocities [rad/s], shape (nv,).
            q_d: reference positions [rad], shape (nv,).
            v_d: reference velocities [rad/s], shape (nv,).
            a_d: reference accelerations [rad/s^2], shape (nv,).

        Raises:
            ConfigError: an input has the wrong shape or is not finite.
        """
        if not self._plain_finite(q, v, q_d, v_d, a_d):
            q, v, q_d, v_d, a_d = self._validated(q, v, q_d, v_d, a_d)
        tau, self.info = self._compute(q, v, q_d, v_d, a_d)  # type: ignore[arg-type]
        return tau

    def _plain_finite(self, q: Any, v: Any, q_d: Any, v_d: Any, a_d: Any) -> bool:
        """Whether the inputs are finite float arrays of shape (nv,), used as they are.

        The 1 kHz check: no copies, and three dot products instead of a scan of every entry
        (a dot product is not finite when a factor has a non-finite entry; one that overflows
        only sends the inputs through :meth:`_validated`). Anything else (lists, integers, a
        wrong shape) goes through :meth:`_validated` too.
        """
        try:
            if not (q.dtype is v.dtype is q_d.dtype is v_d.dtype is a_d.dtype is _F8):
                return False
            if not (q.shape == v.shape == q_d.shape == v_d.shape == a_d.shape == self._shape):
                return False
            return math.isfinite(q.dot(v) + q_d.dot(v_d) + a_d.dot(a_d))
        except (AttributeError, RuntimeWarning):  # not arrays; an overflow raised as an error
            return False

    def _validated(self, *inputs: ArrayLike) -> NDArray[np.float64]:
        """The inputs as float rows of one array (5, nv), or ConfigError naming the bad one."""
        try:
            x = np.array(inputs, dtype=float)
        except (TypeError, ValueError):
            x = np.empty(0)
        if x.shape != (5, self.nv):
            for name, value in zip(_INPUT_NAMES, inputs):
                shape = np.shape(value)
                if shape != (self.nv,):
                    raise ConfigError(f"{name} must have shape ({self.nv},), got {shape}")
            raise ConfigError("q, v, q_d, v_d and a_d must be numeric arrays")
        if not np.isfinite(x).all():
            k, i = (int(j[0]) for j in np.nonzero(~np.isfinite(x)))
            raise ConfigError(f"{_INPUT_NAMES[k]} must be finite; entry {i} is {x[k, i]}")
        return x

    @abstractmethod
    def _compute(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], ControlInfo]:
        """Limited torques and the step's record, from :meth:`_limited`.

        Args:
            q: measured joint positions [rad], validated, shape (nv,).
            v: measured joint velocities [rad/s].
            q_d: reference positions [rad].
            v_d: reference velocities [rad/s].
            a_d: reference accelerations [rad/s^2].
        """

    def _limited(
        self,
        tau: NDArray[np.float64],
        s: NDArray[np.float64] | None = None,
        accel_limited: NDArray[np.bool_] | None = None,
    ) -> tuple[NDArray[np.float64], ControlInfo]:
        """``tau`` limited to +-tau_max (:func:`saturate`) and the step's :class:`ControlInfo`.

        Args:
            tau: the control law's torques [N m], shape (nv,).
            s: the sliding variable [rad/s], if the controller has one (a fresh array).
            accel_limited: joints the acceleration governor held back (None: none).
        """
        out, saturated = saturate(tau, self.tau_max, self._neg_tau_max)
        limited = self._not_limited if accel_limited is None else accel_limited
        return out, ControlInfo(saturated, limited, s)

    def describe(self) -> dict[str, Any]:
        """Name, control period and parameters, for logs and reports."""
        return {
            "controller": self.name,
            "dt_s": self.control_dt_s,
            "params": self.params.to_dict(),
        }


class ControllerLayer(Controller):
    """A controller around another one (``inner``), which it calls with the step's time.

    :meth:`_compute` gets no time, so :meth:`compute` keeps it in :attr:`t_s` before the base
    class checks the inputs; a layer passes it on as ``inner.compute(self.t_s, ...)``.
    :meth:`reset` resets ``inner`` too (a subclass's ``_reset`` calls ``super()._reset()``).

    Args:
        inner: the controller the layer wraps (its robot, period and model are the layer's).
        params: the layer's parameters.

    Attributes:
        inner: the wrapped controller.
        t_s: the time of the last :meth:`compute` call [s] (0 after construction).
    """

    def __init__(self, inner: Controller, params: ControllerParams) -> None:
        super().__init__(inner.robot, inner.control_dt_s, inner.model, params)
        self.inner = inner
        self.t_s = 0.0

    def _reset(self) -> None:
        self.inner.reset()

    def compute(
        self,
        t: float,
        q: ArrayLike,
        v: ArrayLike,
        q_d: ArrayLike,
        v_d: ArrayLike,
        a_d: ArrayLike,
    ) -> NDArray[np.float64]:
        """Joint torques [N m] (see :meth:`Controller.compute`); ``t`` is kept in ``t_s``."""
        self.t_s = float(t)
        return super().compute(t, q, v, q_d, v_d, a_d)
