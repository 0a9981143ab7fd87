"""``check_robot``: what the loader finds in a description, why, and what to look at.

The report behind ``dualarm models check FILE``: the arms, torso, tool frames and locked joints
found (with the reasons), where every limit came from, and warnings (links without inertia,
zero effort, estimated acceleration limits). A description in which no two arms can be found
gives a report with ``ok = False`` and the loader's message, which names what it saw.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dualarm.errors import ArmsNotFound, LimitsError, ModelError
from dualarm.robot import loader
from dualarm.robot.model import RobotModel

__all__ = ["CheckReport", "JointCheck", "check_robot"]


@dataclass(frozen=True)
class JointCheck:
    """One controlled joint: its group, kind, limits and their sources.

    Attributes:
        name: joint name.
        group: "left", "right", "torso" or "carrier".
        kind: "revolute" (rad, N m) or "prismatic" (m, N).
        limits: {"q_min", "q_max", "v_max", "a_max", "tau_max"} -> value (NaN when the
            description could not give one).
        sources: the same keys -> "urdf", "mjcf", "sidecar", "estimate", "carrier", "default".
    """

    name: str
    group: str
    kind: str
    limits: dict[str, float]
    sources: dict[str, str]


@dataclass(frozen=True)
class CheckReport:
    """What ``check_robot`` found.

    Attributes:
        path: the description checked.
        ok: True when the robot loads: two arms found and valid limits.
        error: the loader's message when it does not, else None.
        groups: group -> joint names (empty when no two arms were found).
        tools: {"left", "right"} -> tool frame ({} when no two arms were found).
        locked: locked joint -> why.
        decisions: how the structure and limits were found, one sentence each.
        joints: one :class:`JointCheck` per controlled joint.
        warnings: what to look at before trusting a run.
    """

    path: str
    ok: bool
    error: str | None
    groups: dict[str, list[str]] = field(default_factory=dict)
    tools: dict[str, str] = field(default_factory=dict)
    locked: dict[str, str] = field(default_factory=dict)
    decisions: list[str] = field(default_factory=list)
    joints: list[JointCheck] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python form, for JSON (NaN limits become None)."""
        return {
            "path": self.path,
            "ok": self.ok,
            "error": self.error,
            "groups": self.groups,
            "tools": self.tools,
            "locked": self.locked,
            "decisions": self.decisions,
            "joints": [
                {
                    "name": j.name,
                    "group": j.group,
                    "kind": j.kind,
                    "limits": {k: (None if np.isnan(v) else v) for k, v in j.limits.items()},
                    "sources": j.sources,
                }
                for j in self.joints
            ],
            "warnings": self.warnings,
        }


def check_robot(path: str | Path, tools: Sequence[str] | None = None) -> CheckReport:
    """Check a description (a built-in name or a URDF / MJCF path) the way the loader reads it.

    Raises:
        ModelError: the file does not exist or is not a robot description (no report can be
            made). A failure to find two arms (:class:`ArmsNotFound`) is reported, not raised.

    """
    text = str(path)
    try:
        read = loader.read_description(path, tools=tools)
    except ArmsNotFound as exc:
        return CheckReport(path=text, ok=False, error=str(exc))
    parsed = read.parsed
    groups = {k: list(v) for k, v in parsed.found.items()}
    zero_effort = _zero_effort(parsed.model)
    try:
        robot = loader.assemble(read)
    except (LimitsError, ModelError) as exc:
        warnings = zero_effort + _missing_inertia(parsed.model)
        return CheckReport(
            path=text,
            ok=False,
            error=str(exc),
            groups=groups,
            tools=dict(zip(("left", "right"), parsed.tools)) if parsed.tools else {},
            locked=dict(parsed.lock_reasons),
            decisions=list(parsed.decisions),
            warnings=warnings,
        )
    return CheckReport(
        path=text,
        ok=True,
        error=None,
        groups={k: [robot.joint_names[i] for i in v] for k, v in robot.groups.items()},
        tools=dict(robot.tool_frames),
        locked=dict(robot.lock_reasons),
        decisions=list(robot.decisions),
        joints=_joints(robot),
        warnings=list(robot.warnings),
    )


def _joints(robot: RobotModel) -> list[JointCheck]:
    lim = robot.limits
    rows = []
    for i, name in enumerate(robot.joint_names):
        values = {key: float(getattr(lim, key)[i]) for key in loader.LIMIT_FIELDS}
        sources = {key: robot.limit_sources[key][i] for key in loader.LIMIT_FIELDS}
        rows.append(JointCheck(name, robot.group_of(i), robot.joint_kinds[i], values, sources))
    return rows


def _zero_effort(model: Any) -> list[str]:
    """A warning per controlled joint whose description gives effort 0."""
    return [
        f"joint {model.names[j]!r} has zero effort in the description: give tau_max for it "
        "in the sidecar"
        for j in range(1, model.njoints)
        if float(model.effortLimit[model.joints[j].idx_v]) <= 0.0
    ]


def _missing_inertia(model: Any) -> list[str]:
    return [
        f"joint {model.names[j]!r} moves a body with no inertia (mass 0 in the description)"
        for j in range(1, model.njoints)
        if model.inertias[j].mass <= 0.0
    ]
