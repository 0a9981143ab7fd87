"""Overrides: dotted keys set in the raw scenario table before validation (``--set k=v``).

An override is checked against the schema as it is applied (an unknown key lists the valid
keys at its level) and then validated exactly like the file.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any, NamedTuple

from dualarm._schema import format_value
from dualarm.config.paths import ConfigRoot, task_kind, valid_children
from dualarm.config.tables import deep_copy
from dualarm.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

__all__ = ["Override", "apply_overrides", "parse_override"]


class Override(NamedTuple):
    """One ``--set key=value``: a dotted key and its parsed TOML value."""

    key: str
    value: Any


def parse_override(text: str) -> Override:
    """Parse ``"a.b.c=value"`` (the CLI's ``--set``) into ``(key, value)``.

    The value is read as a TOML value (``1.5``, ``200``, ``true``, ``"text"``, ``[0, 0, 1]``);
    anything that is not valid TOML is taken as a bare string (``robot.name=baxter``).

    Raises:
        ConfigError: no ``=``, an empty key or key part, or a line break in the value.
    """
    if "=" not in text:
        raise ConfigError(f"override {text!r} must be KEY=VALUE, e.g. task.box_mass_kg=5.0")
    key, raw = (s.strip() for s in text.split("=", 1))
    parts = key.split(".")
    if not key or any(not p.strip() for p in parts):
        raise ConfigError(
            f"override {text!r}: the key must be dotted field names, e.g. "
            "disturbance.vibration.amplitude_mps2"
        )
    if "\n" in raw or "\r" in raw:
        raise ConfigError(f"override {key!r}: the value must be on one line")
    key = ".".join(p.strip() for p in parts)
    try:
        value = tomllib.loads(f"value = {raw}")["value"]
    except tomllib.TOMLDecodeError:
        value = raw
    return Override(key, value)


def _check_part(
    root: type[ConfigRoot], raw: Mapping[str, Any], key: str, depth: int, label: str
) -> None:
    """Raise unless part ``depth`` of the dotted ``key`` is a valid key at its level."""
    parts = tuple(key.split("."))
    part, parent = parts[depth], ".".join(parts[:depth])
    kind = task_kind(root, raw)
    if parts[0] == "task" and kind not in root.task_sections():
        return  # an unknown task kind has no schema to check against: validation reports it
    valid = valid_children(root, parts[:depth], kind)
    if valid is None:
        raise ConfigError(
            f"{label}: override {key!r}: {parent} is a value, not a table; set {parent!r} itself"
        )
    if part not in valid:
        where = f"[{parent}]" if parent else "the top level"
        raise ConfigError(
            f"{label}: override {key!r}: unknown key {part!r}; valid keys of {where}: "
            f"{', '.join(valid)}"
        )


def _set(root: type[ConfigRoot], raw: dict[str, Any], key: str, value: Any, label: str) -> None:
    """Set one dotted key in ``raw`` (in place), creating the tables on its way."""
    if not isinstance(key, str) or not key:
        raise ConfigError(f"override key must be a non-empty dotted string, got {key!r}")
    parts = key.split(".")
    table = raw
    for depth, part in enumerate(parts[:-1]):
        _check_part(root, raw, key, depth, label)
        child = table.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(
                f"{label}: override {key!r}: {'.'.join(parts[: depth + 1])} in the file is "
                f"{format_value(child)}, not a table"
            )
        table = child
    _check_part(root, raw, key, len(parts) - 1, label)
    table[parts[-1]] = deep_copy(value)


def apply_overrides(
    root: type[ConfigRoot], raw: dict[str, Any], overrides: Mapping[str, Any], label: str
) -> tuple[str, ...]:
    """Set each dotted key of ``overrides`` in ``raw`` (in place), checked against ``root``.

    Returns:
        The keys applied.

    Raises:
        ConfigError: ``overrides`` is not a mapping, a key is not a dotted string, names no
            field (the message lists the valid keys at its level), or goes below a value.
    """
    if not isinstance(overrides, Mapping):
        raise ConfigError(
            f"overrides must be a mapping of dotted keys to values, got {overrides!r}"
        )
    for key, value in overrides.items():
        _set(root, raw, key, value, label)
    return tuple(overrides)
