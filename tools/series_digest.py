"""sha256 of every recorded series of the shipped scenarios, for checking a restructuring.

Run it before and after a change that must not change behaviour, and compare the two files::

    python tools/series_digest.py before.json --jobs 2
    # ... the restructuring ...
    python tools/series_digest.py after.json --jobs 2
    python tools/series_digest.py --compare before.json after.json

Each entry is one shipped scenario, one registered controller and one seed: the sha256 over
the bytes of the recorded true state and torques (``res.q``, ``res.v``, ``res.a``,
``res.tau``, in that order, float64, C order) and the run's metrics (written with ``repr``, so
any change of a digit shows), but the controller's wall-clock compute time. A run that raises
is recorded with its error, which is compared too. The files are output: keep them out of the
repository.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import dualarm as da
from dualarm.control.registry import CONTROLLERS

SEEDS = (0, 1)
WALL_CLOCK = ("control_compute_us_p50", "control_compute_us_p99")  # differ on every run
EXTRA = {
    # the parts of run.py that no shipped scenario switches on
    "friction": ("paper-fast-vibration", {"task.grasp.mode": "friction"}, None, {}),
    "projection": ("paper-fast-vibration", {"task.grasp.velocity_projection": True}, None, {}),
    "fuzzy-paper": ("paper-fast-nominal", {}, "fuzzy", {"model_adaptation": True, "sigma": 4e-4}),
}
EXTRA_CONTROLLERS = {
    "friction": None,  # every controller
    "projection": ("composite", "pid"),
    "fuzzy-paper": ("composite",),
}


def _cases(scenarios: list[str] | None, controllers: list[str] | None) -> list[tuple]:
    names = scenarios or list(da.list_scenarios())
    ctrls = controllers or sorted(CONTROLLERS)
    cases = [(s, c, seed) for s in names for c in ctrls for seed in SEEDS]
    if scenarios is None:
        for extra, only in EXTRA_CONTROLLERS.items():
            cases += [(extra, c, seed) for c in (only or ctrls) for seed in SEEDS]
    return cases


def _digest(case: tuple) -> tuple[str, dict]:
    scenario, controller, seed = case
    key = f"{scenario}/{controller}/{seed}"
    name, overrides, model, params = EXTRA.get(scenario, (scenario, {}, None, {}))
    kwargs = {"model": model} if model else {}
    try:
        scn = da.load_scenario(name, overrides=overrides)
        res = da.simulate(scn, controller=controller, seed=seed, controller_params=params, **kwargs)
    except Exception as exc:  # noqa: BLE001 - an error is a result to compare
        return key, {"error": f"{type(exc).__name__}: {exc}"}
    h = hashlib.sha256()
    for arr in (res.q, res.v, res.a, res.tau):
        h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
    metrics = {k: repr(v) for k, v in sorted(res.metrics.items()) if k not in WALL_CLOCK}
    h_m = hashlib.sha256(json.dumps(metrics).encode()).hexdigest()
    return key, {"series": h.hexdigest(), "metrics": h_m, "n_steps": int(res.n_steps)}


def _compare(a: Path, b: Path) -> int:
    old, new = json.loads(a.read_text()), json.loads(b.read_text())
    keys = sorted(set(old) | set(new))
    differ = [k for k in keys if old.get(k) != new.get(k)]
    for k in differ:
        print(f"differs: {k}: {old.get(k)} -> {new.get(k)}")
    print(f"{len(keys) - len(differ)} of {len(keys)} identical")
    return 1 if differ else 0


def main() -> int:
    """Record the digests to a file, or compare two files (exit 1 when they differ)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", type=Path)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--scenario", action="append")
    parser.add_argument("--controller", action="append")
    parser.add_argument("--compare", nargs=2, type=Path)
    args = parser.parse_args()
    if args.compare:
        return _compare(*args.compare)
    if args.out is None:
        parser.error("give the output file, or --compare A B")
    cases = _cases(args.scenario, args.controller)
    with ProcessPoolExecutor(args.jobs) as pool:
        found = dict(pool.map(_digest, cases))
    args.out.write_text(json.dumps(found, indent=1, sort_keys=True) + "\n")
    errors = sum("error" in v for v in found.values())
    print(f"{len(found)} runs, {errors} errors, written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
