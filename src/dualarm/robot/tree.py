"""Finding the two arms, the torso and the tool frames from a robot's kinematic tree.

The rule (documented in ``docs/robots.md``):

1. Tool frames: given, or found from link names. A candidate names a tool (one of its words is
   ``hand``, ``gripper``, ``tool``, ``ee``, ``tcp``, ``flange``, ``wrist`` or ``palm``) and not a
   finger (``finger``, ``thumb``, ``knuckle``, ``tip``). Two candidates pair when they differ
   only in their side words: ``left``/``right``, then ``l``/``r``, then ``1``/``2`` (arm1 and
   arm2); a pair must lie on two different branches of the tree. Of all pairs, the deepest on
   the main chain wins: the most arm joints, then the most frames from the root.
2. Branch body: where the paths from the root to the two tool frames part. Each arm is the
   chain of movable joints from the branch body to its tool frame; the joints from the root to
   the branch body are the torso.
3. The main chain holds no mimic joint and no finger joint (a joint whose name has
   ``finger``, ``thumb``, ``knuckle``, ``gripper``, ``jaw`` or ``claw`` in it): a tool frame
   beyond one is not a candidate.
4. Everything else is locked at its neutral value (q = 0): fingers, mimic joints, legs, head,
   wheels. A body named as the base is held fixed: every joint from the root to it is locked.

Every decision is recorded as a sentence, for :meth:`RobotModel.describe`.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass

import pinocchio as pin

from dualarm.errors import ArmsNotFound, ModelError

__all__ = [
    "FINGER_WORDS",
    "SIDE_RULES",
    "TOOL_WORDS",
    "LISTED_LINKS",
    "ArmStructure",
    "find_arms",
    "link_names",
    "valid_links",
]

TOOL_WORDS = ("tcp", "tool", "ee", "gripper", "hand", "palm", "flange", "wrist")
"""Words that make a link a tool-frame candidate, in order of preference between equally
deep links."""
NOT_TOOL_WORDS = ("finger", "thumb", "knuckle", "tip")
"""Words that rule a link out as a tool frame (it is part of a finger)."""
FINGER_WORDS = ("finger", "thumb", "knuckle", "gripper", "jaw", "claw")
"""Words that make a joint a gripper or finger joint, which no arm contains."""

#: (label, left pattern, right replacement) side rules, tried in this order.
SIDE_RULES = (
    ("left/right", r"(?<![a-z])left(?![a-z])", "right"),
    ("l/r", r"(?<![a-z])l(?![a-z])", "r"),
    ("1/2", r"(?<![0-9])1(?![0-9])", "2"),
)


@dataclass(frozen=True)
class ArmStructure:
    """What the tree analysis found, in the full model's terms.

    Attributes:
        left: left arm joint names, root to tool.
        right: right arm joint names, root to tool.
        torso: torso joint names, root to branch body.
        tools: {"left": frame, "right": frame}.
        branch_body: the body where the two arms part.
        locked: {joint name: why it is locked}.
        decisions: sentences explaining each choice, in order.
    """

    left: tuple[str, ...]
    right: tuple[str, ...]
    torso: tuple[str, ...]
    tools: Mapping[str, str]
    branch_body: str
    locked: Mapping[str, str]
    decisions: tuple[str, ...]


def _words(name: str) -> list[str]:
    """The lower-case words of a name, digits stripped (``tool0`` -> ``tool``)."""
    return [w.rstrip("0123456789") for w in re.split(r"[^a-z0-9]+", name.lower()) if w]


def _is_tool_name(name: str) -> bool:
    words = _words(name)
    return any(w in TOOL_WORDS for w in words) and not any(
        any(f in w for f in NOT_TOOL_WORDS) for w in words
    )


def _word_rank(name: str) -> int:
    """The rank of a tool name's best word in ``TOOL_WORDS`` order (lower is preferred)."""
    return min(TOOL_WORDS.index(w) for w in _words(name) if w in TOOL_WORDS)


def _is_finger_joint(name: str) -> bool:
    return any(word in name.lower() for word in FINGER_WORDS)


class _Tree:
    """The joint tree of a Pinocchio model, with frame depths."""

    def __init__(self, model: pin.Model, mimic: set[str], massless: set[str]) -> None:
        self.model = model
        self.mimic = mimic
        self.massless = massless
        self.frame_ids = {f.name: i for i, f in enumerate(model.frames)}

    def joint_path(self, joint_id: int) -> list[int]:
        """Joint ids from the root (exclusive of the universe) down to ``joint_id``."""
        path = []
        while joint_id > 0:
            path.append(joint_id)
            joint_id = int(self.model.parents[joint_id])
        return path[::-1]

    def frame_depth(self, frame_id: int) -> int:
        depth = 0
        while frame_id > 0:
            parent = int(self.model.frames[frame_id].parentFrame)
            if parent == frame_id:
                break
            frame_id, depth = parent, depth + 1
        return depth

    def frame_joint(self, frame: str) -> int:
        return int(self.model.frames[self.frame_ids[frame]].parentJoint)

    def name(self, joint_id: int) -> str:
        return str(self.model.names[joint_id])

    def parent_body(self, frame_id: int) -> int | None:
        """The nearest BODY frame above ``frame_id``, or None at the root."""
        while frame_id > 0:
            parent = int(self.model.frames[frame_id].parentFrame)
            if parent == frame_id:
                return None
            if self.model.frames[parent].type == pin.FrameType.BODY:
                return parent
            frame_id = parent
        return None

    def off_main_chain(self, tool: str) -> str | None:
        """The body where the gripper branches, if ``tool`` lies inside the gripper.

        Only the rigid end of the arm (the bodies fixed to the tool's joint) is searched. A
        body there with two or more child bodies that have children of their own (fingers)
        is a fork; a frame past it is inside the gripper mechanism, not on the main chain,
        unless it is a massless leaf fixed directly on the fork (a tool-centre frame on the
        palm, not a part of a finger).
        """
        children: dict[int, list[int]] = {}
        for fid, frame in enumerate(self.model.frames):
            if frame.type == pin.FrameType.BODY and fid > 0:
                parent = self.parent_body(fid)
                if parent is not None:
                    children.setdefault(parent, []).append(fid)
        tool_id = self.frame_ids[tool]
        joint = self.model.frames[tool_id].parentJoint
        parent = self.parent_body(tool_id)
        body = parent
        while body is not None and self.model.frames[body].parentJoint == joint:
            inner = [c for c in children.get(body, []) if children.get(c)]
            tcp_frame = body == parent and not children.get(tool_id) and tool in self.massless
            if len(inner) >= 2 and not tcp_frame:
                return str(self.model.frames[body].name)
            body = self.parent_body(body)
        return None


@dataclass(frozen=True)
class _Candidate:
    left: str
    right: str
    rule: str


def _pairs(names: Sequence[str]) -> list[_Candidate]:
    """Tool-name pairs, by the first side rule that finds any."""
    name_set = set(names)
    for label, pattern, replacement in SIDE_RULES:
        found = []
        for name in names:
            if not re.search(pattern, name.lower()):
                continue
            other = re.sub(pattern, replacement, name.lower())
            matches = [n for n in name_set if n.lower() == other and n != name]
            if matches:
                found.append(_Candidate(name, matches[0], label))
        if found:
            return found
    return []


def _arm_chains(tree: _Tree, left: str, right: str) -> tuple[list[int], list[int], list[int]] | str:
    """(torso, left arm, right arm) joint ids for two tool frames, or why they cannot be."""
    path_l = tree.joint_path(tree.frame_joint(left))
    path_r = tree.joint_path(tree.frame_joint(right))
    common = 0
    while common < min(len(path_l), len(path_r)) and path_l[common] == path_r[common]:
        common += 1
    arm_l, arm_r, torso = path_l[common:], path_r[common:], path_l[:common]
    if not arm_l or not arm_r:
        return f"{left!r} and {right!r} are not on two branches of the tree"
    for arm, tool in ((arm_l, left), (arm_r, right)):
        for jid in arm:
            name = tree.name(jid)
            if name in tree.mimic:
                return f"the path to {tool!r} passes the mimic joint {name!r}"
            if _is_finger_joint(name):
                return f"the path to {tool!r} passes the finger joint {name!r}"
    for tool in (left, right):
        fork = tree.off_main_chain(tool)
        if fork is not None:
            return f"{tool!r} lies past {fork!r}, where the gripper branches"
    return torso, arm_l, arm_r


def _frame_chain(model: pin.Model, frame_id: int) -> list[int]:
    """``frame_id`` and the frames above it, up to the universe."""
    chain = [frame_id]
    while frame_id > 0:
        parent = int(model.frames[frame_id].parentFrame)
        if parent == frame_id:
            break
        chain.append(parent)
        frame_id = parent
    return chain


def _branch_body(tree: _Tree, torso: Sequence[int], left: str, right: str) -> str:
    """The deepest body both tool frames hang from."""
    model = tree.model
    above_right = set(_frame_chain(model, tree.frame_ids[right]))
    for fid in _frame_chain(model, tree.frame_ids[left]):
        if fid in above_right and model.frames[fid].type == pin.FrameType.BODY:
            return str(model.frames[fid].name)
    return str(model.frames[0].name) if not torso else tree.name(torso[-1])


def _side_by_geometry(model: pin.Model, left: str, right: str) -> tuple[str, str, str]:
    """Order two tool frames so that the left one has the larger y at q = 0."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    y_a = float(data.oMf[model.getFrameId(left)].translation[1])
    y_b = float(data.oMf[model.getFrameId(right)].translation[1])
    note = f"at q = 0, {left!r} is at y = {y_a:.3g} m and {right!r} at y = {y_b:.3g} m"
    return (left, right, note) if y_a >= y_b else (right, left, note)


def find_arms(
    model: pin.Model,
    mimic: Sequence[str] = (),
    tools: Sequence[str] | None = None,
    base: str | None = None,
    massless: Collection[str] = (),
) -> ArmStructure:
    """The arms, torso and tool frames of the full model ``model`` (its tree rules above).

    Args:
        model: Pinocchio model of every movable joint of the description.
        mimic: names of the description's mimic joints (locked).
        tools: (left, right) tool frame names, or None to find them from link names.
        base: a body held fixed (the joints from the root to it are locked), or None.
        massless: names of the links with no mass (pure frames, such as a tool centre).

    Raises:
        ModelError: a named frame or body does not exist; no two arms are found (the message
            lists the candidate links and the joints seen).

    """
    tree = _Tree(model, set(mimic), set(massless))
    if tools is not None:
        left, right, decision = _given_tools(tree, tools)
    else:
        left, right, decision = _found_tools(tree)
    decisions = [decision]
    chains = _arm_chains(tree, left, right)
    assert not isinstance(chains, str)
    torso_ids, left_ids, right_ids = chains
    branch = _branch_body(tree, torso_ids, left, right)
    decisions.append(
        f"the arms part at body {branch!r}: {len(left_ids)} left and {len(right_ids)} right "
        f"arm joints, {len(torso_ids)} torso joint(s) from the root"
    )
    locked: dict[str, str] = {}
    if base is not None:
        base_path = _base_path(tree, base, set(left_ids) | set(right_ids))
        for jid in base_path:
            locked[tree.name(jid)] = f"between the root and the fixed base body {base!r}"
        torso_ids = [j for j in torso_ids if j not in base_path]
        decisions.append(
            f"the base is fixed at body {base!r}: its {len(base_path)} joint(s) "
            "from the root are locked"
        )
    kept = set(torso_ids) | set(left_ids) | set(right_ids)
    for jid in range(1, model.njoints):
        name = tree.name(jid)
        if jid in kept or name in locked:
            continue
        locked[name] = _lock_reason(tree, jid, kept)
    return ArmStructure(
        left=tuple(tree.name(j) for j in left_ids),
        right=tuple(tree.name(j) for j in right_ids),
        torso=tuple(tree.name(j) for j in torso_ids),
        tools={"left": left, "right": right},
        branch_body=branch,
        locked=locked,
        decisions=tuple(decisions),
    )


LISTED_LINKS = 30
"""Up to this many links, a message about an unknown frame lists them all."""


def link_names(model: pin.Model) -> list[str]:
    """The model's link (body frame) names, in the model's order."""
    return [f.name for f in model.frames if f.type == pin.FrameType.BODY]


def valid_links(frame: str, links: Sequence[str]) -> str:
    """What to say about an unknown ``frame``: every link, or the closest of many and the count.

    Up to :data:`LISTED_LINKS` links are listed; of more, the (up to 5) closest names by
    ``difflib.get_close_matches`` and how many there are.
    """
    if len(links) <= LISTED_LINKS:
        return "valid links: " + ", ".join(links)
    close = difflib.get_close_matches(str(frame), list(links), n=5, cutoff=0.4)
    if close:
        return f"closest of its {len(links)} links: " + ", ".join(close)
    return f"none of its {len(links)} links is close; the first {LISTED_LINKS}: " + ", ".join(
        links[:LISTED_LINKS]
    )


def _given_tools(tree: _Tree, tools: Sequence[str]) -> tuple[str, str, str]:
    """The given tool frames, checked: they exist and sit on two arms."""
    for side, frame in zip(("left", "right"), tools):
        if frame not in tree.frame_ids:
            raise ModelError(
                f"tools {side} frame {frame!r} is not a frame of the model; "
                + valid_links(frame, link_names(tree.model))
            )
    chains = _arm_chains(tree, tools[0], tools[1])
    if isinstance(chains, str):
        raise ArmsNotFound(f"no two arms for tools={tuple(tools)}: {chains}")
    return tools[0], tools[1], f"tool frames given: left {tools[0]!r}, right {tools[1]!r}"


def _found_tools(tree: _Tree) -> tuple[str, str, str]:
    """The deepest valid pair of tool-named links, as (left, right, decision)."""
    model = tree.model
    named = [f.name for f in model.frames if f.type == pin.FrameType.BODY and _is_tool_name(f.name)]
    best: tuple[tuple[int, int, int], _Candidate] | None = None
    rejected: list[str] = []
    for cand in _pairs(named):
        chains = _arm_chains(tree, cand.left, cand.right)
        if isinstance(chains, str):
            rejected.append(chains)
            continue
        fid_l, fid_r = tree.frame_ids[cand.left], tree.frame_ids[cand.right]
        score = (
            min(len(chains[1]), len(chains[2])),
            tree.frame_depth(fid_l) + tree.frame_depth(fid_r),
            -_word_rank(cand.left),
        )
        if best is None or score > best[0]:
            best = (score, cand)
    if best is None:
        joints = [tree.name(j) for j in range(1, model.njoints)]
        why = f"; rejected: {'; '.join(sorted(set(rejected)))}" if rejected else ""
        raise ArmsNotFound(
            "no two arms found: no pair of tool links (named "
            f"{'/'.join(TOOL_WORDS)}, with side words left/right, l/r or 1/2) on two "
            f"branches of the tree{why}; tool-like links seen: "
            f"{', '.join(named) or '(none)'}; joints seen: {', '.join(joints) or '(none)'}; "
            "pass tools=(left_frame, right_frame) or groups={'left': [...], 'right': [...]}"
        )
    cand = best[1]
    if cand.rule == "1/2":
        left, right, note = _side_by_geometry(model, cand.left, cand.right)
        reason = (
            f"tool frames {left!r} (left) and {right!r} (right) paired by "
            f"their 1/2 names; left is the larger y: {note}"
        )
        return left, right, reason
    reason = (
        f"tool frames {cand.left!r} and {cand.right!r}: the "
        f"deepest pair of tool-named links ({cand.rule} names) on "
        "the main chain"
    )
    return cand.left, cand.right, reason


def _base_path(tree: _Tree, base: str, arm_ids: set[int]) -> list[int]:
    """The joints from the root to the base body, which must not lie on an arm."""
    if base not in tree.frame_ids:
        bodies = [f.name for f in tree.model.frames if f.type == pin.FrameType.BODY]
        raise ModelError(
            f"base body {base!r} is not a body of the model; bodies: " + ", ".join(bodies)
        )
    path = tree.joint_path(tree.frame_joint(base))
    inside = [tree.name(j) for j in path if j in arm_ids]
    if inside:
        raise ModelError(
            f"base body {base!r} lies on an arm (past joint {inside[0]!r}); "
            "name a body on the torso or below it"
        )
    return path


def _lock_reason(tree: _Tree, joint_id: int, kept: set[int]) -> str:
    name = tree.name(joint_id)
    if name in tree.mimic:
        return "mimic joint (follows another joint; not modelled as its own axis)"
    if _is_finger_joint(name):
        return "finger or gripper joint"
    ancestors = tree.joint_path(joint_id)[:-1]
    if any(a in kept for a in ancestors):
        return "branches off the arms or torso, off their main chains (a head, a sensor)"
    return "on no path from the root to a tool frame (a leg, a wheel, another branch)"
