"""Gains files: the tuned controller gains of one robot, shared by its scenarios.

A gains file (``data/gains/<robot>-gains.toml`` for the shipped ones) says which
robot its gains are for and holds one ``[controllers.NAME]`` table per tuned controller::

    robot = "sda10"             # a built-in robot, or a description file relative to this one
    [controllers.composite]     # parameters of make_controller("composite", ...)
    lam = 20.0

A scenario names it with ``gains = "sda10"`` (a shipped name, see :func:`list_gains`) or a
path relative to the scenario file; its own ``[controllers.NAME]`` keys override the file's key
by key.

Beside a gains file may lie its *tuned* file (:func:`tuned_path`: ``sda10-gains.toml`` ->
``sda10-tuned.toml``), written by ``dualarm tune``: the best feasible gains of each tuned
controller (``[controllers.NAME]``), their provenance (``[provenance.NAME]``: study, budget,
objective, scenarios, seeds, sampler, Optuna version, commit) and the tuned composite
variants (``[variants."LABEL"]``). Its controller tables go over the gains file's, key by key
(the hand-written, commented file is never rewritten); a scenario's own keys go over both.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, TypeVar

from pydantic import Field, StrictStr, ValidationError

from dualarm._schema import Section, format_value
from dualarm.config.messages import format_errors
from dualarm.config.paths import ConfigRoot
from dualarm.config.sections import RobotSection, is_robot_file
from dualarm.config.tables import DATA_DIR, deep_merge, names_a_file, read_toml
from dualarm.errors import ConfigError

__all__ = [
    "GAINS_DIR",
    "GAINS_SUFFIX",
    "TUNED_SUFFIX",
    "GainsFileBase",
    "TunedFileBase",
    "gains_path",
    "list_gains",
    "merge_gains",
    "read_gains_file",
    "read_tuned_file",
    "tuned_path",
    "tuned_variant_params",
]

GAINS_DIR = DATA_DIR / "gains"
"""The folder of the gains files shipped with the package (``dualarm/data/gains``)."""

GAINS_SUFFIX = "-gains.toml"
"""How a shipped gains file's name ends: ``<robot>-gains.toml``."""

TUNED_SUFFIX = "-tuned.toml"
"""How a tuned file's name ends: ``<robot>-tuned.toml`` beside ``<robot>-gains.toml``."""

ProvenanceValue = bool | int | float | str | list[str] | list[int] | list[float]


class GainsFileBase(ConfigRoot):
    """A gains file: its robot and its controller tables.

    Its ``controllers`` are checked against the controllers by the subclass that knows them
    (:class:`dualarm.scenario.GainsFile`); here they are any table of tables.

    Attributes:
        robot: the robot the gains are tuned for: a built-in robot name, or a path to its
            ``.urdf`` / MJCF ``.xml`` file (relative to the gains file).
        description: free text.
        controllers: ``{controller: {parameter: value}}``, as a scenario's ``controllers``.
    """

    robot: Annotated[StrictStr, Field(min_length=1)]
    description: StrictStr = ""
    controllers: dict[str, dict[str, Any]] = {}


class TunedVariant(Section):
    """One tuned variant of a controller (e.g. a composite on another model).

    Attributes:
        controller: the controller's registry name.
        model: the dynamics the variant believes in ("nominal" or "fuzzy").
        params: the tuned parameters (on top of the variant's own).
    """

    controller: StrictStr
    model: StrictStr = "nominal"
    params: dict[str, bool | int | float | str | list[bool | int | float | str]] = {}


class TunedFileBase(ConfigRoot):
    """A tuned file (written by ``dualarm tune``; see the module docstring).

    As :class:`GainsFileBase`, its ``controllers`` are checked by the subclass that knows the
    controllers (:class:`dualarm.scenario.TunedFile`).

    Attributes:
        robot: the robot, as its gains file says.
        controllers: ``{controller: {parameter: value}}``, the tuned gains.
        provenance: ``{table: {field: value}}``: how each table was tuned.
        variants: ``{label: TunedVariant}``, tuned variants that are not a controller's
            default (the composite on the fuzzy model, ...).
    """

    robot: Annotated[StrictStr, Field(min_length=1)]
    controllers: dict[str, dict[str, Any]] = {}
    provenance: dict[str, dict[str, ProvenanceValue]] = {}
    variants: dict[str, TunedVariant] = {}


def tuned_path(gains_file: Path) -> Path:
    """The tuned file beside a gains file: ``X-gains.toml`` -> ``X-tuned.toml``."""
    name = gains_file.name
    stem = name[: -len(GAINS_SUFFIX)] if name.endswith(GAINS_SUFFIX) else gains_file.stem
    return gains_file.with_name(stem + TUNED_SUFFIX)


GainsT = TypeVar("GainsT", bound=GainsFileBase)
TunedT = TypeVar("TunedT", bound=TunedFileBase)


def read_tuned_file(path: Path, model: type[TunedT]) -> TunedT:
    """The tuned file at ``path``, validated as ``model``.

    Raises:
        ConfigError: malformed TOML, an unknown field, controller or parameter, a bad value.
    """
    raw = read_toml(path, what="tuned gains")
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(format_errors(exc, path.name, model, what="tuned file")) from None


def tuned_variant_params(robot: str, label: str) -> dict[str, Any]:
    """The tuned parameters of variant ``label`` in a shipped robot's tuned file ({}: none)."""
    path = GAINS_DIR / f"{robot}{TUNED_SUFFIX}"
    if not path.is_file():
        return {}
    variant = read_tuned_file(path, TunedFileBase).variants.get(label)
    return {} if variant is None else dict(variant.params)


def list_gains() -> tuple[str, ...]:
    """Names of the gains files shipped with the package (their robots), sorted."""
    return tuple(sorted(p.name[: -len(GAINS_SUFFIX)] for p in GAINS_DIR.glob(f"*{GAINS_SUFFIX}")))


def gains_path(ref: Any, folder: Path, label: str) -> Path:
    """The gains file that a scenario's ``gains = ref`` names.

    Args:
        ref: a shipped name (:func:`list_gains`) or a path, relative to ``folder``.
        folder: the folder of the scenario file that says it.
        label: that file's name, for the messages.

    Raises:
        ConfigError: not a non-empty string, an unknown name (listing the shipped ones), or a
            file that does not exist.
    """
    shipped = list_gains()
    if not isinstance(ref, str) or not ref:
        raise ConfigError(
            f"{label}: gains must be a shipped gains name ({', '.join(shipped)}) or a path to "
            f"a .toml file; got {format_value(ref)}"
        )
    if names_a_file(ref):
        path = (folder / Path(ref).expanduser()).resolve()
        if not path.is_file():
            raise ConfigError(f"{label}: gains {ref!r}: gains file not found: {path}")
        return path
    if ref not in shipped:
        raise ConfigError(
            f"{label}: unknown gains {ref!r}; shipped gains: {', '.join(shipped)}, or a path "
            "to a .toml file"
        )
    return GAINS_DIR / f"{ref}{GAINS_SUFFIX}"


def read_gains_file(path: Path, model: type[GainsT]) -> GainsT:
    """The gains file at ``path``, validated as ``model``.

    Raises:
        ConfigError: malformed TOML, an unknown field, controller or parameter (file, dotted
            field, valid names), or a bad value.
    """
    raw = read_toml(path, what="gains")
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        raise ConfigError(format_errors(exc, path.name, model, what="gains file")) from None


def _same_robot(scenario_robot: str, gains_robot: str, gains_file: Path) -> bool:
    if not is_robot_file(gains_robot):
        return scenario_robot == gains_robot
    if not is_robot_file(scenario_robot):
        return False
    mine = (gains_file.parent / Path(gains_robot).expanduser()).resolve()
    return Path(scenario_robot).expanduser().resolve() == mine


def merge_gains(
    raw: Mapping[str, Any],
    label: str,
    gains_model: type[GainsFileBase] = GainsFileBase,
    tuned_model: type[TunedFileBase] = TunedFileBase,
) -> dict[str, Any]:
    """A resolved scenario table: the gains file ``raw["gains"]`` names merged in.

    The gains file's ``[controllers.NAME]`` tables go under the scenario's own, key by key;
    ``gains`` itself is dropped. ``raw`` (not modified) holds the gains file's absolute path,
    as :func:`gains_path` gives it. The gains file and its tuned file are validated as
    ``gains_model`` and ``tuned_model``.

    Raises:
        ConfigError: the gains file is invalid, or is for another robot than the scenario's
            ``[robot] name`` (the message names both robots and the file).
    """
    out = dict(raw)
    if "gains" not in out:
        return out
    path = Path(out.pop("gains"))
    gains = read_gains_file(path, gains_model)
    robot = out.get("robot", {})
    name = robot.get("name", RobotSection().name) if isinstance(robot, Mapping) else None
    if isinstance(name, str) and not _same_robot(name, gains.robot, path):
        raise ConfigError(
            f"{label}: the gains file {path.name} ({path}) is for robot {gains.robot!r}, but "
            f"the scenario's robot is {name!r}; name that robot's gains (shipped: "
            f"{', '.join(list_gains())}) or a gains file for it"
        )
    tables: Mapping[str, Any] = gains.controllers
    tuned_file = tuned_path(path)
    if tuned_file.is_file():
        tuned = read_tuned_file(tuned_file, tuned_model)
        if tuned.robot != gains.robot:
            raise ConfigError(
                f"{label}: the tuned file {tuned_file.name} is for robot {tuned.robot!r}, but "
                f"its gains file {path.name} is for {gains.robot!r}"
            )
        tables = deep_merge(tables, tuned.controllers)
    own = out.get("controllers", {})
    if isinstance(own, Mapping):  # anything else is reported by the validation
        out["controllers"] = deep_merge(tables, own)
    return out
