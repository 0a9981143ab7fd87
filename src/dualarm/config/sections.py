"""The scenario's own sections: ``[robot]``, ``[planner]`` and ``[success]``.

The other sections are owned by the layers they configure: the simulation's in
:mod:`dualarm.sim.config`, each task's ``[task]`` table with its task, the controllers' tables
in :mod:`dualarm.control.tables`; :mod:`dualarm.scenario` composes them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, StrictStr, field_validator

from dualarm._schema import PositiveReal, Section
from dualarm.robot.loader import BUILTIN_ROBOTS, DESCRIPTION_SUFFIXES, load_robot
from dualarm.robot.model import RobotModel

__all__ = ["PlannerSection", "RobotSection", "SuccessSection", "is_robot_file"]


def is_robot_file(name: str) -> bool:
    """Whether a ``[robot] name`` is a path to a description file (not a built-in name)."""
    return Path(name).suffix.lower() in DESCRIPTION_SUFFIXES


class RobotSection(Section):
    """``[robot]``: which robot, and whether it stands on a planar carrier.

    Attributes:
        name: a built-in robot ("sda10", "baxter") or a path to a ``.urdf`` / MJCF ``.xml``
            file. In a file, a relative path is resolved against the TOML file's folder; the
            validated value is the absolute path.
        carrier: "none", or "planar" (prismatic x, y and revolute yaw under the base, eq. 2).
    """

    name: StrictStr = "sda10"
    carrier: Literal["none", "planar"] = "none"

    @field_validator("name")
    @classmethod
    def _builtin_or_file(cls, value: str) -> str:
        if value in BUILTIN_ROBOTS:
            return value
        path = Path(value).expanduser()
        if not is_robot_file(value):
            raise ValueError(
                f"unknown robot {value!r}; valid: {', '.join(BUILTIN_ROBOTS)}, or a path to a "
                ".urdf or MJCF .xml file"
            )
        if not path.is_file():
            raise ValueError(f"robot description file not found: {path.resolve()}")
        return str(path.resolve())

    def load(self) -> RobotModel:
        """The :class:`~dualarm.robot.RobotModel` this section names, with its carrier."""
        return load_robot(self.name, carrier=None if self.carrier == "none" else self.carrier)


class PlannerSection(Section):
    """``[planner]``: the synchronised three-phase planner.

    Attributes:
        mode: "min_accel" (least acceleration that arrives on time) or "fixed_accel".
        accel_scale: fraction of ``a_max`` the reference may use, in (0, 1].
    """

    mode: Literal["min_accel", "fixed_accel"] = "min_accel"
    accel_scale: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] = 0.8


class SuccessSection(Section):
    """``[success]``: when a placed box counts as *correct*.

    Attributes:
        position_tol_m: final box position error tolerance [m] > 0.
        orientation_tol_deg: final box orientation error tolerance [deg] > 0.
    """

    position_tol_m: PositiveReal = 0.005
    orientation_tol_deg: PositiveReal = 1.0
