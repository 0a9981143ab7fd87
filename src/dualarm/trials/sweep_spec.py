"""Sweep files: a grid of controllers x scenario overrides x seeds, validated up front.

A sweep file (TOML)::

    name = "vibration-grid"
    scenario = "paper-vibration"      # a shipped name, or a path relative to this file
    controllers = ["composite", "pid"]
    seeds = [0, 1]                    # or seeds = 2, meaning [0, 1]
    plugins = ["my_lab.controllers"]  # optional: modules to import first (own controllers)
    [base]                            # overrides applied to every trial (optional)
    "task.dwell_s" = 0.2
    [grid]                            # the cartesian product of these dotted keys
    "disturbance.vibration.amplitude_mps2" = [0.0, 0.5, 1.0, 1.5]
    "disturbance.vibration.frequency_hz" = [1.0, 5.0, 10.0]

Keys of ``[base]`` and ``[grid]`` are scenario fields as dotted keys (quoted, or as nested
tables). Every trial's scenario is built and validated when the sweep is made, so a bad key
or value fails before anything runs; what only fails at run time (an unreachable waypoint, a
diverging simulation) is recorded as that trial's error and the sweep goes on.

``plugins`` are importable module names (on the ``PYTHONPATH``), imported before the sweep
is validated and by every worker before it runs a trial: a plugin adds, for example, a
controller of one's own (:func:`dualarm.control.register_controller`) that ``controllers``
then names.

Each trial has a content-derived id, ``<controller>-s<seed>-<12 hex digits>``
(:func:`dualarm.trials.engine.trial_id`): the digits are a SHA-256 of the controller, the
seed and the trial's fully resolved scenario (its name and description left out). Reruns,
reordered grids and grids extended with new values map to the same ids, so finished trials
are found again; a changed scenario file gives new ids.
"""

from __future__ import annotations

import itertools
import json
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dualarm.config import list_scenarios
from dualarm.config.tables import names_a_file
from dualarm.control import CONTROLLERS
from dualarm.errors import ConfigError
from dualarm.scenario import Scenario, load_scenario
from dualarm.trials.engine import Trial, canonical, load_plugins

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

__all__ = ["SWEEP_FIELDS", "Sweep"]

SWEEP_FIELDS = (
    "name",
    "description",
    "scenario",
    "controllers",
    "seeds",
    "base",
    "grid",
    "plugins",
)


def _plain(value: Any) -> Any:
    """A deep copy with tuples as lists and mappings as dicts (JSON data)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def short_repr(value: Any, width: int = 60) -> str:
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
        plugins: modules imported (in this process and in every worker) before anything
            else, e.g. to register a controller of one's own.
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
    plugins: tuple[str, ...] = ()
    source: str | None = field(default=None, compare=False)
    _scenario: Scenario = field(init=False, repr=False, compare=False)
    _trials: tuple[Trial, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        label = self.label
        if not isinstance(self.name, str) or not self.name.strip():
            raise ConfigError(f"{label}: name must be a non-empty string, got {self.name!r}")
        if not isinstance(self.description, str):
            raise ConfigError(f"{label}: description must be a string, got {self.description!r}")
        object.__setattr__(self, "plugins", load_plugins(self.plugins, f"{label}: plugins"))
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
                ``scenario``, ``controllers``, ``seeds`` (default ``[0]``), ``base``, ``grid``,
                ``plugins``.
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
        if isinstance(scenario, str) and names_a_file(scenario):
            folder = Path(source).expanduser().resolve().parent if source is not None else None
            path = Path(scenario).expanduser()
            if folder is not None and not path.is_absolute():
                path = folder / path
            scenario = str(path.resolve())
        for key in ("base", "grid"):
            if key in data and not isinstance(data[key], Mapping):
                raise ConfigError(
                    f"{label}: [{key}] must be a table of dotted scenario keys, got "
                    f"{short_repr(data[key])}"
                )
        default_name = Path(source).stem if source is not None else "sweep"
        return cls(
            name=data.get("name", default_name),
            description=data.get("description", ""),
            scenario=scenario,
            controllers=data["controllers"],
            seeds=data.get("seeds", (0,)),
            base=data.get("base", {}),
            grid=data.get("grid", {}),
            plugins=data.get("plugins", ()),
            source=None if source is None else str(source),
        )

    @property
    def label(self) -> str:
        """The sweep file's name (or ``<sweep>``), as messages name it."""
        return Path(self.source).name if self.source else "<sweep>"

    @staticmethod
    def _check_scenario(label: str, value: Any) -> str:
        shipped = list_scenarios()
        if not isinstance(value, str) or not value:
            raise ConfigError(
                f"{label}: scenario must be a shipped scenario name ({', '.join(shipped)}) or "
                f"a path to a .toml file, got {value!r}"
            )
        if names_a_file(value):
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
        valid = ", ".join(CONTROLLERS)
        if isinstance(value, str) or not isinstance(value, Sequence) or not value:
            raise ConfigError(
                f"{label}: controllers must be a non-empty list of controller names "
                f"(valid: {valid}), got {short_repr(value)}"
            )
        for name in value:
            if not isinstance(name, str) or name not in CONTROLLERS:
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
                f"of ints >= 0, got {short_repr(value)}"
            )
        dup = sorted({v for v in value if list(value).count(v) > 1})
        if dup:
            raise ConfigError(f"{label}: seeds: repeated {', '.join(map(str, dup))}")
        return tuple(int(v) for v in value)

    @staticmethod
    def _check_base(label: str, value: Any) -> dict[str, Any]:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{label}: [base] must be a table, got {short_repr(value)}")
        base = _flatten(value)
        for key, item in base.items():
            try:
                canonical(_plain(item))
            except (TypeError, ValueError):
                raise ConfigError(
                    f"{label}: [base] {key!r} = {item!r}: values must be numbers, strings, "
                    "booleans, lists or tables (no NaN, no dates)"
                ) from None
        return {k: _plain(v) for k, v in base.items()}

    @staticmethod
    def _check_grid(label: str, value: Any, base: Mapping[str, Any]) -> dict[str, tuple[Any, ...]]:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{label}: [grid] must be a table, got {short_repr(value)}")
        grid: dict[str, tuple[Any, ...]] = {}
        for key, values in _flatten(value).items():
            where = f"{label}: [grid] {key!r}"
            if key in base:
                raise ConfigError(f"{where}: the key is also set in [base]; set it in one place")
            if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
                raise ConfigError(
                    f"{where}: must be a non-empty list of the values to sweep, got "
                    f"{short_repr(values)} (for one value, put it in [base])"
                )
            seen: dict[str, Any] = {}
            for item in values:
                try:
                    text = canonical(_plain(item))
                except (TypeError, ValueError):
                    raise ConfigError(
                        f"{where}: value {item!r}: values must be numbers, strings, booleans, "
                        "lists or tables (no NaN, no dates)"
                    ) from None
                if text in seen:
                    raise ConfigError(f"{where}: value {short_repr(item)} appears more than once")
                seen[text] = item
            grid[key] = tuple(_plain(v) for v in values)
        return grid

    def _build_trials(self, label: str) -> tuple[Scenario, tuple[Trial, ...]]:
        """Build every trial's scenario (validating it) and derive the trial ids."""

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
            text = ", ".join(f"{k} = {short_repr(v, 30)}" for k, v in zip(keys, point))
            try:
                resolved = scn.with_overrides(overrides)
            except ConfigError as exc:
                raise fail(f"[grid] point ({text})" if keys else "[base]", exc) from None
            for controller in self.controllers:
                for seed in self.seeds:
                    trial = Trial.for_scenario(
                        controller,
                        seed,
                        resolved,
                        _plain(overrides),
                        self.scenario,
                        plugins=self.plugins,
                    )
                    if trial.trial_id in owner:
                        raise ConfigError(
                            f"{label}: grid points ({owner[trial.trial_id]}) and ({text}) give "
                            "the same scenario; remove one of the values"
                        )
                    owner[trial.trial_id] = text
                    trials.append(trial)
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
            **({"plugins": list(self.plugins)} if self.plugins else {}),
            "trial_ids": [t.trial_id for t in self._trials],
        }

    def __hash__(self) -> int:
        return hash(canonical(self.to_dict()))

    def __repr__(self) -> str:
        return (
            f"Sweep(name={self.name!r}, scenario={self.scenario!r}, "
            f"controllers={self.controllers}, seeds={self.seeds}, grid={list(self.grid)}, "
            f"trials={len(self._trials)})"
        )
