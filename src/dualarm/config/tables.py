"""Raw TOML tables, before validation: reading a file, copying and deep-merging tables."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from dualarm.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

__all__ = ["DATA_DIR", "deep_copy", "deep_merge", "names_a_file", "read_toml"]

DATA_DIR = Path(__file__).resolve().parents[1] / "data"
"""The package's shipped configuration: ``scenarios/*.toml`` and ``gains/`` (each robot's
gains file, its tuned file and the record of the protocol that tuned it)."""


def read_toml(path: Path, what: str = "scenario") -> dict[str, Any]:
    """The raw table of a TOML file.

    Raises:
        ConfigError: malformed TOML (file, line and column) or an unreadable file; ``what``
            names the kind of file in the message.
    """
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path.name}: malformed TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path.name}: cannot read the {what} file: {exc}") from None


def names_a_file(text: str) -> bool:
    """Whether a reference to a TOML file is a path (``x.toml``, ``dir/x``), not a name."""
    return text.endswith(".toml") or "/" in text or "\\" in text


def deep_copy(value: Any) -> Any:
    """A copy of nested tables and lists (mappings become dicts, tuples lists)."""
    if isinstance(value, Mapping):
        return {k: deep_copy(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [deep_copy(v) for v in value]
    return value


def deep_merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """``top`` merged over ``base``, as a new table; neither argument is modified.

    Tables merge key by key, recursively; any other value of ``top`` (a list included)
    replaces ``base``'s whole. Keys keep ``base``'s order, new keys of ``top`` follow.
    """
    out: dict[str, Any] = deep_copy(base)
    for key, value in top.items():
        below = out.get(key)
        if isinstance(value, Mapping) and isinstance(below, Mapping):
            out[key] = deep_merge(below, value)
        else:
            out[key] = deep_copy(value)
    return out
