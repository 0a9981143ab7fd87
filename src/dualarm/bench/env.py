"""Environment benchmark: ``dualarm/Handling-v0`` steps per second against the plain loop.

Measured in the same run, on the same scenario and episode length:

- the plain loop: :func:`dualarm.sim.loop.run` on the composite's :class:`Episode` (what
  :func:`dualarm.simulate` runs, its recorder included), in control steps per second over
  the recorded steps;
- the environment in this process (``gymnasium.make``, its checker and order wrappers
  included), with a zero action and with random residual actions (the residual's own work:
  two inverse dynamics and one forward dynamics per control step), in agent steps per second
  and the control steps they stand for (``action_repeat`` each);
- the environment in ``gymnasium.vector.AsyncVectorEnv`` with 1 and with 2 worker processes
  (spawned), one environment each: agent steps per second summed over the workers.

The plain loop and the in-process environment alternate over ``rounds`` rounds and each
ratio is the median of the rounds' ratios, so both share every phase of the machine's load.
Resets and the settle phase are not timed. The ratios (environment / plain loop's control
steps per second, 2 processes / 1) are what the targets read; the absolute rates depend on
the machine and its load.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from dualarm.bench.timing import check_count
from dualarm.errors import ConfigError
from dualarm.run import prepare_run
from dualarm.scenario import load_scenario
from dualarm.sim.loop import Episode, Hook, Step, run

try:  # the gym extra
    from dualarm.envs import HANDLING_ID
except ImportError:  # pragma: no cover - depends on the installed extras
    HANDLING_ID = ""

__all__ = ["ENV_SCENARIO", "bench_env"]

ENV_SCENARIO = "paper-fast-nominal"
"""The scenario the environment benchmark runs (the binding references of the paper's task)."""

_ACTION_SCALE = 0.3  # random residual actions are uniform in +-0.3 (a run without stops)


class _RateProbe(Hook):
    """Wall and CPU clocks at the first and the last recorded control step."""

    def __init__(self) -> None:
        self.first: tuple[int, float] | None = None
        self.last: tuple[int, float] = (0, 0.0)
        self.n = 0

    def on_step(self, episode: Episode, step: Step) -> None:
        """Take the clocks at every recorded step (the first one kept)."""
        if step.phase != "run":
            return
        stamp = (time.perf_counter_ns(), time.process_time())
        if self.first is None:
            self.first = stamp
        self.last = stamp
        self.n += 1

    def rates(self) -> tuple[float, float]:
        """Control steps per second between the first and last recorded step (wall, CPU)."""
        if self.first is None or self.n < 3:
            raise ConfigError("the plain run is too short to time: it needs >= 3 steps")
        wall_s = (self.last[0] - self.first[0]) / 1e9
        cpu_s = self.last[1] - self.first[1]
        return (self.n - 1) / wall_s, (self.n - 1) / max(cpu_s, 1e-9)


def _timed_steps(env: Any, actions: np.ndarray) -> tuple[float, float]:
    """Agent steps per second of ``env.step`` over ``actions`` (wall, CPU), after a reset."""
    cpu0, t0 = time.process_time(), time.perf_counter_ns()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if np.any(terminated) or np.any(truncated):
            raise ConfigError("bench_env: an episode ended inside the timed steps")
    wall_s = (time.perf_counter_ns() - t0) / 1e9
    cpu_s = time.process_time() - cpu0
    return len(actions) / wall_s, len(actions) / max(cpu_s, 1e-9)


def _vector_rate(make_env: Callable[[], Any], workers: int, actions: np.ndarray) -> float:
    """Agent steps per second summed over ``workers`` spawned processes, one env each."""
    import gymnasium  # noqa: PLC0415 - the optional gym extra

    envs = gymnasium.vector.AsyncVectorEnv([make_env] * workers, context="spawn")
    try:
        envs.reset(seed=list(range(workers)))
        batch = np.repeat(actions[:, None, :], workers, axis=1)
        for action in batch[:5]:  # warm up the pipes
            envs.step(action)
        rate, _ = _timed_steps(envs, batch[5:])
    finally:
        envs.close()
    return workers * rate


def bench_env(  # noqa: PLR0913 - the benchmark's documented knobs
    duration_s: float = 1.5,
    n_agent_steps: int = 100,
    action_repeat: int = 10,
    rounds: int = 7,
    workers: Sequence[int] = (1, 2),
    overrides: Mapping[str, Any] | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """Environment steps per second against the plain loop's, and with 1 and 2 processes.

    Args:
        duration_s: the episode's length [s] (every run: plain and environment).
        n_agent_steps: agent steps timed per measurement (< duration / agent period).
        action_repeat: control steps per agent step.
        rounds: rounds of plain loop / zero action / random residual, alternating.
        workers: the process counts of the vector measurement (the first is the baseline).
        overrides: scenario overrides (default: a 0.5 s settle).
        seed: the runs' seed.

    Returns:
        ``{"benchmark": "env", ..., "rows": [...], "vector": [...]}``: per in-process case
        the control steps per second (wall and CPU) and the median ratio to the plain loop's;
        per worker count the agent steps per second and the ratio to the first count's.

    Raises:
        ConfigError: gymnasium missing (the install hint), bad counts, or timed steps past
            the episode's end.
    """
    if not HANDLING_ID:
        raise ConfigError("bench_env needs gymnasium, the 'gym' extra: pip install 'dualarm[gym]'")
    import gymnasium  # noqa: PLC0415 - the optional gym extra

    n = check_count("n_agent_steps", n_agent_steps, least=10)
    repeat = check_count("action_repeat", action_repeat)
    rounds = check_count("rounds", rounds)
    counts = [check_count("workers", w) for w in workers]
    if (n + 5) * repeat * 1e-3 > duration_s:
        raise ConfigError(
            f"n_agent_steps = {n} (+5 warm-up) x action_repeat = {repeat} control steps do not "
            f"fit in duration_s = {duration_s} s at 1 kHz"
        )
    overrides = {"timing.settle_s": 0.5, **dict(overrides or {})}
    scn = load_scenario(ENV_SCENARIO, overrides=overrides)
    kwargs: dict[str, Any] = {
        "scenario": ENV_SCENARIO,
        "overrides": overrides,
        "duration_s": duration_s,
        "action_repeat": repeat,
        "stop_on_safety": False,
    }
    env = gymnasium.make(HANDLING_ID, **kwargs)
    shape = env.action_space.shape
    assert shape is not None  # a Box
    nv = int(shape[0])
    rng = np.random.default_rng(seed)
    random = (_ACTION_SCALE * rng.uniform(-1.0, 1.0, (n + 5, nv))).astype(np.float32)
    zero = np.zeros((n, nv), dtype=np.float32)
    setup = prepare_run(scn, "composite", seed)
    base = setup.episode
    plain = Episode(
        base.plant,
        base.controller,
        base.task,
        base.sensor,
        base.timing,
        base.safety,
        duration_s=duration_s,
    )
    samples: dict[str, list[tuple[float, float]]] = {"plain": [], "zero": [], "random": []}
    for _ in range(rounds):
        probe = _RateProbe()
        run(plain, [probe], seed=seed)
        samples["plain"].append(probe.rates())
        for case, actions in (("zero", zero), ("random", random[:n])):
            env.reset(seed=seed)
            wall_rate, cpu_rate = _timed_steps(env, actions)
            samples[case].append((wall_rate * repeat, cpu_rate * repeat))
    env.close()
    plain_wall = np.array([s[0] for s in samples["plain"]])
    plain_cpu = np.array([s[1] for s in samples["plain"]])
    labels = {
        "plain": "plain loop (run)",
        "zero": "env, zero action",
        "random": "env, random residual",
    }
    rows = []
    for case, label in labels.items():
        wall = np.array([s[0] for s in samples[case]])
        cpu = np.array([s[1] for s in samples[case]])
        rows.append(
            {
                "case": label,
                "control_steps_per_s": float(np.median(wall)),
                "cpu_control_steps_per_s": float(np.median(cpu)),
                "env_steps_per_s": None if case == "plain" else float(np.median(wall)) / repeat,
                "ratio_to_plain": float(np.median(wall / plain_wall)),
                "cpu_ratio_to_plain": float(np.median(cpu / plain_cpu)),
            }
        )
    make_env = functools.partial(gymnasium.make, f"dualarm.envs:{HANDLING_ID}", **kwargs)
    vector = [{"workers": w, "env_steps_per_s": _vector_rate(make_env, w, random)} for w in counts]
    for row in vector:
        row["control_steps_per_s"] = row["env_steps_per_s"] * repeat
        row["ratio_to_first"] = row["env_steps_per_s"] / vector[0]["env_steps_per_s"]
    return {
        "benchmark": "env",
        "scenario": ENV_SCENARIO,
        "overrides": overrides,
        "duration_s": float(duration_s),
        "action_repeat": repeat,
        "agent_steps_timed": n,
        "rounds": rounds,
        "action_scale": _ACTION_SCALE,
        "rows": rows,
        "vector": vector,
    }
