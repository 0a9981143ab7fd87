"""Acceleration limits estimated from tau_max and M(q): closed forms and the row inequality.

The inequality implemented (docs/robots.md) is the conservative, all-joints-at-once one: at the
reference pose, for every joint i, sum_j |M_ij| a_max_j <= eta (tau_max_i - |g_i|), eta = 0.5.
"""

import numpy as np
import pytest

import dualarm as da
from dualarm.robot.accel_estimate import DEFAULT_SAFETY_FACTOR, estimate_a_max
from test_robot_tree import joint, link, robot, write

G = 9.81  # Pinocchio's default gravity [m/s^2]
NAN = float("nan")


def test_coupled_two_joints_closed_form():
    # headroom r = 0.5 (tau - |g|) = [5, 4]; alone a0 = r / diag = [2.5, 1];
    # |M| a0 = [6, 6.5]; both joints share both rows: lambda = min(5/6, 4/6.5) = 8/13
    a = estimate_a_max([[2.0, 1.0], [1.0, 4.0]], [1.0, 0.0], [11.0, 8.0], [NAN, NAN], "ab")
    assert a == pytest.approx([20.0 / 13.0, 8.0 / 13.0], rel=1e-12)
    # the second row is tight, the first is not exceeded
    assert np.abs([[2.0, 1.0], [1.0, 4.0]]) @ a == pytest.approx([48.0 / 13.0, 4.0])


def test_decoupled_joints_get_what_each_alone_can_do():
    m = np.diag([0.5, 2.0, 4.0])
    a = estimate_a_max(m, [-1.0, 0.0, 2.0], [3.0, 4.0, 10.0], [NAN] * 3, "abc")
    assert a == pytest.approx([0.5 * 2.0 / 0.5, 0.5 * 4.0 / 2.0, 0.5 * 8.0 / 4.0], rel=1e-12)


def test_given_limits_are_kept_and_take_their_share_first():
    # joint a given 1.0: headroom r = [0.5*5 - 2, 0.5*10 - 1] = [0.5, 4]; b alone 4/4 = 1;
    # row a then allows 0.5 / (1 * 1) -> b = 0.5
    a = estimate_a_max([[2.0, 1.0], [1.0, 4.0]], [0.0, 0.0], [5.0, 10.0], [1.0, NAN], "ab")
    assert a == pytest.approx([1.0, 0.5], rel=1e-12)


def test_nothing_to_estimate_returns_the_given_limits():
    a = estimate_a_max(np.eye(2), [0.0, 0.0], [1.0, 1.0], [3.0, 4.0], "ab")
    assert a.tolist() == [3.0, 4.0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ([[1.0]], [12.0], [10.0], [NAN], ["shoulder"]),
            r"joint 'shoulder' has tau_max=10 but needs \|g\|=12 to hold the reference pose",
        ),
        (
            ([[0.0, 0.0], [0.0, 1.0]], [0.0, 0.0], [1.0, 1.0], [NAN, NAN], ["tip", "b"]),
            r"joint 'tip' moves no inertia \(M_jj = 0\)",
        ),
        (
            ([[2.0, 1.0], [1.0, 4.0]], [0.0, 0.0], [4.0, 10.0], [1.0, NAN], ["a", "b"]),
            r"joint 'a' has tau_max=4 but needs \|g\|=0 .* and 2 for the given a_max",
        ),
    ],
)
def test_estimate_errors_name_the_joint(args, message):
    with pytest.raises(da.LimitsError, match=message):
        estimate_a_max(*args)


def test_safety_factor_range():
    with pytest.raises(da.LimitsError, match=r"safety_factor must be in \(0, 1\], got 1.5"):
        estimate_a_max([[1.0]], [0.0], [1.0], [NAN], ["a"], safety_factor=1.5)


# --------------------------------------------------------------- loaded robots, closed form
MASS, ARM, I_LINK, TAU = 2.0, 0.5, 0.01, 20.0
M_JOINT = I_LINK + MASS * ARM**2  # a link about its joint axis (y) with its com ARM away


def pendulums_urdf():
    """Two one-joint arms about y, each a 2 kg link with its com 0.5 m out along x."""
    parts = [link("base", 10.0)]
    for side, y in (("left", 0.3), ("right", -0.3)):
        parts += [
            link(f"{side}_link", MASS, f"{ARM} 0 0", I_LINK),
            link(f"{side}_hand", None),
            joint(f"{side}_j1", "base", f"{side}_link", f"0 {y} 1", "0 1 0", effort=TAU),
            joint(f"{side}_hand_fix", f"{side}_link", f"{side}_hand", "1 0 0", kind="fixed"),
        ]
    return robot("pendulums", parts)


def test_estimate_on_a_loaded_robot_closed_form(tmp_path):
    rob = da.load_robot(write(tmp_path, "pendulums", pendulums_urdf()))
    assert rob.tool_frames == {"left": "left_hand", "right": "right_hand"}
    # at q = 0 each link is horizontal: |g| = m g l
    expected = DEFAULT_SAFETY_FACTOR * (TAU - MASS * G * ARM) / M_JOINT
    assert rob.limits.a_max == pytest.approx([expected, expected], rel=1e-9)
    assert rob.limit_sources["a_max"] == ("estimate", "estimate")
    assert rob.limit_sources["tau_max"] == ("urdf", "urdf")
    assert any("a_max estimated for 2 joint(s)" in w for w in rob.warnings)


def test_estimate_at_the_ready_pose_with_a_given_limit(tmp_path):
    path = write(tmp_path, "pendulums", pendulums_urdf())
    (tmp_path / "pendulums.limits.toml").write_text(
        "[poses]\nready = [1.5707963267948966, 1.5707963267948966]\n"
        "[joints]\nleft_j1 = { a_max = 3.0 }\n"
    )
    rob = da.load_robot(path)
    # hanging straight down at the ready pose: no gravity load, the full headroom
    assert rob.limits.a_max == pytest.approx([3.0, DEFAULT_SAFETY_FACTOR * TAU / M_JOINT])
    assert rob.limit_sources["a_max"] == ("sidecar", "estimate")
    assert "a_max estimated at the ready pose" in rob.describe()


@pytest.mark.parametrize("name", ["talos", "tiago_pro"])
def test_estimate_obeys_the_row_inequality(name):
    rob = da.load_robot(name)
    dyn = da.Dynamics(rob)
    q_ref = rob.poses.get("ready", np.zeros(rob.nv))
    m, g = dyn.mass_matrix(q_ref), dyn.gravity(q_ref)
    lhs = np.abs(m) @ rob.limits.a_max
    rhs = DEFAULT_SAFETY_FACTOR * (rob.limits.tau_max - np.abs(g))
    assert np.all(lhs <= rhs * (1 + 1e-12))
    # and each estimate is bounded by what its joint alone could do
    assert np.all(rob.limits.a_max <= rhs / np.diag(m) * (1 + 1e-12))


def test_joint_that_cannot_hold_gravity(tmp_path):
    text = pendulums_urdf().replace(f'effort="{TAU}"', 'effort="5.0"')
    with pytest.raises(
        da.LimitsError,
        match=r"joint 'left_j1' has tau_max=5 but needs \|g\|=9.81.*pendulums.limits.toml",
    ):
        da.load_robot(write(tmp_path, "pendulums", text))


def test_zero_effort_in_the_urdf_names_field_and_sidecar(tmp_path):
    text = pendulums_urdf().replace(f'effort="{TAU}"', 'effort="0"', 1)
    message = (
        r"joint 'left_j1' has effort 0 in the description, so tau_max must be > 0; "
        r"give tau_max.*pendulums.limits.toml"
    )
    with pytest.raises(da.LimitsError, match=message):
        da.load_robot(write(tmp_path, "pendulums", text))
