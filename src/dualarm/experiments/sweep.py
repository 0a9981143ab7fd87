"""Sweeps: a grid of controllers x scenario overrides x seeds, run on a local pool or Dask.

A sweep file (TOML)::

    name = "vibration-grid"
    scenario = "paper-vibration"      # a shipped name, or a path relative to this file
    controllers = ["composite", "pid"]
    seeds = [0, 1]                    # or seeds = 2, meaning [0, 1]
    [base]                            # overrides applied to every trial (optional)
    "task.dwell_s" = 0.2
    [grid]                            # the cartesian product of these dotted keys
    "disturbance.vibration.amplitude_mps2" = [0.0, 0.5, 1.0, 1.5]
    "disturbance.vibration.frequency_hz" = [1.0, 5.0, 10.0]

Keys of ``[base]`` and ``[grid]`` are scenario fields as dotted keys (quoted, or as nested
tables). Every trial's scenario is built and validated when the sweep is made, so a bad key
or value fails before anything runs; what only fails at run time (an unreachable waypoint, a
diverging simulation) is recorded as that trial's error and the sweep goes on.

Each trial has a content-derived id, ``<controller>-s<seed>-<12 hex digits>``: the digits
are a SHA-256 of the controller, the seed and the trial's fully resolved scenario (its name
and description left out). Reruns, reordered grids and grids extended with new values map to
the same ids, so finished trials are found again; a changed scenario file gives new ids.

:func:`run_sweep` runs the unfinished trials, each worker writing its trial into the store
(:mod:`dualarm.experiments.store`), then writes ``summary.csv`` and ``plots/*.png``.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import re
import sys
import textwrap
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dualarm._io import atomic_write, atomic_write_bytes
from dualarm.errors import ConfigError
from dualarm.experiments.store import TrialRecord, TrialStore, load_results

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

if TYPE_CHECKING:
    import pandas as pd
    from rich.console import Console

    from dualarm.tasks.scenario import Scenario

__all__ = [
    "BACKENDS",
    "PLOT_METRICS",
    "SUMMARY_METRICS",
    "Sweep",
    "SweepSummary",
    "Trial",
    "plot_sweep",
    "run_sweep",
    "run_trial",
    "summarize",
    "sweep_main",
]

BACKENDS = ("local", "dask")
"""Where :func:`run_sweep` runs trials: a local process pool, or a Dask cluster."""

SUMMARY_METRICS = (
    "tracking_error_max_rad",
    "tracking_error_rms_rad",
    "accel_peak_ratio",
    "accel_limit_violations",
    "lr_sync_error_rms_rad",
    "internal_force_max_n",
    "torque_rms_nm",
    "object_position_error_final_m",
)
"""Metrics whose mean and std over seeds go into ``summary.csv``."""

PLOT_METRICS = ("tracking_error_max_rad", "accel_peak_ratio")
"""Metrics drawn against each grid key in ``plots/<key>.png``."""

SWEEP_FIELDS = ("name", "description", "scenario", "controllers", "seeds", "base", "grid")
_ID_DIGITS = 12


def _canonical(value: Any) -> str:
    """Compact, key-sorted, strict JSON: the text that ids and duplicate checks compare."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _plain(value: Any) -> Any:
    """A deep copy with tuples as lists and mappings as dicts (JSON data)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _short(value: Any, width: int = 60) -> str:
    text = json.dumps(_plain(value), separators=(", ", ": "), default=str)
    return text if len(text) <= width else text[: width - 3] + "..."


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested tables as dotted keys: ``{"a": {"b": 1}, "c.d": 2}`` -> ``{"a.b": 1, "c.d": 2}``."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, dotted + "."))
        else:
            out[dotted] = value
    return out


@dataclass(frozen=True)
class Trial:
    """One run of a sweep: a controller, a seed and the scenario overrides.

    Attributes:
        trial_id: content-derived id ``<controller>-s<seed>-<hex>`` (see the module docstring).
        controller: the controller's registry name.
        seed: the run's seed.
        overrides: dotted key -> value: the sweep's ``[base]`` then this grid point.
    """

    trial_id: str
    controller: str
    seed: int
    overrides: dict[str, Any] = field(default_factory=dict)

    def __hash__(self) -> int:
        return hash(self.trial_id)


def _trial_id(controller: str, seed: int, scenario: Scenario) -> str:
    content = scenario.to_dict()
    content.pop("name", None)
    content.pop("description", None)
    text = _canonical({"controller": controller, "seed": seed, "scenario": content})
    return f"{controller}-s{seed}-{hashlib.sha256(text.encode()).hexdigest()[:_ID_DIGITS]}"


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: every trial's scenario is built on construction.

    Attributes:
        name: the sweep's name.
        scenario: a shipped scenario name, or a path to a scenario TOML file (made absolute).
        controllers: registered controller names, unique, at least one.
        seeds: seeds, unique ints >= 0, at least one.
        base: overrides applied to every trial, dotted key -> value.
        grid: dotted key -> the values it takes (non-empty, unique); the trials are the
            cartesian product, in key order.
        description: free text.
        source: the sweep file this came from (used in messages), or None.

    Raises:
        ConfigError: any invalid field, naming the file, the field and the valid values.
    """

    name: str
    scenario: str
    controllers: tuple[str, ...]
    seeds: tuple[int, ...] = (0,)
    base: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    description: str = ""
    source: str | None = field(default=None, compare=False)
    _scenario: Scenario = field(init=False, repr=False, compare=False)
    _trials: tuple[Trial, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        label = self.label
        if not isinstance(self.name, str) or not self.name.strip():
            raise ConfigError(f"{label}: name must be a non-empty string, got {self.name!r}")
        if not isinstance(self.description, str):
            raise ConfigError(f"{label}: description must be a string, got {self.description!r}")
        object.__setattr__(self, "scenario", self._check_scenario(label, self.scenario))
        object.__setattr__(self, "controllers", self._check_controllers(label, self.controllers))
        object.__setattr__(self, "seeds", self._check_seeds(label, self.seeds))
        object.__setattr__(self, "base", self._check_base(label, self.base))
        object.__setattr__(self, "grid", self._check_grid(label, self.grid, self.base))
        scn, trials = self._build_trials(label)
        object.__setattr__(self, "_scenario", scn)
        object.__setattr__(self, "_trials", trials)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Sweep:
        """Read and validate a sweep file (see the module docstring for the layout).

        Raises:
            ConfigError: missing file, malformed TOML (file, line, column), unknown or
                invalid fields, or a trial whose scenario is invalid.
        """
        file = Path(path).expanduser()
        label = file.name
        try:
            text = file.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise ConfigError(f"sweep file not found: {str(file)!r}") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{label}: cannot read the sweep file: {exc}") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{label}: malformed TOML: {exc}") from None
        return cls.from_dict(data, source=file)

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], source: str | os.PathLike[str] | None = None
    ) -> Sweep:
        """Validate a raw sweep table (as read from TOML).

        Args:
            data: the table: ``name`` (default: the file's stem), ``description``,
                ``scenario``, ``controllers``, ``seeds`` (default ``[0]``), ``base``, ``grid``.
            source: the file it came from: a relative ``scenario`` path is resolved against
                its folder (else against the working directory), and messages name it.

        Raises:
            ConfigError: unknown fields (listing the valid ones) or any invalid value.
        """
        label = Path(source).name if source is not None else "<sweep>"
        if not isinstance(data, Mapping):
            raise ConfigError(f"{label}: a sweep must be a table, got {data!r}")
        unknown = [k for k in data if k not in SWEEP_FIELDS]
        if unknown:
            raise ConfigError(
                f"{label}: unknown field{'s' if len(unknown) > 1 else ''} "
                f"{', '.join(map(repr, unknown))}; valid fields: {', '.join(SWEEP_FIELDS)}"
            )
        for key in ("scenario", "controllers"):
            if key not in data:
                raise ConfigError(f"{label}: missing required field {key!r}")
        scenario = data["scenario"]
        if isinstance(scenario, str) and _looks_like_path(scenario):
            folder = Path(source).expanduser().resolve().parent if source is not None else None
            path = Path(scenario).expanduser()
            if folder is not None and not path.is_absolute():
                path = folder / path
            scenario = str(path.resolve())
        for key in ("base", "grid"):
            if key in data and not isinstance(data[key], Mapping):
                raise ConfigError(
                    f"{label}: [{key}] must be a table of dotted scenario keys, got "
                    f"{_short(data[key])}"
                )
        default_name = Path(source).stem if source is not None else "sweep"
        return cls(
            name=data.get("name", default_name),
            description=data.get("description", ""),
            scenario=scenario,
            controllers=data["controllers"],
            seeds=data.get("seeds", (0,)),
            base=_flatten(data.get("base", {})),
            grid=_flatten(data.get("grid", {})),
            source=None if source is None else str(source),
        )

    @property
    def label(self) -> str:
        """The sweep file's name (or ``<sweep>``), as messages name it."""
        return Path(self.source).name if self.source else "<sweep>"

    @staticmethod
    def _check_scenario(label: str, value: Any) -> str:
        from dualarm.tasks.scenario import list_scenarios

        shipped = list_scenarios()
        if not isinstance(value, str) or not value:
            raise ConfigError(
                f"{label}: scenario must be a shipped scenario name ({', '.join(shipped)}) or "
                f"a path to a .toml file, got {value!r}"
            )
        if _looks_like_path(value):
            path = Path(value).expanduser().resolve()
            if not path.is_file():
                raise ConfigError(f"{label}: scenario: file not found: {str(path)!r}")
            return str(path)
        if value not in shipped:
            raise ConfigError(
                f"{label}: scenario: unknown scenario {value!r}; shipped: {', '.join(shipped)}, "
                "or a path to a .toml file (relative to the sweep file)"
            )
        return value

    @staticmethod
    def _check_controllers(label: str, value: Any) -> tuple[str, ...]:
        from dualarm.control import CONTROLLERS

        valid = ", ".join(CONTROLLERS)
        if isinstance(value, str) or not isinstance(value, Sequence) or not value:
            raise ConfigError(
                f"{label}: controllers must be a non-empty list of controller names "
                f"(valid: {valid}), got {_short(value)}"
            )
        for name in value:
            if name not in CONTROLLERS:
                raise ConfigError(
                    f"{label}: controllers: unknown controller {name!r}; valid: {valid}"
                )
        dup = sorted({n for n in value if list(value).count(n) > 1})
        if dup:
            raise ConfigError(f"{label}: controllers: repeated {', '.join(map(repr, dup))}")
        return tuple(value)

    @staticmethod
    def _check_seeds(label: str, value: Any) -> tuple[int, ...]:
        def is_int(v: Any) -> bool:
            return isinstance(v, int) and not isinstance(v, bool)

        if is_int(value):
            if value < 1:
                raise ConfigError(
                    f"{label}: seeds = {value}: a count of seeds must be >= 1 (seeds = N means "
                    "0 .. N-1), or give a list of seeds"
                )
            return tuple(range(value))
        if (
            isinstance(value, (str, bytes))
            or not isinstance(value, Sequence)
            or not value
            or not all(is_int(v) and v >= 0 for v in value)
        ):
            raise ConfigError(
                f"{label}: seeds must be a count N >= 1 (meaning 0 .. N-1) or a non-empty list "
                f"of ints >= 0, got {_short(value)}"
            )
        dup = sorted({v for v in value if list(value).count(v) > 1})
        if dup:
            raise ConfigError(f"{label}: seeds: repeated {', '.join(map(str, dup))}")
        return tuple(int(v) for v in value)

    @staticmethod
    def _check_base(label: str, value: Any) -> dict[str, Any]:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{label}: [base] must be a table, got {_short(value)}")
        base = _flatten(value)
        for key, item in base.items():
            try:
                _canonical(_plain(item))
            except (TypeError, ValueError):
                raise ConfigError(
                    f"{label}: [base] {key!r} = {item!r}: values must be numbers, strings, "
                    "booleans, lists or tables (no NaN, no dates)"
                ) from None
        return {k: _plain(v) for k, v in base.items()}

    @staticmethod
    def _check_grid(label: str, value: Any, base: Mapping[str, Any]) -> dict[str, tuple[Any, ...]]:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{label}: [grid] must be a table, got {_short(value)}")
        grid: dict[str, tuple[Any, ...]] = {}
        for key, values in _flatten(value).items():
            where = f"{label}: [grid] {key!r}"
            if key in base:
                raise ConfigError(f"{where}: the key is also set in [base]; set it in one place")
            if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
                raise ConfigError(
                    f"{where}: must be a non-empty list of the values to sweep, got "
                    f"{_short(values)} (for one value, put it in [base])"
                )
            seen: dict[str, Any] = {}
            for item in values:
                try:
                    text = _canonical(_plain(item))
                except (TypeError, ValueError):
                    raise ConfigError(
                        f"{where}: value {item!r}: values must be numbers, strings, booleans, "
                        "lists or tables (no NaN, no dates)"
                    ) from None
                if text in seen:
                    raise ConfigError(f"{where}: value {_short(item)} appears more than once")
                seen[text] = item
            grid[key] = tuple(_plain(v) for v in values)
        return grid

    def _build_trials(self, label: str) -> tuple[Scenario, tuple[Trial, ...]]:
        """Build every trial's scenario (validating it) and derive the trial ids."""
        from dualarm.tasks.scenario import load_scenario

        def fail(where: str, exc: ConfigError) -> ConfigError:
            return ConfigError(f"{label}: {where}: {exc}")

        try:
            scn = load_scenario(self.scenario)
        except ConfigError as exc:
            raise fail(f"scenario {self.scenario!r}", exc) from None
        trials: list[Trial] = []
        owner: dict[str, str] = {}
        keys = list(self.grid)
        # [base] is checked together with each grid point: alone it may be incomplete (e.g.
        # segment durations that fit the grid's waypoints, not the scenario's)
        for point in itertools.product(*self.grid.values()):
            overrides = {**self.base, **dict(zip(keys, point))}
            text = ", ".join(f"{k} = {_short(v, 30)}" for k, v in zip(keys, point))
            try:
                resolved = scn.with_overrides(overrides)
            except ConfigError as exc:
                raise fail(f"[grid] point ({text})" if keys else "[base]", exc) from None
            for controller in self.controllers:
                for seed in self.seeds:
                    trial_id = _trial_id(controller, seed, resolved)
                    if trial_id in owner:
                        raise ConfigError(
                            f"{label}: grid points ({owner[trial_id]}) and ({text}) give the "
                            "same scenario; remove one of the values"
                        )
                    owner[trial_id] = text
                    trials.append(Trial(trial_id, controller, seed, _plain(overrides)))
        return scn, tuple(trials)

    # ------------------------------------------------------------------ use

    def trials(self) -> list[Trial]:
        """Every trial: for each grid point (key order), each controller, each seed."""
        return list(self._trials)

    @property
    def base_scenario(self) -> Scenario:
        """The sweep's scenario without overrides."""
        return self._scenario

    def scenario_for(self, trial: Trial) -> Scenario:
        """The validated scenario a trial runs."""
        return self.base_scenario.with_overrides(trial.overrides)

    def to_dict(self) -> dict[str, Any]:
        """The sweep as JSON data (``scenario`` resolved), plus its trial ids."""
        return {
            "name": self.name,
            "description": self.description,
            "scenario": self.scenario,
            "controllers": list(self.controllers),
            "seeds": list(self.seeds),
            "base": _plain(self.base),
            "grid": _plain(self.grid),
            "trial_ids": [t.trial_id for t in self._trials],
        }

    def __hash__(self) -> int:
        return hash(_canonical(self.to_dict()))

    def __repr__(self) -> str:
        return (
            f"Sweep(name={self.name!r}, scenario={self.scenario!r}, "
            f"controllers={self.controllers}, seeds={self.seeds}, grid={list(self.grid)}, "
            f"trials={len(self._trials)})"
        )


def _looks_like_path(text: str) -> bool:
    return text.endswith(".toml") or "/" in text or "\\" in text


# ---------------------------------------------------------------------- running one trial


def run_trial(
    trial: Trial,
    scenario: Mapping[str, Any],
    out_dir: str | os.PathLike[str],
    scenario_label: str = "",
    retry_failed: bool = False,
) -> TrialRecord:
    """Run one trial and write it into the store; the function each worker calls.

    Any exception from building the task or simulating (``UnreachablePose``,
    ``InfeasibleTrajectory``, ``SimulationDiverged``, ...) is recorded as the trial's error,
    not raised. A trial already finished (ok, or error without ``retry_failed``) is not run
    again: its existing record is returned.

    Args:
        trial: the trial.
        scenario: the sweep's scenario as JSON data (``Scenario.to_dict()``), so that workers
            on other machines need no scenario file.
        out_dir: the sweep's output folder (on a filesystem the worker shares).
        scenario_label: the scenario's name or file, for the record and messages.
        retry_failed: run again a trial whose record has status "error".
    """
    from dualarm.run import simulate
    from dualarm.tasks.scenario import Scenario

    store = TrialStore(Path(out_dir))
    existing = store.record(trial.trial_id)
    if existing is not None and not (retry_failed and existing.status == "error"):
        return existing
    common: dict[str, Any] = {
        "trial_id": trial.trial_id,
        "controller": trial.controller,
        "seed": trial.seed,
        "overrides": trial.overrides,
        "scenario": scenario_label,
    }
    t0 = time.perf_counter()
    try:
        scn = Scenario.from_dict(scenario, source=scenario_label or None, overrides=trial.overrides)
        result = simulate(scn, controller=trial.controller, seed=trial.seed)
    except Exception as exc:  # any failure of the run is this trial's outcome
        record = TrialRecord(
            **common,
            status="error",
            wall_time_s=time.perf_counter() - t0,
            error_type=type(exc).__name__,
            error=str(exc),
            traceback="".join(traceback.format_exception(type(exc), exc, exc.__traceback__)),
        )
        won = store.commit(record, None, replace_error=retry_failed)
    else:
        record = TrialRecord(**common, status="ok", wall_time_s=time.perf_counter() - t0)
        won = store.commit(record, result, replace_error=retry_failed)
    if not won:
        other = store.record(trial.trial_id)
        return other if other is not None else record
    return record


# ---------------------------------------------------------------------- running a sweep


@dataclass(frozen=True)
class SweepSummary:
    """What :func:`run_sweep` did, and where it wrote.

    Attributes:
        out_dir: the output folder.
        n_trials: trials in the sweep.
        n_ok: finished trials with status "ok".
        n_error: finished trials with status "error".
        n_skipped: trials already finished before this run (not run again).
        n_run: trials run by this call.
        n_stale_cleaned: temp folders of dead writers removed at the start.
        wall_time_s: wall time of the whole call [s].
        summary_csv: the summary table's file.
        plots: the figures written.
        failed: ids of the trials with status "error".
        table: the summary table (as in ``summary.csv``).
    """

    out_dir: Path
    n_trials: int
    n_ok: int
    n_error: int
    n_skipped: int
    n_run: int
    n_stale_cleaned: int
    wall_time_s: float
    summary_csv: Path
    plots: tuple[Path, ...]
    failed: tuple[str, ...]
    table: pd.DataFrame = field(repr=False, compare=False)


def _check_run_args(
    backend: str, workers: int | None, address: str | None
) -> tuple[str, int | None, str | None]:
    if backend not in BACKENDS:
        raise ConfigError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ConfigError(f"workers must be an int >= 1 (or None: one per CPU), got {workers!r}")
    if address is not None:
        if backend != "dask":
            raise ConfigError(
                f"address {address!r} is only used by the dask backend (backend={backend!r})"
            )
        if not re.fullmatch(r"(tcp|tls)://\S+:\d+", address):
            raise ConfigError(
                f"address must be a Dask scheduler address tcp://HOST:PORT, got {address!r}"
            )
        if workers is not None:
            raise ConfigError(
                "workers sets the size of a local pool or LocalCluster; with an address the "
                "cluster's own workers run the trials (leave workers unset)"
            )
    return backend, workers, address


def run_sweep(
    sweep: Sweep,
    out_dir: str | os.PathLike[str],
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    retry_failed: bool = False,
) -> SweepSummary:
    """Run a sweep's unfinished trials, then write ``summary.csv`` and ``plots/*.png``.

    Finished trials (status ok or error) are skipped, so a rerun (after a kill, or with new
    grid values) runs only what is missing; ``retry_failed=True`` also reruns the trials
    whose status is "error". Each trial is written by the worker that ran it, atomically
    (see :mod:`dualarm.experiments.store`). Only one run at a time may write into an
    ``out_dir`` (a lock file enforces it); stale temp folders are removed at the start.

    Args:
        sweep: the sweep.
        out_dir: the output folder (created). With a remote Dask cluster it must be a path
            every worker can write to (a shared filesystem).
        backend: "local" (a ``ProcessPoolExecutor``) or "dask" (``dask.distributed``).
        workers: processes of the local pool or of the LocalCluster the dask backend starts
            (default: ``os.cpu_count()``, at most one per pending trial).
        address: dask only: a running scheduler, ``tcp://HOST:PORT``; None starts (and closes)
            a LocalCluster of ``workers`` single-threaded processes.
        progress: called as ``progress(done, total)`` with finished trials out of all.
        retry_failed: run again the trials whose record has status "error".

    Raises:
        ConfigError: unknown backend, bad workers / address, dask missing (with the install
            hint), or ``out_dir`` in use by another run.
    """
    t0 = time.perf_counter()
    backend, workers, address = _check_run_args(backend, workers, address)
    if not isinstance(sweep, Sweep):
        raise ConfigError(f"sweep must be a Sweep (Sweep.from_toml(path)), got {sweep!r}")
    out = Path(out_dir).expanduser().resolve()
    store = TrialStore(out)
    trials = sweep.trials()
    total = len(trials)
    with store.lock():
        n_stale = store.clean_stale()
        atomic_write_bytes(
            out / "sweep.json", (json.dumps(sweep.to_dict(), indent=2) + "\n").encode()
        )
        pending = []
        for trial in trials:
            rec = store.record(trial.trial_id)
            if rec is None or (retry_failed and rec.status == "error"):
                pending.append(trial)
        done = total - len(pending)
        if progress is not None:
            progress(done, total)
        if pending:
            n = min(workers or os.cpu_count() or 1, len(pending))
            args = (sweep.base_scenario.to_dict(), str(out), sweep.scenario, retry_failed)
            run = _run_dask if backend == "dask" else _run_local
            for _ in run(pending, args, n, address):
                done += 1
                if progress is not None:
                    progress(done, total)
        results = load_results(out, [t.trial_id for t in trials])
        table = summarize(results, sweep)
        summary_csv = out / "summary.csv"
        atomic_write_bytes(summary_csv, table.to_csv(index=False).encode())
        plots = plot_sweep(results, sweep, out / "plots")
    status = list(results["status"])
    failed = tuple(t for t, s in zip(results["trial_id"], status) if s == "error")
    return SweepSummary(
        out_dir=out,
        n_trials=total,
        n_ok=status.count("ok"),
        n_error=len(failed),
        n_skipped=total - len(pending),
        n_run=len(pending),
        n_stale_cleaned=n_stale,
        wall_time_s=time.perf_counter() - t0,
        summary_csv=summary_csv,
        plots=tuple(plots),
        failed=failed,
        table=table,
    )


def _run_local(
    pending: Sequence[Trial], args: tuple[Any, ...], n_workers: int, address: str | None
) -> Any:
    """Yield each finished trial's record, from a pool of ``n_workers`` spawned processes."""
    scenario, out, label, retry = args
    # spawn: no fork of a process that may hold threads (pyarrow, Dask) or locks
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=n_workers, mp_context=context)
    try:
        futures = [pool.submit(run_trial, t, scenario, out, label, retry) for t in pending]
        for future in as_completed(futures):
            yield future.result()
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _run_dask(
    pending: Sequence[Trial], args: tuple[Any, ...], n_workers: int, address: str | None
) -> Any:
    """Yield each finished trial's record, from a Dask cluster (given, or a LocalCluster)."""
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise ConfigError(
            'the dask backend needs dask[distributed]: pip install "dualarm[cluster]"'
        ) from None
    scenario, out, label, retry = args
    cluster = None
    try:
        if address is None:
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)  # fmt: skip
            client = Client(cluster)
        else:
            try:
                client = Client(address, timeout=30)
            except (OSError, TimeoutError) as exc:
                raise ConfigError(
                    f"cannot connect to the Dask scheduler at {address!r}: {exc}"
                ) from None
        with client:
            token = os.urandom(4).hex()
            futures = [
                client.submit(
                    run_trial,
                    t,
                    scenario,
                    out,
                    label,
                    retry,
                    pure=False,
                    key=f"dualarm-trial-{t.trial_id}-{token}",
                )  # fmt: skip
                for t in pending
            ]
            for future in dask_completed(futures):
                yield future.result()
    finally:
        if cluster is not None:
            cluster.close()


# ---------------------------------------------------------------------- summary and plots


def summarize(results: pd.DataFrame, sweep: Sweep) -> pd.DataFrame:
    """Mean and std over seeds of :data:`SUMMARY_METRICS`, per controller x grid point.

    Args:
        results: :func:`~dualarm.experiments.store.load_results` of the sweep.
        sweep: the sweep (its grid keys are the grouping columns).

    Returns:
        One row per controller and grid point that has finished trials, in sweep order:
        ``controller``, the grid keys, ``n_trials``, ``n_ok``, ``n_error``, then
        ``<metric>_mean`` and ``<metric>_std`` (over the ok trials; std is the sample std,
        NaN for a single seed).
    """
    import pandas as pd

    keys = ["controller", *sweep.grid]
    metrics = [m for m in SUMMARY_METRICS if m in results.columns]
    columns = [*keys, "n_trials", "n_ok", "n_error"]
    columns += [f"{m}_{s}" for m in metrics for s in ("mean", "std")]
    if results.empty:
        return pd.DataFrame(columns=columns)
    rows = []
    for group, frame in results.groupby(keys, sort=False, dropna=False):
        ok = frame[frame["status"] == "ok"]
        row = dict(zip(keys, group if isinstance(group, tuple) else (group,)))
        row.update(n_trials=len(frame), n_ok=len(ok), n_error=len(frame) - len(ok))
        for m in metrics:
            row[f"{m}_mean"] = float(ok[m].mean()) if len(ok) else math.nan
            row[f"{m}_std"] = float(ok[m].std()) if len(ok) else math.nan
        rows.append(row)
    return pd.DataFrame(rows, columns=columns)


def _is_numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _file_stem(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", key)


def plot_sweep(
    results: pd.DataFrame, sweep: Sweep, plots_dir: str | os.PathLike[str]
) -> list[Path]:
    """Draw :data:`PLOT_METRICS` against each grid key, one line per controller.

    Each point is the mean over the ok trials at that key value (over seeds and every other
    grid key). Numeric keys are drawn on a numeric axis; others (lists, strings) as
    categories in the sweep's order (labelled by value, or by index ``#i`` when there are
    more than six). With no grid, one bar chart per controller is drawn
    (``plots/controllers.png``).

    Returns:
        The PNG files written, ``plots_dir/<grid key>.png``.
    """
    from matplotlib.figure import Figure

    from dualarm.experiments.store import _cell

    folder = Path(plots_dir)
    folder.mkdir(parents=True, exist_ok=True)
    ok = results[results["status"] == "ok"] if len(results) else results
    metrics = [m for m in PLOT_METRICS if m in ok.columns]
    written: list[Path] = []
    if not metrics:
        return written
    items = list(sweep.grid.items()) or [("controller", sweep.controllers)]
    for key, values in items:
        fig = Figure(figsize=(5.0 * len(metrics), 3.8), layout="constrained")
        axes = fig.subplots(1, len(metrics), squeeze=False)[0]
        cells = [_cell(v) for v in values]
        numeric = _is_numeric(cells)
        xs = sorted(cells) if numeric else list(range(len(cells)))
        for ax, metric in zip(axes, metrics):
            if key == "controller":
                means = [ok.loc[ok["controller"] == c, metric].mean() for c in cells]
                ax.bar(range(len(cells)), means)
                ax.set_xticks(range(len(cells)), [str(c) for c in cells])
            else:
                for controller in sweep.controllers:
                    sub = ok[ok["controller"] == controller]
                    order = sorted(cells) if numeric else cells
                    ys = [sub.loc[sub[key] == c, metric].mean() if len(sub) else math.nan
                          for c in order]  # fmt: skip
                    ax.plot(xs, ys, marker="o", label=controller)
                if not numeric:
                    if len(cells) <= 6:
                        labels = [textwrap.fill(_short(v, 200), 28) for v in values]
                    else:
                        labels = [f"#{i}" for i in range(len(cells))]  # in sweep order
                    ax.set_xticks(xs, labels, fontsize=7)
                ax.set_xlabel(key)
                ax.legend(fontsize=8)
            if metric == "accel_peak_ratio":
                ax.axhline(1.0, color="grey", ls="--", lw=0.8)
            ax.set_ylabel(metric)
            ax.grid(True, alpha=0.3)
        fig.suptitle(f"{sweep.name}: mean over seeds" + ("" if key == "controller"
                     else " and the other grid keys"), fontsize=10)  # fmt: skip
        path = folder / f"{_file_stem(key)}.png"
        atomic_write(path, functools.partial(fig.savefig, dpi=110, format="png"))
        written.append(path)
    return written


# ---------------------------------------------------------------------- CLI entry


def sweep_main(
    sweep_file: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    backend: str = "local",
    address: str | None = None,
    workers: int | None = None,
    retry_failed: bool = False,
    console: Console | None = None,
) -> SweepSummary:
    """``dualarm sweep``: run a sweep file with a progress bar, then print a summary table.

    Raises:
        ConfigError: a bad sweep file or run option (see :func:`run_sweep`).
    """
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.table import Table

    console = console or Console()
    sweep = Sweep.from_toml(sweep_file)
    _check_run_args(backend, workers, address)
    n = len(sweep.trials())
    n_workers = workers or os.cpu_count() or 1
    where = address or (f"LocalCluster of {n_workers}" if backend == "dask" else f"{n_workers}")
    where += " workers" if address is None else ""
    console.print(
        f"sweep [bold]{sweep.name}[/bold]: {len(sweep.controllers)} controllers x "
        f"{n // (len(sweep.controllers) * len(sweep.seeds))} grid points x "
        f"{len(sweep.seeds)} seeds = {n} trials on {backend} ({where}) -> {out_dir}",
        highlight=False,
    )
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=console) as bar:  # fmt: skip
        job = bar.add_task("trials", total=n)
        summary = run_sweep(sweep, out_dir, backend=backend, workers=workers, address=address,
                            retry_failed=retry_failed,
                            progress=lambda done, total: bar.update(job, completed=done,
                                                                    total=total))  # fmt: skip
    table = Table(title=f"{sweep.name}: mean +- std over seeds")
    table.add_column("controller")
    tails = [key.rsplit(".", 1)[-1] for key in sweep.grid]
    for key, tail in zip(sweep.grid, tails):
        table.add_column(tail if tails.count(tail) == 1 else key, overflow="fold")
    table.add_column("ok", justify="right")
    headers = {"tracking_error_max_rad": "track err max [rad]",
               "accel_peak_ratio": "accel peak / a_max",
               "accel_limit_violations": "accel violations"}  # fmt: skip
    shown = [m for m in headers if f"{m}_mean" in summary.table.columns]
    for metric in shown:
        table.add_column(headers[metric], justify="right")
    for _, row in summary.table.iterrows():
        cells = [str(row["controller"]), *(str(row[k]) for k in sweep.grid)]
        cells.append(f"{row['n_ok']}/{row['n_trials']}")
        for metric in shown:
            mean, std = row[f"{metric}_mean"], row[f"{metric}_std"]
            cells.append("-" if math.isnan(mean) else
                         f"{mean:.4g}" + ("" if math.isnan(std) else f" +- {std:.2g}"))  # fmt: skip
        table.add_row(*cells)
    console.print(table)
    if summary.failed:
        console.print(f"[yellow]{summary.n_error} trial(s) failed:[/yellow]")
        store = TrialStore(summary.out_dir)
        for trial_id in summary.failed:
            rec = store.record(trial_id)
            message = (rec.error or "").splitlines()[0] if rec is not None else ""
            kind = rec.error_type if rec is not None else "?"
            console.print(f"  {trial_id}: {kind}: {message}")
    console.print(
        f"{summary.n_run} run, {summary.n_skipped} already finished, {summary.n_ok} ok, "
        f"{summary.n_error} failed in {summary.wall_time_s:.1f} s; wrote {summary.summary_csv}"
        + (f" and {len(summary.plots)} plots in {summary.plots[0].parent}" if summary.plots else "")
    )
    return summary
