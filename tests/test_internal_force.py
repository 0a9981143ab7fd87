"""The grasp matrix's algebra: the split of two tool wrenches into net and internal parts.

Exact algebra: a known answer, and random wrenches whose internal part the grasp matrix does
not see.
"""

import numpy as np
import pytest

from dualarm.control.grasp_matrix import (
    grasp_matrix,
    internal_squeeze_wrench,
    share_inverse,
    split_wrenches,
    squeeze_n,
)

G = 9.81
P_L, P_R, COM = np.array([0.0, 0.2, 0.0]), np.array([0.0, -0.2, 0.0]), np.array([0.0, 0.08, 0.0])


def test_the_split_of_a_known_grasp():
    """A 12 kg box with its centre of mass 0.08 m toward the left, held with a 50 N squeeze."""
    m, s = 12.0, 50.0
    share = 0.28 / 0.4  # the lever rule
    w_l = np.array([0.0, -s, share * m * G, 0.0, 0.0, 0.0])  # the left pad pushes toward -y
    w_r = np.array([0.0, s, (1 - share) * m * G, 0.0, 0.0, 0.0])
    w = np.r_[w_l, w_r]
    g = grasp_matrix(P_L, P_R, COM)
    split = split_wrenches(w, g, share_inverse(P_L, P_R, COM, share))
    np.testing.assert_allclose(split.net, [0.0, 0.0, m * G, 0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(
        split.shared, [0, 0, share * m * G, 0, 0, 0, 0, 0, (1 - share) * m * G, 0, 0, 0],
        atol=1e-12,
    )  # fmt: skip
    np.testing.assert_allclose(split.internal, internal_squeeze_wrench(s, P_L, P_R), atol=1e-12)
    np.testing.assert_allclose(split.shared + split.internal, w, atol=1e-12)  # reconstructs
    assert squeeze_n(split.internal, P_L, P_R) == pytest.approx(s, abs=1e-12)
    # an even split of the same weight is not the centre of mass's: it has an internal shear
    even = np.r_[[0, -s, 0.5 * m * G, 0, 0, 0], [0, s, 0.5 * m * G, 0, 0, 0]]
    shear = split_wrenches(even, g, share_inverse(P_L, P_R, COM, share)).internal
    assert shear[2] == pytest.approx((0.5 - share) * m * G)
    assert shear[8] == pytest.approx(-(0.5 - share) * m * G)


def test_the_internal_part_is_invisible_to_the_net_wrench():
    rng = np.random.default_rng(3)
    for _ in range(20):
        p_l, p_r, c = rng.normal(size=(3, 3))
        share = float(rng.uniform())
        g = grasp_matrix(p_l, p_r, c)
        g_inv = share_inverse(p_l, p_r, c, share)
        np.testing.assert_allclose(g @ g_inv, np.eye(6), atol=1e-12)
        w = rng.normal(scale=50.0, size=12)
        split = split_wrenches(w, g, g_inv)
        np.testing.assert_allclose(g @ split.internal, np.zeros(6), atol=1e-10)
        np.testing.assert_allclose(g @ split.shared, g @ w, atol=1e-10)
        np.testing.assert_allclose(split.shared + split.internal, w, atol=1e-12)
        np.testing.assert_allclose(g @ internal_squeeze_wrench(30.0, p_l, p_r), 0.0, atol=1e-10)
