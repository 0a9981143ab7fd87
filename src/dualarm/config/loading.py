"""Scenario files: shipped names, ``extends`` chains, and :func:`load_scenario_file`.

A file is read as a raw table; the paths it names (``robot.name``, ``gains``, ``extends``) are
resolved against its folder; the parent it ``extends`` is merged under it (recursively); the
gains file is merged under its ``[controllers]``; then overrides and validation
(:meth:`ScenarioModel.from_dict` of the model asked for: :func:`dualarm.load_scenario` asks for
the composed :class:`dualarm.scenario.Scenario`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from dualarm._schema import format_value
from dualarm.config.gains import gains_path, merge_gains
from dualarm.config.model import ScenarioModel
from dualarm.config.sections import is_robot_file
from dualarm.config.tables import DATA_DIR, deep_merge, names_a_file, read_toml
from dualarm.errors import ConfigError

__all__ = ["SCENARIO_DIR", "list_scenarios", "load_scenario_file"]

SCENARIO_DIR = DATA_DIR / "scenarios"
"""The folder of the scenarios shipped with the package (``dualarm/data/scenarios/*.toml``)."""

ScenarioT = TypeVar("ScenarioT", bound=ScenarioModel)


def list_scenarios() -> tuple[str, ...]:
    """Names of the scenarios shipped with the package, sorted."""
    return tuple(sorted(p.stem for p in SCENARIO_DIR.glob("*.toml")))


def _scenario_path(name_or_path: str | Path, folder: Path | None = None) -> Path:
    """The file of a shipped scenario name, or a path (relative to ``folder`` if given)."""
    text = str(name_or_path)
    if isinstance(name_or_path, Path) or names_a_file(text):
        path = Path(name_or_path).expanduser()
        if folder is not None:
            path = (folder / path).resolve()
        if not path.is_file():
            raise ConfigError(f"scenario file not found: {path}")
        return path
    shipped = list_scenarios()
    if text not in shipped:
        raise ConfigError(
            f"unknown scenario {text!r}; shipped scenarios: {', '.join(shipped)}, or a path to "
            "a .toml file"
        )
    return SCENARIO_DIR / f"{text}.toml"


def _read_file(path: Path) -> dict[str, Any]:
    """One file's raw table, its relative ``robot.name`` and ``gains`` made absolute."""
    raw = read_toml(path)
    folder = path.resolve().parent
    robot = raw.get("robot")
    if isinstance(robot, dict) and isinstance(robot.get("name"), str):
        name = robot["name"]
        if is_robot_file(name) and not Path(name).expanduser().is_absolute():
            robot["name"] = str((folder / name).resolve())
    if "gains" in raw:
        raw["gains"] = str(gains_path(raw["gains"], folder, path.name))
    return raw


def _parent(raw: dict[str, Any], path: Path) -> Path | None:
    """The file ``raw`` extends (its ``extends`` key removed), or None."""
    if "extends" not in raw:
        return None
    ref = raw.pop("extends")
    if not isinstance(ref, str) or not ref:
        raise ConfigError(
            f"{path.name}: extends must be a shipped scenario name or a path to a .toml file; "
            f"got {format_value(ref)}"
        )
    try:
        return _scenario_path(ref, path.resolve().parent)
    except ConfigError as exc:
        raise ConfigError(f"{path.name}: extends {ref!r}: {exc}") from None


def _extended(path: Path, chain: tuple[Path, ...]) -> dict[str, Any]:
    """The raw table of ``path`` merged over the one it extends, recursively.

    ``chain`` holds the files that extend ``path``, to catch a cycle.
    """
    here = path.resolve()
    if here in chain:
        names = " -> ".join(p.name for p in (*chain, here))
        raise ConfigError(f"circular extends: {names}")
    raw = _read_file(path)
    parent = _parent(raw, path)
    if parent is None:
        return raw
    return deep_merge(_extended(parent, (*chain, here)), raw)


def load_scenario_file(
    model: type[ScenarioT], name_or_path: str | Path, overrides: Mapping[str, Any] | None = None
) -> ScenarioT:
    """Load a shipped scenario by name (see :func:`list_scenarios`) or a TOML file as ``model``.

    Args:
        model: the scenario model to validate it as (its sections, its gains files).
        name_or_path: "paper-nominal", "paper-vibration", "baxter-handling", ..., or a path to
            a ``.toml`` file.
        overrides: dotted keys to values, e.g. ``{"task.box_mass_kg": 5.0,
            "disturbance.vibration.amplitude_mps2": 0.8, "controllers.composite.gamma": 500.0}``,
            applied to the resolved table (``extends`` and ``gains`` merged in) before
            validation (use :func:`parse_override` for ``key=value`` text). A relative
            ``robot.name`` path in a file is resolved against that file's folder; one given as
            an override against the working directory.

    Raises:
        ConfigError: unknown name (listing the shipped ones), missing file, malformed TOML
            (file, line and column), an unknown or missing parent or a circular ``extends``
            chain (naming the chain), an unknown gains name (listing the shipped ones) or a
            gains file for another robot, an override key that is not a field (listing the
            valid keys at that level), or any invalid field (file, dotted field, allowed
            values).
    """
    path = _scenario_path(name_or_path)
    raw = merge_gains(_extended(path, ()), path.name, model.gains_model, model.tuned_model)
    return model.from_dict(raw, source=path, overrides=overrides)
