"""Tasks: scenarios (validated TOML files) and the cooperative handling task."""

from dualarm.tasks.handling import HandlingTask, build_handling_task, controller_model
from dualarm.tasks.scenario import (
    SCENARIO_DIR,
    DisturbanceSection,
    MismatchSection,
    Override,
    PlannerSection,
    RobotSection,
    SafetySection,
    Scenario,
    SensingSection,
    SuccessSection,
    TaskSection,
    TimingSection,
    VibrationSection,
    list_scenarios,
    load_scenario,
    parse_override,
)

__all__ = [
    "SCENARIO_DIR",
    "DisturbanceSection",
    "HandlingTask",
    "MismatchSection",
    "Override",
    "PlannerSection",
    "RobotSection",
    "SafetySection",
    "Scenario",
    "SensingSection",
    "SuccessSection",
    "TaskSection",
    "TimingSection",
    "VibrationSection",
    "build_handling_task",
    "controller_model",
    "list_scenarios",
    "load_scenario",
    "parse_override",
]
