"""The grasp matrix of two contact frames: net wrench on the object and internal wrench.

Two tools hold one object at points ``p_L``, ``p_R``; each exerts a wrench ``w_i = (f_i,
m_i)`` on it (world frame, the moment about ``p_i``). About a reference point ``c`` (the
object's centre of mass) the net wrench is ``w_o = G w`` with the 6 x 12 grasp matrix

    G = [G_L  G_R],   G_i = [[I, 0], [S(p_i - c), I]]

(``S(r) f = r x f``). A right inverse ``G#`` (``G G# = I``) distributes a net wrench over
the two tools; this one shares it by the load shares ``lambda_L + lambda_R = 1`` (the lever
rule on the centre of mass, :func:`dualarm.tasks.grasp_setpoint.load_share`):

    w_i = lambda_i (f_o, m_o - rbar x f_o),   rbar = sum_i lambda_i (p_i - c)

(``rbar = 0`` when the centre of mass lies on the grasp axis at the shares' point). Every
pair of tool wrenches splits exactly into the shared part and the internal part

    w = G# w_o + w_int,   w_int = (I - G# G) w,   G w_int = 0,

so the internal wrench is invisible to the object's motion: it only squeezes, twists or
shears the object. Its squeeze is ``0.5 (f_int,R - f_int,L) . u`` with ``u`` the unit vector
from the right contact to the left one (positive: the tools push into the object).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "WrenchSplit",
    "grasp_matrix",
    "internal_squeeze_wrench",
    "share_inverse",
    "skew",
    "split_wrenches",
    "squeeze_n",
]


def skew(r: ArrayLike) -> NDArray[np.float64]:
    """``S(r)`` with ``S(r) f = r x f``."""
    x, y, z = np.asarray(r, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def grasp_matrix(p_left: ArrayLike, p_right: ArrayLike, c: ArrayLike) -> NDArray[np.float64]:
    """The 6 x 12 grasp matrix G: ``[w_L; w_R]`` [N, N m] -> the net wrench about ``c``.

    Args:
        p_left: the left contact point [m], world frame.
        p_right: the right contact point [m].
        c: the reference point (the object's centre of mass) [m].
    """
    c = np.asarray(c, dtype=float)
    out = np.zeros((6, 12))
    for k, p in enumerate((p_left, p_right)):
        block = np.eye(6)
        block[3:, :3] = skew(np.asarray(p, dtype=float) - c)
        out[:, 6 * k : 6 * k + 6] = block
    return out


def share_inverse(
    p_left: ArrayLike, p_right: ArrayLike, c: ArrayLike, share_left: float
) -> NDArray[np.float64]:
    """The 12 x 6 right inverse ``G#`` that shares a net wrench by the load shares.

    Args:
        p_left: the left contact point [m], world frame.
        p_right: the right contact point [m].
        c: the reference point (the object's centre of mass) [m].
        share_left: the left tool's share lambda_L in [0, 1] (the right's is 1 - lambda_L).
    """
    c = np.asarray(c, dtype=float)
    shares = (float(share_left), 1.0 - float(share_left))
    rbar = sum(lam * (np.asarray(p, dtype=float) - c) for lam, p in zip(shares, (p_left, p_right)))
    out = np.zeros((12, 6))
    for k, lam in enumerate(shares):
        block = np.eye(6)
        block[3:, :3] = -skew(rbar)
        out[6 * k : 6 * k + 6] = lam * block
    return out


class WrenchSplit(NamedTuple):
    """Two tool wrenches split by the grasp matrix.

    Attributes:
        net: the object's net wrench about the reference point, ``G w``, (6,).
        shared: the tools' shares of it, ``G# G w``, (12,): left then right.
        internal: ``w - shared``, (12,), with ``G internal = 0``.
    """

    net: NDArray[np.float64]
    shared: NDArray[np.float64]
    internal: NDArray[np.float64]


def split_wrenches(
    wrenches: ArrayLike, grasp: NDArray[np.float64], inverse: NDArray[np.float64]
) -> WrenchSplit:
    """Split ``[w_L; w_R]`` (12,) into net, shared and internal parts.

    Args:
        wrenches: both tools' wrenches on the object, (12,) or (2, 6) [N, N m].
        grasp: :func:`grasp_matrix` (6, 12).
        inverse: a right inverse of it, :func:`share_inverse` (12, 6).
    """
    w = np.asarray(wrenches, dtype=float).reshape(12)
    net = grasp @ w
    shared = inverse @ net
    return WrenchSplit(net, shared, w - shared)


def squeeze_n(internal: ArrayLike, p_left: ArrayLike, p_right: ArrayLike) -> float:
    """The squeeze of an internal wrench, ``0.5 (f_R - f_L) . u`` [N], u from right to left."""
    w = np.asarray(internal, dtype=float).reshape(12)
    axis = np.asarray(p_left, dtype=float) - np.asarray(p_right, dtype=float)
    u = axis / np.linalg.norm(axis)
    return float(0.5 * (w[6:9] - w[0:3]) @ u)


def internal_squeeze_wrench(
    squeeze: float, p_left: ArrayLike, p_right: ArrayLike
) -> NDArray[np.float64]:
    """The pure squeeze of ``squeeze`` [N] as tool wrenches (12,): ``f_L = -s u``, ``f_R = s u``.

    It is internal for any reference point: the forces cancel and, on the grasp axis, make no
    moment.
    """
    axis = np.asarray(p_left, dtype=float) - np.asarray(p_right, dtype=float)
    u = axis / np.linalg.norm(axis)
    out = np.zeros(12)
    out[0:3] = -squeeze * u
    out[6:9] = squeeze * u
    return out
