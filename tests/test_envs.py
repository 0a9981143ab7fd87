"""dualarm/Handling-v0: the Gymnasium contract, determinism, the residual's bound, the layer.

Every environment here runs a tiny handling task (the box lifted 1 cm from the pick pose in
0.3 s, after a 0.2 s settle) so that the whole file takes seconds.
"""

import functools

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dualarm as da
import dualarm.envs  # noqa: F401 - registers the environments
from dualarm.bench.simulation import tiny_run_overrides
from dualarm.control.gain_schedule import ScheduledComposite
from dualarm.control.registry import make_controller
from dualarm.control.residual import ResidualAcceleration
from dualarm.envs import HANDLING_ID, HandlingEnv, observation_size, observation_slices
from dualarm.errors import ConfigError

SCENARIO = "paper-fast-nominal"
TINY = {**tiny_run_overrides(SCENARIO), "timing.settle_s": 0.2}
KW = {"scenario": SCENARIO, "overrides": TINY, "action_repeat": 10}


def make(**kw):
    return gymnasium.make(HANDLING_ID, **{**KW, **kw})


def rollout(env, seed, actions):
    """(obs rows, rewards, terminated, truncated) of an episode driven by ``actions``."""
    obs, _ = env.reset(seed=seed)
    rows, rewards, flags = [obs], [], []
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        rows.append(obs)
        rewards.append(reward)
        flags.append((terminated, truncated))
        if terminated or truncated:
            break
    return np.array(rows), np.array(rewards), flags


def random_actions(n, size, seed=7, scale=1.0):
    rng = np.random.default_rng(seed)
    return (scale * rng.uniform(-1.0, 1.0, size=(n, size))).astype(np.float32)


# ---------------------------------------------------------------------------- registration
def test_import_registers_the_environment_with_its_contract():
    spec = gymnasium.spec(HANDLING_ID)
    assert spec.entry_point == "dualarm.envs.handling_env:HandlingEnv"
    env = make()
    assert isinstance(env.unwrapped, HandlingEnv)
    meta = env.unwrapped.metadata
    assert meta["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    nv = env.unwrapped.nv
    assert env.observation_space.shape == (observation_size(nv),) == (5 * nv + 7,)
    assert env.observation_space.dtype == np.float32
    assert env.action_space.shape == (nv,)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    sl = observation_slices(nv)
    assert [sl[k].stop - sl[k].start for k in sl] == [nv] * 5 + [3, 3, 1]
    env.close()


def test_check_env_passes_for_both_actions():
    for action in ("residual", "gains"):
        env = make(action=action)
        check_env(env.unwrapped)  # warnings are errors in this suite
        env.close()


# ---------------------------------------------------------------------------- determinism
def test_the_same_seed_gives_the_same_episode_bitwise():
    env_a, env_b = make(), make()
    actions = random_actions(40, env_a.action_space.shape[0], scale=0.3)
    obs_a, rew_a, flags_a = rollout(env_a, 3, actions)
    obs_b, rew_b, flags_b = rollout(env_b, 3, actions)
    obs_c, rew_c, _ = rollout(env_a, 3, actions)  # the same env again, after an episode
    assert len(rew_a) == 30 and flags_a[-1] == (False, True)  # 0.3 s at 100 Hz, truncated
    assert obs_a.tobytes() == obs_b.tobytes() == obs_c.tobytes()
    assert rew_a.tobytes() == rew_b.tobytes() == rew_c.tobytes()
    assert flags_a == flags_b
    # another seed draws other plant mass factors and noise: the episode differs
    obs_d, rew_d, _ = rollout(env_b, 4, actions)
    assert not np.array_equal(obs_d, obs_a) and not np.array_equal(rew_d, rew_a)
    env_a.close()
    env_b.close()


def test_a_zero_action_runs_the_plain_loop_bit_for_bit():
    """The environment is a thin layer: with u = 0 the plant is the plain run's, each step."""
    scn = da.load_scenario(SCENARIO, overrides=TINY)
    plain = da.simulate(scn, controller="composite", seed=5)
    for action in ("residual", "gains"):
        env = make(action=action)
        env.reset(seed=5)
        plant = env.unwrapped.episode.plant
        zero = np.zeros(env.action_space.shape, dtype=np.float32)
        for j in range(1, 31):
            _, reward, _, truncated, info = env.step(zero)
            row = 10 * j - 1
            assert plant.q.tobytes() == plain.q[row].tobytes(), (action, j)
            assert plant.v.tobytes() == plain.v[row].tobytes(), (action, j)
            # the reward's tracking term is the plain run's error, averaged over the step
            err = np.abs(plain.q[row - 9 : row + 1] - plain.q_ref[row - 9 : row + 1]).mean()
            assert info["tracking_error_mean_rad"] == pytest.approx(err, rel=1e-12)
        assert truncated
        env.close()


def test_reset_without_a_seed_draws_reproducibly_from_the_last_seed():
    env = make()
    env.reset(seed=11)
    seeds = [env.reset()[1]["seed"] for _ in range(3)]
    env.reset(seed=11)
    assert [env.reset()[1]["seed"] for _ in range(3)] == seeds
    assert len(set(seeds)) == 3
    env.close()


# ---------------------------------------------------------------------------- the residual
@pytest.mark.parametrize("controller", ["composite", "smc", "computed_torque"])
def test_the_residual_bound_holds_on_random_actions(controller):
    env = HandlingEnv(controller=controller, stop_on_safety=False, **KW)
    env.reset(seed=0)
    residual = env.controller
    assert isinstance(residual, ResidualAcceleration)
    bound = residual.bound
    a_max = np.asarray(env.task.robot.limits.a_max)
    assert np.all(bound <= a_max) and np.all(bound > 0)
    if controller == "composite":  # the governor's bound: (1 - margin) a_max - reserve
        assert np.array_equal(bound, residual.inner.governor.a_max)
    else:
        assert np.array_equal(bound, a_max)
    dyn = da.Dynamics(env.task.robot)
    rng = np.random.default_rng(1)
    ep = env.episode
    checked = 0
    while not ep.done:
        u = rng.uniform(-1.0, 1.0, env.nv)
        u[rng.random(env.nv) < 0.2] = rng.choice([-1.0, 1.0])  # the corners too
        residual.set_action(u)
        step = ep.step()
        a_c, a_res = residual.commanded_acceleration, residual.residual_acceleration
        total = a_c + a_res
        inside = np.abs(a_c) <= bound
        tol = 1e-9 * bound
        # the commanded acceleration plus the residual stays within the bound ...
        assert np.all(np.abs(total[inside]) <= bound[inside] + tol[inside])
        # ... and where the controller's own command is beyond it, only comes back
        assert np.all(np.abs(total) <= np.maximum(np.abs(a_c), bound) + tol)
        # u = +-1 reaches the bound exactly (scale 1)
        corner = (np.abs(u) == 1.0) & inside
        assert np.allclose(total[corner], np.sign(u[corner]) * bound[corner], rtol=1e-12)
        # the residual's sign is the action's
        assert np.all(a_res * u >= 0.0)
        if not (residual.info.saturated.any() or residual.inner.info.saturated.any()):
            # the torque added is M_hat(q) a_res on the controller's model
            added = step.tau - residual.inner_torque
            m = dyn.mass_matrix(step.q_meas)
            assert np.allclose(added, m @ a_res, rtol=1e-9, atol=1e-9)
            # and the final torque commands a_c + a_res on the model (smc, computed torque)
            if controller != "composite":
                i = max(step.k, 0)
                law = residual.inner
                q, v = step.q_meas, step.v_meas
                q_d, v_d, a_d = ep.ref.q[i], ep.ref.v[i], ep.ref.a[i]
                if controller == "smc":  # a_c is the sliding law's acceleration
                    a_law = law.nominal_acceleration(q, v, q_d, v_d, a_d)
                else:  # computed torque: a_d - kd e' - kp e
                    a_law = a_d - law.kd * (v - v_d) - law.kp * (q - q_d)
                assert np.allclose(a_c, a_law, rtol=1e-9, atol=1e-9)
                a_out = dyn.forward_dynamics(q, v, step.tau)
                assert np.allclose(a_out, total, rtol=1e-7, atol=1e-7)
            checked += 1
    assert checked > 200


def test_the_composite_commanded_acceleration_is_what_its_governor_bounds():
    """a_c = a_gov - theta + delta_hat: within the governor's bound, and its torque's."""
    env = HandlingEnv(controller="composite", stop_on_safety=False, **KW)
    env.reset(seed=0)
    residual, ep = env.controller, env.episode
    law = residual.inner
    dyn = da.Dynamics(env.task.robot)
    tiny = np.full(env.nv, 1e-12)  # a residual of 1e-12 of the headroom: a_c is computed
    limited = unsaturated = 0
    while not ep.done:
        residual.set_action(tiny)
        step = ep.step()
        a_c = residual.commanded_acceleration
        assert np.all(np.abs(a_c) <= residual.bound * (1 + 1e-12))
        offset = law.observer.delta_hat - law.theta_hat
        assert np.array_equal(a_c, law.a_gov + offset)  # every SDA10 joint is observed
        if not law.info.saturated.any():  # its torque is M_hat (a_gov - theta) + h_hat
            a_torque = dyn.forward_dynamics(step.q_meas, step.v_meas, residual.inner_torque)
            assert np.allclose(a_torque + law.theta_hat, law.a_gov, rtol=1e-8, atol=1e-8)
            unsaturated += 1
        limited += int(law.info.accel_limited.any())
    assert limited > 0 and unsaturated > 200  # the governor acted: the bound was met at its edge


def test_the_residual_is_told_to_the_composites_observer():
    """On a plant equal to the model, the observer sees no disturbance, residual and all."""
    scn = da.load_scenario(SCENARIO)
    robot = da.load_robot("sda10")
    law = make_controller("composite", robot, 0.001, **scn.controller_params("composite"))
    wrapped = ResidualAcceleration(law)
    dyn = da.Dynamics(robot)
    q_d = np.array(robot.poses["ready"])
    zero = np.zeros_like(q_d)
    q, v = q_d.copy(), zero.copy()
    wrapped.set_action(np.linspace(-0.6, 0.6, q.size))
    for k in range(30):
        tau = wrapped.compute(0.001 * k, q, v, q_d, zero, zero)
        assert not wrapped.info.saturated.any()
        # without add_commanded, delta_hat would be bandwidth * dt * a_res here (~0.1 rad/s^2)
        assert np.allclose(law.observer.delta_hat, 0.0, atol=1e-6), k
        assert np.abs(wrapped.residual_acceleration).max() > 0.1
        a = dyn.forward_dynamics(q, v, tau)  # the plant: the model, explicit Euler
        v = v + 0.001 * a
        q = q + 0.001 * v


# ---------------------------------------------------------------------------- the gains
@pytest.mark.parametrize("switching", ["sat", "tanh"])  # sat: the fused clip; tanh: not
def test_scheduled_gains_equal_a_composite_built_with_them(switching):
    robot = da.load_robot("sda10")
    params = {**da.load_scenario(SCENARIO).controller_params("composite"), "switching": switching}
    other = {**params, "gamma": 1234.5, "boundary_layer": 0.021}
    rng = np.random.default_rng(0)
    q0 = np.array(robot.poses["ready"])
    inputs = [
        (
            q0 + 0.02 * rng.standard_normal(q0.size),
            0.3 * rng.standard_normal(q0.size),
            q0,
            np.zeros_like(q0),
            rng.standard_normal(q0.size),
        )
        for _ in range(200)
    ]

    def run(ctrl):
        return np.array([ctrl.compute(0.001 * k, *x) for k, x in enumerate(inputs)]).tobytes()

    def composite(p):
        return make_controller("composite", robot, 0.001, **p)

    scheduled = ScheduledComposite.from_composite(composite(params))
    scheduled.set_gains(gamma=1234.5, boundary_layer=0.021)
    assert np.array_equal(scheduled.gamma, np.full(q0.size, 1234.5))
    assert run(scheduled) == run(composite(other))
    scheduled.reset()  # back to the constructed gains
    assert run(scheduled) == run(composite(params)) != run(composite(other))


def test_the_gains_action_sets_gamma_and_phi_on_a_log_scale():
    env = HandlingEnv(action="gains", gain_range=10.0, **KW)
    env.reset(seed=0)
    law = env.controller
    assert isinstance(law, ScheduledComposite)
    env.step(np.array([1.0, -0.5], dtype=np.float32))
    assert np.allclose(law.gamma, law.base_gamma * 10.0)
    assert np.allclose(law.boundary_layer, law.base_boundary_layer / np.sqrt(10.0))
    env.reset(seed=0)  # reset restores the constructed gains
    assert np.array_equal(law.gamma, law.base_gamma)
    assert np.array_equal(law.boundary_layer, law.base_boundary_layer)


# ---------------------------------------------------------------------------- episode ends
def test_a_safety_stop_terminates_and_the_end_truncates():
    # a 5 N grip limit: the lift's load (the 12 kg box) stops the episode part-way
    env = make(overrides={**TINY, "safety.grip_force_limit_n": 5.0})
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    n_steps = 0
    while n_steps < 30:
        _, reward, terminated, truncated, info = env.step(zero)
        n_steps += 1
        if terminated or truncated:
            break
    assert terminated and not truncated and n_steps < 30
    assert info["safety_event"]["reason"] == "grip_force"
    assert info["t_s"] == pytest.approx(info["safety_event"]["t"])
    # the agent steps the stop cut off are charged w_stop = 1 each, on top of the step's terms
    k = round(info["t_s"] / 0.001)  # control steps taken
    assert info["steps_cut_off"] == -(-(300 - k) // 10) >= 30 - n_steps
    terms = (
        info["tracking_error_mean_rad"] / 0.01
        + 10.0 * info["accel_excess"]
        + 0.1 * info["squeeze_abs_mean_n"] / 100.0
    )
    assert reward == pytest.approx(-terms - info["steps_cut_off"], rel=1e-12)
    with pytest.raises(ConfigError, match="reset"):
        env.step(zero)
    # without the stop the same episode runs to its end, truncated there
    env = make(overrides={**TINY, "safety.grip_force_limit_n": 5.0}, stop_on_safety=False)
    env.reset(seed=0)
    flags = [env.step(zero)[2:4] for _ in range(30)]
    assert flags[:-1] == [(False, False)] * 29 and flags[-1] == (False, True)
    env.close()


def test_the_reward_is_minus_its_weighted_terms():
    weights = {"tracking": 2.0, "accel_excess": 0.0, "squeeze": 0.5, "squeeze_n": 50.0}
    env = make(reward_weights=weights)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(env.action_space.shape))
    expected = -(
        2.0 * info["tracking_error_mean_rad"] / 0.01 + 0.5 * info["squeeze_abs_mean_n"] / 50.0
    )
    assert reward == pytest.approx(expected, rel=1e-12)
    assert info["tracking_error_mean_rad"] > 0 and info["squeeze_abs_mean_n"] > 0
    env.close()


# ---------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"controller": "pid"}, "commanded acceleration.*composite, smc, computed_torque"),
        ({"controller": "slotine_li"}, "commanded acceleration"),
        ({"action": "torque"}, "unknown action 'torque'; valid: residual, gains"),
        ({"action": "gains", "controller": "smc"}, "valid: composite"),
        ({"action_repeat": 0}, "action_repeat must be an integer >= 1, got 0"),
        ({"residual_scale": 1.5}, r"residual_scale must be in \(0, 1\]"),
        ({"gain_range": 1.0}, "gain_range must be a number > 1"),
        ({"reward_weights": {"speed": 1.0}}, "unknown reward weight.*'speed'.*valid: tracking"),
        ({"reward_weights": {"tracking": -1.0}}, "tracking must be >= 0"),
        ({"render_mode": "human"}, "render_mode must be None"),
        ({"scenario": "sda10-free-tracking", "overrides": None}, "needs a task that carries an"),
        ({"controller": "mpc"}, "unknown controller 'mpc'"),
    ],
)
def test_bad_arguments_raise_config_errors(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        HandlingEnv(**{**KW, **kwargs})


def test_bad_actions_raise_config_errors():
    env = HandlingEnv(**KW)
    with pytest.raises(ConfigError, match="call reset"):
        env.step(np.zeros(env.nv, dtype=np.float32))
    env.reset(seed=0)
    with pytest.raises(ConfigError, match=r"shape \(15,\).*got shape \(3,\)"):
        env.step(np.zeros(3, dtype=np.float32))
    bad = np.zeros(env.nv, dtype=np.float32)
    bad[4] = 1.5
    with pytest.raises(ConfigError, match=r"each entry in \[-1, 1\]"):
        env.step(bad)
    with pytest.raises(ConfigError, match="takes no options"):
        env.reset(seed=0, options={"x": 1})
    with pytest.raises(ConfigError, match="entry 2 is"):
        env.controller.set_action([0.0, 0.0, np.nan] + [0.0] * (env.nv - 3))


# ---------------------------------------------------------------------------- vector env
@pytest.mark.slow
def test_two_async_workers_give_the_results_of_one():
    # "module:id" makes a spawned worker import dualarm.envs (which registers the id) first
    fn = functools.partial(gymnasium.make, f"dualarm.envs:{HANDLING_ID}", **KW)
    n_steps = 36  # past the 30-step episode: the autoreset (next step) is compared too
    actions = random_actions(n_steps, 15, seed=3, scale=0.3)
    actions_b = random_actions(n_steps, 15, seed=4, scale=0.3)

    def run(envs, seeds, columns):
        obs, _ = envs.reset(seed=seeds)
        out = [obs]
        rewards, dones = [], []
        for k in range(n_steps):
            obs, rew, term, trunc, _ = envs.step(np.stack([c[k] for c in columns]))
            out.append(obs)
            rewards.append(rew)
            dones.append(term | trunc)
        return np.array(out), np.array(rewards), np.array(dones)

    two = gymnasium.vector.AsyncVectorEnv([fn, fn], context="spawn")
    obs2, rew2, done2 = run(two, [21, 22], [actions, actions_b])
    two.close()
    one = gymnasium.vector.AsyncVectorEnv([fn], context="spawn")
    for i, (seed, acts) in enumerate(((21, actions), (22, actions_b))):
        obs1, rew1, done1 = run(one, [seed], [acts])
        assert obs1[:, 0].tobytes() == obs2[:, i].tobytes()
        assert rew1[:, 0].tobytes() == rew2[:, i].tobytes()
        assert np.array_equal(done1[:, 0], done2[:, i])
    one.close()
    assert done2[29].all() and not done2[30:].any()  # the episode ended and restarted
    assert not np.array_equal(obs2[:, 0], obs2[:, 1])


def test_the_wrappers_reject_what_they_cannot_do():
    robot = da.load_robot("sda10")
    with pytest.raises(ConfigError, match="commands an acceleration.*got 'pid'"):
        ResidualAcceleration(make_controller("pid", robot, 0.001))
    with pytest.raises(ConfigError, match=r"residual_scale must be in \(0, 1\].*got 0.0"):
        ResidualAcceleration(make_controller("smc", robot, 0.001), scale=0.0)
    scheduled = ScheduledComposite.from_composite(make_controller("composite", robot, 0.001))
    with pytest.raises(ConfigError, match="gamma must be >= 0; entry 0 is -1"):
        scheduled.set_gains(gamma=-1.0)
    with pytest.raises(ConfigError, match="boundary_layer must be > 0; entry 0 is 0"):
        scheduled.set_gains(boundary_layer=0.0)
    with pytest.raises(ConfigError, match=r"boundary_layer must be a scalar or have length 15"):
        scheduled.set_gains(boundary_layer=[0.1, 0.2])
    wrapped = ResidualAcceleration(make_controller("composite", robot, 0.001))
    assert wrapped.describe()["inner"]["controller"] == "composite"
