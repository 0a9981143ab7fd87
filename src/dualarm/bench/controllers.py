"""Controller benchmark: ``compute()`` per call of each controller, against one RNEA call."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dualarm.bench.timing import check_count, stats_us, timed_cpu_us, timed_pair_us
from dualarm.control import make_controller
from dualarm.dynamics import Dynamics
from dualarm.fuzzy import FuzzyDynamics
from dualarm.planning import plan_synchronized
from dualarm.robot import load_robot

__all__ = ["ADAPTED", "CONTROLLER_CASES", "bench_controllers"]

ADAPTED = "fuzzy, adapted"
"""The model of a case that runs on the fuzzy model adapted online (``model_adaptation``)."""

CONTROLLER_CASES: tuple[tuple[str, str], ...] = (
    ("pid", "nominal"),
    ("computed_torque", "nominal"),
    ("smc", "nominal"),
    ("composite", "nominal"),
    ("composite", "fuzzy"),
    ("composite", ADAPTED),
    ("slotine_li", "nominal"),
)
"""(controller, model) pairs timed by :func:`bench_controllers`."""


def bench_controllers(
    n_calls: int = 5000, seed: int = 0, cases: Sequence[tuple[str, str]] = CONTROLLER_CASES
) -> dict[str, Any]:
    """``compute()`` per call of every controller on the SDA10, against one Pinocchio RNEA call.

    Inputs are states along a synchronised move from the ready pose with small errors
    (2 mrad, 20 mrad/s), so every call does real work (changing errors, adaptation). Each
    case is timed in blocks of :data:`PAIR_BLOCK` calls alternating with blocks of RNEA calls
    on the same states, and its ratio is to the median of those RNEA calls: both see the same
    phases of the machine's load (a baseline timed seconds earlier can be 1.5x off on a
    shared machine). The RNEA row pools every case's RNEA calls. ``cpu_mean_us`` is the mean
    CPU time (``process_time``) per call.

    Args:
        n_calls: timed calls per case (after 50 warm-up calls).
        seed: seeds the move and the errors.
        cases: (controller, model) pairs, model "nominal" (Pinocchio), "fuzzy" (a
            FuzzyDynamics fitted over the ready pose +- 0.6 rad, once; it takes seconds) or
            :data:`ADAPTED` (a copy of that fit, adapted online by the composite's
            ``model_adaptation`` with its default gains; composite only).

    Returns:
        ``{"benchmark": "controllers", "robot", "nv", "calls", "rows": [{"case",
        "median_us", "p99_us", "cpu_mean_us", "ratio_to_rnea", "rnea_paired_median_us"},
        ...]}``, RNEA first.
    """
    n_calls = check_count("n_calls", n_calls, least=50)
    robot = load_robot("sda10")
    dyn = Dynamics(robot)
    rng = np.random.default_rng(seed)
    lim = robot.limits
    ready = robot.pose("ready")
    traj = plan_synchronized(ready, ready + rng.uniform(-0.4, 0.4, robot.nv), lim)
    t = np.linspace(0.0, traj.duration, n_calls)
    ref = traj.sample(t)
    q = ref.q + rng.normal(0.0, 2e-3, ref.q.shape)
    v = ref.v + rng.normal(0.0, 2e-2, ref.v.shape)

    def rnea(k: int) -> object:
        return pin.rnea(dyn.model, dyn.data, q[k], v[k], ref.a[k])

    rnea_all: list[NDArray[np.float64]] = []
    rnea_cpu: list[float] = []
    rows: list[dict[str, Any]] = []
    models: dict[str, Any] = {"nominal": dyn}
    for name, model in cases:
        if model in ("fuzzy", ADAPTED) and "fuzzy" not in models:  # fitted once: seconds
            models["fuzzy"] = FuzzyDynamics.fit(dyn, ready - 0.6, ready + 0.6, lim.v_max, seed=0)
        params: dict[str, Any] = {}
        if model == ADAPTED:  # its own copy: adaptation changes the model
            fit = models["fuzzy"]
            ctrl_model = fit.with_parameters(fit.parameters)
            params["model_adaptation"] = True
        else:
            ctrl_model = models.get(model, dyn)
        ctrl = make_controller(name, robot, 1e-3, model=ctrl_model, **params)
        for k in range(50):  # warm up
            ctrl.compute(t[k], q[k], v[k], ref.q[k], ref.v[k], ref.a[k])
        ctrl.reset()
        step = ctrl.compute

        def call(k: int, f: Callable[..., object] = step) -> object:
            return f(t[k], q[k], v[k], ref.q[k], ref.v[k], ref.a[k])

        # the baseline in blocks alternating with the case's: both see the same load
        times, base, cpu_us, base_cpu_us = timed_pair_us(call, rnea, n_calls)
        rnea_all.append(base)
        rnea_cpu.append(base_cpu_us)
        stats = stats_us(times, cpu_us)
        rnea_med = float(np.median(base))
        rows.append(
            {
                "case": f"{name} ({model})",
                **stats,
                "ratio_to_rnea": stats["median_us"] / rnea_med,
                "rnea_paired_median_us": rnea_med,
            }
        )
    if not rnea_all:  # no cases: the baseline alone
        samples, cpu_us = timed_cpu_us(rnea, n_calls)
        rnea_all.append(samples)
        rnea_cpu.append(cpu_us)
    pooled = stats_us(np.concatenate(rnea_all), float(np.mean(rnea_cpu)))
    rows.insert(0, {"case": "pinocchio.rnea", **pooled, "ratio_to_rnea": 1.0})
    return {
        "benchmark": "controllers",
        "robot": "sda10",
        "nv": robot.nv,
        "calls": n_calls,
        "rows": rows,
    }
