"""Writing a study's best gains into the robot's tuned file, with their provenance.

The hand-written gains file (``<robot>-gains.toml``, commented) is never rewritten: the best
feasible gains go into the tuned file beside it (``<robot>-tuned.toml``,
:func:`dualarm.config.gains.tuned_path`), which the gains loader merges over the
gains file key by key, so every scenario naming the robot's gains, and ``dualarm reproduce``,
uses them. A controller's own study writes ``[controllers.NAME]``; a study of a variant (the
composite on the fuzzy model, ...) writes ``[variants."LABEL"]``. Each table gets a
``[provenance.KEY]`` table: study, budget, objective and its value, scenarios, seeds,
sampler and its seed, Optuna's version, the project's commit, the date.
"""

from __future__ import annotations

import datetime
import json
import math
import os
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from dualarm._io import atomic_write_bytes
from dualarm.config.gains import GAINS_DIR, TUNED_SUFFIX
from dualarm.errors import ConfigError
from dualarm.experiments.paper import ExperimentOutput
from dualarm.robot.loader import BUILTIN_ROBOTS
from dualarm.scenario import load_scenario, read_tuned
from dualarm.tuning.study import StudyResult, TuneSpec

__all__ = [
    "default_tuned_file",
    "gains_output",
    "project_commit",
    "provenance",
    "write_best_gains",
]

_HEADER = """\
# Tuned controller gains, written by `dualarm tune` (dualarm.tuning.tuned_file): the best
# feasible trial of each study named in its [provenance.*] table. The gains loader merges the
# [controllers.*] tables over the robot's hand-written gains file, key by key; a scenario's own
# [controllers.NAME] keys override both. [variants.*] hold tuned variants of a controller (the
# ablation's labels). Rewritten whole by each `dualarm tune`; edit the gains file instead.
"""


def project_commit() -> str:
    """The project's git commit (``+dirty`` with uncommitted changes), or "unknown"."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=here,
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def _optuna_version() -> str:
    try:
        import optuna  # noqa: PLC0415 - the tune extra
    except ImportError:
        return "not installed"
    return str(optuna.__version__)


def provenance(result: StudyResult) -> dict[str, Any]:
    """How a study's best gains were found (the ``[provenance.KEY]`` table)."""
    spec = result.spec
    settings = spec.settings()
    return {
        "study": spec.study,
        "budget_trials": spec.trials,
        "finished_trials": result.n_finished,
        "feasible_trials": result.n_feasible,
        "best_trial": -1 if result.best_number is None else result.best_number,
        "objective": settings["objective"],
        "objective_value": math.nan if result.best_value is None else result.best_value,
        "constraints": settings["constraints"],
        "scenarios": list(spec.scenarios),
        "seeds": list(range(spec.seeds)),
        "overrides": json.dumps(settings["overrides"], sort_keys=True),
        "model": spec.model,
        "sampler": spec.sampler,
        "sampler_seed": spec.sampler_seed,
        "optuna": _optuna_version(),
        "dualarm_commit": project_commit(),
        "python": ".".join(map(str, sys.version_info[:3])),
        "date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }


def default_tuned_file(spec: TuneSpec) -> Path:
    """The tuned file of the first scenario's robot (a built-in robot's, in the package).

    Raises:
        ConfigError: the robot is not a built-in one (name the file to write instead).
    """
    robot = load_scenario(spec.scenarios[0], overrides=dict(spec.overrides)).robot.name
    if robot not in BUILTIN_ROBOTS:
        raise ConfigError(
            f"robot {robot!r} has no shipped gains; name the tuned file to write "
            f"(--gains-out FILE{TUNED_SUFFIX})"
        )
    return GAINS_DIR / f"{robot}{TUNED_SUFFIX}"


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise ConfigError(f"cannot write {value!r} into a TOML gains table")


def _key(name: str) -> str:
    return name if name.replace("_", "").replace("-", "").isalnum() else json.dumps(name)


def _table(lines: list[str], header: str, items: Mapping[str, Any]) -> None:
    lines.append(f"\n[{header}]")
    lines.extend(f"{_key(k)} = {_toml_value(v)}" for k, v in items.items())


def _render(robot: str, data: Mapping[str, Any]) -> str:
    lines = [_HEADER.rstrip("\n"), "", f"robot = {_toml_value(robot)}"]
    for name, params in data.get("controllers", {}).items():
        _table(lines, f"controllers.{_key(name)}", params)
    for label, variant in data.get("variants", {}).items():
        head = {k: variant[k] for k in ("controller", "model")}
        _table(lines, f"variants.{_key(label)}", head)
        _table(lines, f"variants.{_key(label)}.params", variant.get("params", {}))
    for name, fields in data.get("provenance", {}).items():
        _table(lines, f"provenance.{_key(name)}", fields)
    return "\n".join(lines) + "\n"


def write_best_gains(
    result: StudyResult,
    path: str | os.PathLike[str] | None = None,
    variant: str | None = None,
) -> Path | None:
    """Write the study's best feasible gains and their provenance into a tuned file.

    Args:
        result: a finished study (:func:`dualarm.tuning.study.run_study`).
        path: the tuned file (default: the robot's, :func:`default_tuned_file`); other
            tables in it are kept.
        variant: write ``[variants."LABEL"]`` instead of ``[controllers.NAME]``.

    Returns:
        The file written, or None when no trial is feasible (nothing is written).
    """
    if result.best_params is None:
        return None
    spec = result.spec
    target = Path(path) if path is not None else default_tuned_file(spec)
    robot = load_scenario(spec.scenarios[0], overrides=dict(spec.overrides)).robot.name
    data: dict[str, Any] = {"controllers": {}, "variants": {}, "provenance": {}}
    if target.is_file():
        old = read_tuned(target)
        if old.robot != robot:
            raise ConfigError(f"{target.name} holds gains for robot {old.robot!r}, not {robot!r}")
        data = {
            "controllers": {k: dict(v) for k, v in old.controllers.items()},
            "variants": {k: v.model_dump() for k, v in old.variants.items()},
            "provenance": {k: dict(v) for k, v in old.provenance.items()},
        }
    params = {**spec.fixed(), **{k: float(v) for k, v in sorted(result.best_params.items())}}
    if variant is None:
        data["controllers"][spec.controller] = params
        key = spec.controller
    else:
        data["variants"][variant] = {
            "controller": spec.controller,
            "model": spec.model,
            "params": params,
        }
        key = variant
    data["provenance"][key] = provenance(result)
    text = _render(robot, data)
    target.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(target, text.encode())
    read_tuned(target)  # what was written must read back
    return target


def gains_output(robot: str = "sda10", folder: Path = GAINS_DIR) -> ExperimentOutput:
    """Which gains a reproduction runs: the robot's tuned tables and their provenance.

    A table of every tuned controller and variant (study, budget, feasible trials, its
    objective value, sampler, commit, date), and a note saying whether the gains are tuned;
    without a tuned file, that every controller runs its hand-set gains. ``folder`` holds
    the gains files (the package's shipped ones by default).
    """
    out = ExperimentOutput("Gains")
    path = folder / f"{robot}{TUNED_SUFFIX}"
    if not path.is_file():
        out.notes.append(
            f"No tuned gains ship for the {robot}: every controller runs the hand-set gains of "
            f"{robot}-gains.toml, which were not tuned with equal effort (docs/tuning.md). "
            "`dualarm reproduce --retune` runs the fair-comparison protocol and writes them."
        )
        return out
    tuned = read_tuned(path)
    rows = []
    for key, prov in tuned.provenance.items():
        rows.append(
            {
                "gains": key,
                "study": prov.get("study", ""),
                "trials": prov.get("budget_trials", -1),
                "feasible": prov.get("feasible_trials", -1),
                "error_mean_rad": prov.get("objective_value", math.nan),
                "sampler": prov.get("sampler", ""),
                "commit": str(prov.get("dualarm_commit", ""))[:12],
                "date_utc": prov.get("date_utc", ""),
            }
        )
    out.tables["gains"] = pd.DataFrame(rows)
    names = ", ".join(tuned.provenance) or "none"
    out.notes.append(
        f"The gains are tuned ({path.name}: {names}), each the best feasible trial of its study "
        "(dualarm tune; the provenance of each below). Controllers not listed run the hand-set "
        f"gains of {robot}-gains.toml."
    )
    return out
