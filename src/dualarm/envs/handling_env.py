"""``dualarm/Handling-v0``: the cooperative handling task as a Gymnasium environment.

A thin layer over :class:`~dualarm.sim.loop.Episode`: the scenario becomes an episode as in
:func:`dualarm.simulate` (:func:`~dualarm.run.prepare_run`), and one agent step is
``action_repeat`` control steps of it with the action held. :meth:`HandlingEnv.reset` resets
the episode with the seed and runs the settle phase (the controller alone, as in every run).

Actions (``action=``):

- ``"residual"`` (default): u in [-1, 1]^nv, a residual joint acceleration on top of the
  controller's, scaled to the headroom left to its acceleration bound
  (:class:`~dualarm.control.residual.ResidualAcceleration`): the commanded acceleration plus
  the residual stays within the bound (<= a_max) on every joint at every control step. For
  composite, smc and computed_torque.
- ``"gains"``: u in [-1, 1]^2 schedules the composite's adaptation gain and boundary layer
  (:class:`~dualarm.control.gain_schedule.ScheduledComposite`):
  ``Gamma = Gamma0 gain_range^u0``, ``Phi = Phi0 gain_range^u1``, for the composite only.

Observation: :mod:`dualarm.envs.observation`; reward: :mod:`dualarm.envs.reward`. The episode
terminates on a safety stop (``stop_on_safety``: an executed acceleration beyond the safety
ratio, a long torque saturation, a grip force over its limit) and is truncated at its end.
With a zero action the plant runs bit for bit as the plain run of the same scenario and seed.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from dualarm.control.base import Controller
from dualarm.control.composite import Composite
from dualarm.control.gain_schedule import ScheduledComposite
from dualarm.control.residual import RESIDUAL_CONTROLLERS, ResidualAcceleration
from dualarm.dynamics import Dynamics
from dualarm.envs.observation import (
    OBSERVATION_LIMIT,
    ObservationScales,
    observation_size,
    observation_slices,
    rotation_vector,
)
from dualarm.envs.reward import RewardTerms, RewardWeights
from dualarm.errors import ConfigError
from dualarm.run import prepare_run
from dualarm.scenario import Scenario, load_scenario
from dualarm.sim.hooks import Step
from dualarm.sim.loop import Episode
from dualarm.tasks.base import HeldObject, Task

__all__ = ["ACTIONS", "HandlingEnv"]

ACTIONS = ("residual", "gains")
"""What an action may set: a residual acceleration, or the composite's adaptive-law gains."""

_SEED_LIMIT = 2**31  # episode seeds drawn from the env's generator are in [0, 2**31)


def _scenario(scenario: Scenario | str | Path, overrides: Mapping[str, Any] | None) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario.with_overrides(dict(overrides)) if overrides else scenario
    return load_scenario(scenario, overrides=overrides)


def _count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ConfigError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


class HandlingEnv(gymnasium.Env[NDArray[np.float32], NDArray[np.float32]]):
    """The handling task with a controller in the loop and an agent on top (module docstring).

    Args:
        scenario: a :class:`Scenario`, a shipped scenario name or a TOML path (a handling
            task).
        controller: the registered controller the agent works with.
        action: "residual" or "gains" (:data:`ACTIONS`).
        overrides: scenario overrides (dotted keys), e.g. ``{"timing.settle_s": 0.5}``.
        model: the controller's dynamics, "nominal" or "fuzzy" (as :func:`dualarm.simulate`).
        controller_params: parameters on top of the scenario's for the controller.
        action_repeat: control steps per agent step, >= 1 (10: a 100 Hz agent at 1 kHz).
        duration_s: how long an episode records [s] (None: the whole reference).
        residual_scale: f in (0, 1]: the fraction of the headroom an action of +-1 reaches.
        gain_range: the factor an action of +-1 multiplies or divides a gain by, > 1.
        reward_weights: the reward's weights and scales by name
            (:class:`~dualarm.envs.reward.RewardWeights`).
        stop_on_safety: end (terminate) the episode at the first safety event.
        render_mode: only None (the environment does not render).

    Raises:
        ConfigError: an invalid argument (the message names it and the valid values), a
            scenario that is not a handling task, or a controller the action does not fit.
    """

    metadata: dict[str, Any] = {  # gymnasium's class attribute
        "render_modes": [],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(  # noqa: PLR0913 - the environment's documented keywords
        self,
        scenario: Scenario | str | Path = "paper-fast-nominal",
        controller: str = "composite",
        action: str = "residual",
        overrides: Mapping[str, Any] | None = None,
        model: str = "nominal",
        controller_params: Mapping[str, Any] | None = None,
        action_repeat: int = 10,
        duration_s: float | None = None,
        residual_scale: float = 1.0,
        gain_range: float = 10.0,
        reward_weights: Mapping[str, float] | None = None,
        stop_on_safety: bool = True,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None:
            raise ConfigError(f"render_mode must be None (no rendering), got {render_mode!r}")
        if action not in ACTIONS:
            raise ConfigError(f"unknown action {action!r}; valid: {', '.join(ACTIONS)}")
        if not (
            isinstance(gain_range, (int, float)) and np.isfinite(gain_range) and gain_range > 1.0
        ):
            raise ConfigError(f"gain_range must be a number > 1, got {gain_range!r}")
        self.render_mode = None
        self.action_mode = action
        self.action_repeat = _count("action_repeat", action_repeat)
        self.gain_range = float(gain_range)
        self.reward_weights = RewardWeights.from_mapping(reward_weights)
        self.scales = ObservationScales()
        scn = _scenario(scenario, overrides)
        setup = prepare_run(
            scn, controller, 0, controller_params, stop_on_safety=bool(stop_on_safety), model=model
        )
        held = setup.task.held_object()
        if held is None:
            raise ConfigError(
                f"dualarm/Handling-v0 needs a task that carries an object; {scn.name!r} has a "
                f"{setup.task.kind!r} task, which carries none"
            )
        self.scenario = scn
        self.task: Task = setup.task
        self.held: HeldObject = held
        self.controller: Controller = self._agent_controller(
            setup.controller, controller, action, residual_scale
        )
        self._residual: ResidualAcceleration | None = (
            self.controller if isinstance(self.controller, ResidualAcceleration) else None
        )
        base = setup.episode
        self.episode: Episode = Episode(
            base.plant,
            self.controller,
            base.task,
            base.sensor,
            base.timing,
            base.safety,
            duration_s=duration_s,
        )
        robot = self.task.robot
        nv = robot.nv
        self.nv = nv
        self._law: Controller = (
            self.controller.inner
            if isinstance(self.controller, ResidualAcceleration)
            else self.controller
        )
        n_act = nv if action == "residual" else 2
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        n_obs = observation_size(nv)
        self._n_obs: int = n_obs
        self.observation_space = spaces.Box(
            -OBSERVATION_LIMIT, OBSERVATION_LIMIT, shape=(n_obs,), dtype=np.float32
        )
        self.slices: Mapping[str, slice] = observation_slices(nv)
        self._kin: Dynamics = Dynamics(robot)
        grasp_inv = np.linalg.inv(self.held.grasp["left"])
        self._grasp_inv: NDArray[np.float64] = grasp_inv.astype(np.float64)
        lim = robot.limits
        self._inv_v_max: NDArray[np.float64] = 1.0 / np.asarray(lim.v_max, dtype=float)
        self._inv_a_max: NDArray[np.float64] = 1.0 / np.asarray(lim.a_max, dtype=float)
        self._terms: RewardTerms = RewardTerms(
            self.reward_weights, np.asarray(lim.a_max, dtype=float), self.action_repeat
        )
        self._box_ref: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        self._last: Step | None = None
        self._needs_reset: bool = True

    @staticmethod
    def _agent_controller(law: Controller, name: str, action: str, scale: float) -> Controller:
        """The controller the episode runs: the law wrapped for the action."""
        if action == "residual":
            if name not in RESIDUAL_CONTROLLERS:
                raise ConfigError(
                    f"action 'residual' needs a controller with a commanded acceleration "
                    f"({', '.join(RESIDUAL_CONTROLLERS)}); got {name!r} (use one of those)"
                )
            return ResidualAcceleration(law, scale)
        if not isinstance(law, Composite):
            raise ConfigError(
                f"action 'gains' schedules the composite's adaptive law; got controller {name!r}"
                " (valid: composite)"
            )
        return ScheduledComposite.from_composite(law)

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset the episode and run its settle phase; ``seed`` is the run's seed.

        With ``seed`` the episode is the plain run's with that seed
        (``dualarm.simulate(..., seed=seed)``); without it, the seed is drawn from the
        environment's generator (seeded by the last seed given).

        Raises:
            ConfigError: ``options`` given (the environment takes none).
        """
        super().reset(seed=seed)
        if options:
            raise ConfigError(f"reset takes no options, got {sorted(options)}")
        run_seed = int(seed) if seed is not None else int(self.np_random.integers(_SEED_LIMIT))
        ep = self.episode
        ep.reset(run_seed)  # resets the controller: the gains and the residual's action too
        last = None
        while ep.k < 0:
            last = ep.step()
        self._last = last
        self._needs_reset = False
        return self._observation(), {"seed": run_seed, "t_s": 0.0}

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """``action_repeat`` control steps with the action held.

        Raises:
            ConfigError: the episode has ended or was never reset, or the action is not in
                the action space (finite, within [-1, 1], of the right shape).
        """
        if self._needs_reset:
            raise ConfigError("the episode has ended or was never started: call reset()")
        self._apply(action)
        ep, terms = self.episode, self._terms
        terms.clear()
        plant = ep.plant
        for _ in range(self.action_repeat):
            step = ep.step()
            self._last = step
            q, _, a = plant.joint_views()
            terms.add(q, ep.ref_record.q[step.k], a, step.channels)
            if ep.done:
                break
        terminated = ep.done and not ep.completed
        truncated = ep.completed
        self._needs_reset = ep.done
        means = terms.means()
        reward = terms.reward(means)
        info: dict[str, Any] = {"t_s": ep.last_t_s, "control_steps": terms.n, **means}
        if terminated:  # the agent steps the stop cut off are charged w_stop each
            cut = -(-(ep.n_steps - ep.k) // self.action_repeat)
            reward -= self.reward_weights.stop * cut
            info["steps_cut_off"] = cut
        if ep.safety_event is not None:
            info["safety_event"] = dict(ep.safety_event)
        return self._observation(), reward, terminated, truncated, info

    # ------------------------------------------------------------------ the parts
    def _apply(self, action: Any) -> None:
        """Hand the action to the controller (the residual, or the gains)."""
        u = np.asarray(action, dtype=np.float64)
        shape = self.action_space.shape
        if u.shape != shape or not np.all(np.isfinite(u)) or np.any(np.abs(u) > 1.0):
            raise ConfigError(
                f"action must be in the action space: shape {shape}, each entry in [-1, 1]; "
                f"got shape {u.shape}"
                + ("" if u.shape != shape else f", entries {np.round(u, 4).tolist()}")
            )
        if self._residual is not None:
            self._residual.set_action(u)
            return
        law = self.controller
        assert isinstance(law, ScheduledComposite)
        law.set_gains(
            gamma=law.base_gamma * self.gain_range ** u[0],
            boundary_layer=law.base_boundary_layer * self.gain_range ** u[1],
        )

    def box_reference_pose(self, q_ref: NDArray[np.float64]) -> NDArray[np.float64]:
        """4x4 world pose the reference configuration holds the box at (left grasp)."""
        pose: NDArray[np.float64] = self._kin.frame_pose(q_ref, "left") @ self._grasp_inv
        return pose

    def _box_reference(self, k: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(p_ref, R_ref^T)`` after ``k`` recorded steps (cached: the reference is fixed)."""
        cached = self._box_ref.get(k)
        if cached is None:
            ep = self.episode
            pose = self.box_reference_pose(ep.ref_record.q[k - 1] if k > 0 else ep.ref.q[0])
            cached = (pose[:3, 3].copy(), pose[:3, :3].T.copy())
            self._box_ref[k] = cached
        return cached

    def _observation(self) -> NDArray[np.float32]:
        """The observation after the last control step (see :mod:`dualarm.envs.observation`)."""
        ep, sc, sl = self.episode, self.scales, self.slices
        last = self._last
        i = 0 if last is None or last.k < 0 else last.k
        if last is None:  # no settle phase: the state the episode starts from
            q_m, v_m = ep.plant.q, ep.plant.v
        else:
            q_m, v_m = last.q_meas, last.v_meas
        obs = np.zeros(self._n_obs, dtype=np.float64)
        obs[sl["e"]] = (q_m - ep.ref.q[i]) / sc.error_rad
        obs[sl["de"]] = (v_m - ep.ref.v[i]) / sc.error_rate_rad_s
        obs[sl["v"]] = v_m * self._inv_v_max
        s = self._law.info.s
        if s is not None and last is not None:
            obs[sl["s"]] = s / sc.sliding_rad_s
        if isinstance(self._law, Composite) and last is not None:
            obs[sl["theta"]] = self._law.theta_hat * self._inv_a_max
        p_ref, rot_ref_t = self._box_reference(max(ep.k, 0))
        box = self.task.object_pose(ep.plant)
        if box is None:
            raise ConfigError(f"task {self.task.kind!r} carries an object but gives no pose of it")
        obs[sl["box_position"]] = (box[:3, 3] - p_ref) / sc.box_position_m
        obs[sl["box_rotation"]] = rotation_vector(rot_ref_t @ box[:3, :3]) / sc.box_rotation_rad
        obs[sl["time"]] = ep.last_t_s / (ep.n_steps * ep.control_dt_s)
        np.clip(obs, -OBSERVATION_LIMIT, OBSERVATION_LIMIT, out=obs)
        out: NDArray[np.float32] = obs.astype(np.float32)
        return out
