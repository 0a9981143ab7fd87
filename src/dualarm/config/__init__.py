"""Scenarios: one validated, frozen description of a run, read from a TOML file.

A scenario says which robot, which task (box, grasp, box waypoints, timing of the motion),
which disturbances, how the plant differs from the controller's model, how the joints are
sensed, the physics and control periods, the planner, the safety stops, the success
tolerances, and the tuned gains per controller::

    name = "paper-nominal"
    extends = "other"           # optional: a shipped scenario or a path; only what differs
    gains = "sda10"             # optional: the robot's gains file (robot/descriptions/)
    [robot]                     # name, carrier
    [task]                      # kind, box_size_m, box_mass_kg, ..., waypoints, ...
    [disturbance.vibration]     # amplitude_mps2, frequency_hz, direction
    [mismatch]                  # payload_known, mass_scale_range, friction
    [sensing]                   # encoder_noise_rad, velocity_filter_hz, delay_steps
    [timing]                    # physics_dt_s, control_dt_s, settle_s
    [planner]                   # mode, accel_scale
    [safety]                    # accel_stop_ratio, torque_saturation_stop_s, grip_force_limit_n
    [success]                   # position_tol_m, orientation_tol_deg
    [controllers.composite]     # parameters of make_controller("composite", ...), over gains

``extends``: the parent's table is deep-merged under the file's (tables key by key, any other
value, lists included, replaced whole), recursively. ``gains``: the ``[controllers.NAME]``
tables of the gains file (:mod:`.gains`, for the scenario's robot) go under the scenario's own,
key by key. Both are resolved when the file is read: :meth:`Scenario.to_dict` is the resolved
scenario.

:func:`load_scenario` reads a shipped scenario (:func:`list_scenarios`) or any TOML file,
applies dotted-key overrides to the raw table *before* validation (so an override is checked
exactly like the file), and turns every problem into a :class:`~dualarm.errors.ConfigError`
naming the file, the dotted field and the allowed values.

Modules: :mod:`.model` (the :class:`Scenario`), :mod:`.sections` (robot, planner, success),
:mod:`.controllers` (controller tables), :mod:`.gains` (gains files), :mod:`.loading` (files,
``extends``), :mod:`.overrides`, :mod:`.messages` (error text), :mod:`.paths` (dotted keys in
the schema), :mod:`.tables` (raw TOML tables).
"""

from dualarm.sim.config import (
    DisturbanceSection,
    MismatchSection,
    SafetySection,
    SensingSection,
    TimingSection,
    VibrationSection,
)
from dualarm.tasks.base import TaskSection
from dualarm.tasks.scenario.gains import GAINS_DIR, list_gains
from dualarm.tasks.scenario.loading import SCENARIO_DIR, list_scenarios, load_scenario
from dualarm.tasks.scenario.model import Scenario
from dualarm.tasks.scenario.overrides import Override, parse_override
from dualarm.tasks.scenario.sections import PlannerSection, RobotSection, SuccessSection

__all__ = [
    "GAINS_DIR",
    "SCENARIO_DIR",
    "DisturbanceSection",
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
    "list_gains",
    "list_scenarios",
    "load_scenario",
    "parse_override",
]
