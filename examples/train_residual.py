"""Train a small residual policy on dualarm/Handling-v0 by random search, and compare it with none.

The policy is linear per joint: joint j's residual action is

    u_j = clip(w_j . (e_j, e'_j, s_j, theta_j) + b_j, -1, 1)

on that joint's own observation slices (position and velocity error, sliding variable and
compensator estimate, each normalised), 5 numbers per joint, 75 in all for the SDA10. It is
trained with basic random search (Mania, Guy and Recht 2018, "Simple random search provides
a competitive approach to reinforcement learning", ARS V1 with the top directions): each
iteration draws ``--directions`` Gaussian directions, runs the policy at +nu and -nu along
each on the same episode seed, and steps along the directions weighted by their return
differences. Episodes run two at a time in ``gymnasium.vector.AsyncVectorEnv``. The residual
is scaled to a tenth of the headroom (``residual_scale = 0.1``): at the full headroom the
search's first perturbations already make the two arms fight through the held box and trip
the grip-force stop, and every candidate scores the same.

The episodes are the first ``--duration`` seconds of paper-fast-nominal (the 1 s pick dwell on
the table, the 1.13 s lift at the limit-binding reference and the start of the next dwell),
10 control steps per agent step. The result: the zero residual (the controller alone) and the
trained policy on held-out seeds, by mean return and by each reward term. numpy only besides
dualarm and gymnasium.

    python examples/train_residual.py [--controller composite] [--iterations 20]
                                      [--directions 4] [--duration 2.5] [--workers 2]
                                      [--residual-scale 0.1] [--noise 0.02]
"""

from __future__ import annotations

import argparse
import functools
import time

import gymnasium
import numpy as np

from dualarm.envs import HANDLING_ID, observation_slices

FEATURES = ("e", "de", "s", "theta")


class LinearPolicy:
    """``u_j = clip(w_j . f_j + b_j, -1, 1)`` on each joint's own features ``f_j``."""

    def __init__(self, nv: int) -> None:
        self.nv = nv
        self.slices = observation_slices(nv)
        self.n_params = nv * (len(FEATURES) + 1)

    def actions(self, params: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Actions (n_envs, nv) for parameters (n_envs, n_params), observations (n_envs, n_obs)."""
        w = params.reshape(len(params), self.nv, len(FEATURES) + 1)
        features = np.stack([obs[:, self.slices[k]] for k in FEATURES], axis=-1)
        u = np.einsum("enf,enf->en", w[..., :-1], features) + w[..., -1]
        return np.clip(u, -1.0, 1.0).astype(np.float32)


TERMS = ("tracking_error_mean_rad", "accel_excess", "squeeze_abs_mean_n")


def evaluate(envs, policy: LinearPolicy, params: np.ndarray, seed: int) -> np.ndarray:
    """Each row of ``params`` run on one episode of seed ``seed``.

    Rows are run ``envs.num_envs`` at a time; each gives its episode's return, the means of
    its reward terms over the episode, its agent steps and whether a safety stop ended it.
    """
    out = []
    n_envs = envs.num_envs
    for start in range(0, len(params), n_envs):
        batch = params[start : start + n_envs]
        rows = np.vstack([batch, np.zeros((n_envs - len(batch), policy.n_params))])
        obs, _ = envs.reset(seed=[seed] * n_envs)
        total = np.zeros(n_envs)
        terms = np.zeros((n_envs, len(TERMS)))
        steps = np.zeros(n_envs)
        stopped = np.zeros(n_envs)
        running = np.ones(n_envs, dtype=bool)
        while running.any():
            obs, reward, terminated, truncated, info = envs.step(policy.actions(rows, obs))
            total += np.where(running, reward, 0.0)
            for i, key in enumerate(TERMS):
                terms[:, i] += np.where(running, info[key], 0.0)
            steps += running
            stopped += running & terminated
            running &= ~(terminated | truncated)
        table = np.column_stack([total, terms / steps[:, None], steps, stopped])
        out.append(table[: len(batch)])
    return np.vstack(out)


def train(envs, policy: LinearPolicy, args: argparse.Namespace) -> np.ndarray:
    """Basic random search (ARS V1-t); returns the trained parameters."""
    rng = np.random.default_rng(args.seed)
    theta = np.zeros(policy.n_params)
    top = max(1, args.directions // 2)
    for it in range(args.iterations):
        deltas = rng.standard_normal((args.directions, policy.n_params))
        candidates = np.vstack([theta + args.noise * deltas, theta - args.noise * deltas])
        seed = 1000 + it  # both signs of every direction see the same episode
        returns = evaluate(envs, policy, candidates, seed)[:, 0]
        plus, minus = returns[: args.directions], returns[args.directions :]
        best = np.argsort(-np.maximum(plus, minus))[:top]
        sigma = np.std(np.concatenate([plus[best], minus[best]])) + 1e-12
        step = (plus[best] - minus[best]) @ deltas[best]
        theta = theta + args.step_size / (top * sigma) * step
        print(f"iteration {it + 1:3d}: returns +nu {plus.mean():8.2f}, -nu {minus.mean():8.2f},"
              f" |theta| {np.linalg.norm(theta):.3f}", flush=True)  # fmt: skip
    return theta


def main() -> None:
    """Train, then compare the zero residual and the trained policy on held-out seeds."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="composite", help="composite, smc, computed_torque")
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--directions", type=int, default=4)
    parser.add_argument("--noise", type=float, default=0.02, help="nu, the search's step")
    parser.add_argument("--step-size", type=float, default=0.01, help="alpha")
    parser.add_argument(
        "--residual-scale", type=float, default=0.1, help="the headroom u = +-1 reaches"
    )
    parser.add_argument("--duration", type=float, default=2.5, help="episode length [s]")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--eval-seeds", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    make_env = functools.partial(
        gymnasium.make,
        f"dualarm.envs:{HANDLING_ID}",  # the workers import dualarm.envs (the registration)
        scenario="paper-fast-nominal",
        controller=args.controller,
        overrides={"timing.settle_s": 0.5},
        duration_s=args.duration,
        action_repeat=10,
        residual_scale=args.residual_scale,
    )
    t0 = time.perf_counter()
    envs = gymnasium.vector.AsyncVectorEnv([make_env] * args.workers, context="spawn")
    try:
        nv = envs.single_action_space.shape[0]
        policy = LinearPolicy(nv)
        theta = train(envs, policy, args)
        seeds = range(args.eval_seeds)
        zero = np.array([evaluate(envs, policy, np.zeros((1, policy.n_params)), s)[0]
                         for s in seeds])  # fmt: skip
        trained = np.array([evaluate(envs, policy, theta[None], s)[0] for s in seeds])
    finally:
        envs.close()
    names = ("return", "tracking error [rad]", "accel excess", "|squeeze| [N]", "agent steps",
             "safety stops")  # fmt: skip
    print(f"\n{args.controller}, {args.eval_seeds} held-out seeds, "
          f"{time.perf_counter() - t0:.0f} s in all")  # fmt: skip
    print(f"{'':22s} {'zero residual':>16s} {'trained':>16s}")
    for i, name in enumerate(names):
        print(f"{name:22s} {zero[:, i].mean():10.4g} +-{zero[:, i].std():<5.2g}"
              f"{trained[:, i].mean():10.4g} +-{trained[:, i].std():<5.2g}")  # fmt: skip
    diff = trained[:, 0] - zero[:, 0]
    better = int(np.sum(diff > 0))
    print(f"return, trained - zero: mean {diff.mean():.4g}, better on {better} of "
          f"{len(diff)} seeds")  # fmt: skip


if __name__ == "__main__":
    main()
