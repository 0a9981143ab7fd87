"""compute() per call of every controller on the SDA10, against one Pinocchio RNEA call.

Inputs are states along the paper-nominal reference with small errors, so every call does real
work (changing errors, adaptation). Ratios to the RNEA call measured in the same run are what
to compare across machines.

    python benchmarks/bench_controllers.py [--calls N] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pinocchio as pin

import dualarm as da
from dualarm.control import make_controller

CASES = (
    ("pid", {}, "nominal"),
    ("computed_torque", {}, "nominal"),
    ("smc", {}, "nominal"),
    ("composite", {}, "nominal"),
    ("composite", {}, "fuzzy"),
    ("slotine_li", {}, "nominal"),
)


def _timed(fn, n: int) -> np.ndarray:
    out = np.empty(n)
    for k in range(n):
        t0 = time.perf_counter_ns()
        fn(k)
        out[k] = time.perf_counter_ns() - t0
    return out / 1e3


def run(n_calls: int = 5000, seed: int = 0) -> dict:
    """Median and p99 [us] per controller, and the RNEA baseline, measured in one run."""
    robot = da.load_robot("sda10")
    dyn = da.Dynamics(robot)
    rng = np.random.default_rng(seed)
    lim = robot.limits
    ready = robot.pose("ready")
    traj = da.plan_synchronized(ready, ready + rng.uniform(-0.4, 0.4, robot.nv), lim)
    t = np.linspace(0.0, traj.duration, n_calls)
    ref = traj.sample(t)
    q = ref.q + rng.normal(0.0, 2e-3, ref.q.shape)
    v = ref.v + rng.normal(0.0, 2e-2, ref.v.shape)
    rnea = _timed(lambda k: pin.rnea(dyn.model, dyn.data, q[k], v[k], ref.a[k]), n_calls)
    rows = [{"case": "pinocchio.rnea", "median_us": float(np.median(rnea)),
             "p99_us": float(np.percentile(rnea, 99)), "ratio_to_rnea": 1.0}]  # fmt: skip
    fuzzy = None
    for name, params, model in CASES:
        if model == "fuzzy":
            if fuzzy is None:
                from dualarm.fuzzy import FuzzyDynamics

                fuzzy = FuzzyDynamics.fit(dyn, ready - 0.6, ready + 0.6, lim.v_max, seed=0)
            ctrl_model = fuzzy
        else:
            ctrl_model = dyn
        ctrl = make_controller(name, robot, 1e-3, model=ctrl_model, **params)
        for k in range(50):  # warm up
            ctrl.compute(t[k], q[k], v[k], ref.q[k], ref.v[k], ref.a[k])
        ctrl.reset()
        step = ctrl.compute
        times = _timed(lambda k, f=step: f(t[k], q[k], v[k], ref.q[k], ref.v[k], ref.a[k]), n_calls)
        med = float(np.median(times))
        rows.append({"case": f"{name} ({model})", "median_us": med,
                     "p99_us": float(np.percentile(times, 99)),
                     "ratio_to_rnea": med / float(np.median(rnea))})  # fmt: skip
    return {"benchmark": "controllers", "robot": "sda10", "nv": robot.nv, "calls": n_calls,
            "rows": rows}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=5000)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    result = run(args.calls)
    print(f"{'case':28s} {'median us':>10s} {'p99 us':>10s} {'x RNEA':>8s}")
    for row in result["rows"]:
        print(f"{row['case']:28s} {row['median_us']:10.1f} {row['p99_us']:10.1f} "
              f"{row['ratio_to_rnea']:8.1f}")  # fmt: skip
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(result, handle, indent=2)


if __name__ == "__main__":
    main()
