"""Configuration: scenario and gains files, read, merged, overridden and validated.

This layer is the file machinery and the scenario's own sections. It imports no task, no
controller and no simulation module: the sections those layers own (each task's ``[task]``,
the simulation's ``[disturbance]``, ``[sensing]``, ..., the controllers' tables) are composed
with these in :class:`dualarm.scenario.Scenario`, which is what :func:`dualarm.load_scenario`
returns. The shipped files are in one folder, :data:`DATA_DIR` (``dualarm/data``):
``scenarios/*.toml`` and ``gains/<robot>-gains.toml``.

Modules: :mod:`.model` (:class:`ScenarioModel`, what every scenario does with its table),
:mod:`.sections` (robot, planner, success), :mod:`.gains` (gains and tuned files),
:mod:`.loading` (files, ``extends``), :mod:`.overrides`, :mod:`.messages` (error text),
:mod:`.paths` (dotted keys in a schema, :class:`ConfigRoot`), :mod:`.tables` (raw TOML tables).
"""

from dualarm.config.gains import GAINS_DIR, list_gains
from dualarm.config.loading import SCENARIO_DIR, list_scenarios, load_scenario_file
from dualarm.config.model import ScenarioModel
from dualarm.config.overrides import Override, parse_override
from dualarm.config.paths import ConfigRoot
from dualarm.config.sections import PlannerSection, RobotSection, SuccessSection
from dualarm.config.tables import DATA_DIR

__all__ = [
    "DATA_DIR",
    "GAINS_DIR",
    "SCENARIO_DIR",
    "ConfigRoot",
    "Override",
    "PlannerSection",
    "RobotSection",
    "ScenarioModel",
    "SuccessSection",
    "list_gains",
    "list_scenarios",
    "load_scenario_file",
    "parse_override",
]
