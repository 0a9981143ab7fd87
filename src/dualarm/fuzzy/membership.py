"""Gaussian membership functions and per-input membership grids (paper eq. 11).

A Gaussian membership of an input ``x`` with centre ``c`` and width ``sigma`` is

    eta(x) = exp(-1/2 ((x - c) / sigma)^2)

(the paper's example, eq. 11, has ``c = 1.24`` and ``sigma = 0.7``). A :class:`GaussianGrid`
holds the ``n`` memberships of one input. Besides the raw memberships it gives the
*normalised* memberships ``mu_r(x) = eta_r(x) / sum_l eta_l(x)``, which are all a fuzzy system
with a full product grid needs (the sum over a full grid of products factorises into the
product of per-input sums).

Numerics of the normalised memberships: the log-memberships are taken relative to the largest
one (which becomes exactly 0), so the normalisation is never ``0/0`` however far the input is
from the centres. Beyond the grid's *saturation points* (:attr:`GaussianGrid.saturation`) one
membership dominates every other by a factor ``exp(50)`` and keeps doing so further out;
inputs are clipped to those points first, which changes no normalised membership by more
than ``(n - 1) exp(-50)`` (about ``1e-21``) and avoids cancellation for huge inputs. The result
is finite, non-negative and sums to 1 for every finite input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm._validation import as_finite_vector
from dualarm.errors import ConfigError

__all__ = ["SATURATION_NATS", "Z_CLIP", "GaussianGrid", "gaussian", "relative_log_from_scaled"]

#: Bound on the scaled distance ``|x - c| / sigma`` in the raw memberships: squaring a larger
#: number would overflow. The membership there is 0 in double precision anyway.
Z_CLIP = 1.0e150
#: Log-ratio [nats] by which the dominant membership beats all others at the saturation points.
SATURATION_NATS = 50.0


def gaussian(x: Any, centre: Any, width: Any) -> NDArray[np.float64]:
    """Gaussian membership ``exp(-1/2 ((x - centre) / width)^2)``, broadcast over inputs.

    Args:
        x: input value(s), in the unit of the input.
        centre: centre(s) ``c``, same unit as ``x``.
        width: width(s) ``sigma`` > 0, same unit as ``x``.

    Returns:
        The membership degree(s) in [0, 1], shape of the broadcast of the arguments.
    """
    w = np.asarray(width, dtype=float)
    if np.any(~np.isfinite(w)) or np.any(w <= 0.0):
        raise ConfigError(f"width must be finite and > 0, got {width!r}")
    z = np.clip((np.asarray(x, dtype=float) - np.asarray(centre, dtype=float)) / w, -Z_CLIP, Z_CLIP)
    return np.exp(-0.5 * z * z)


@dataclass(frozen=True, eq=False)
class GaussianGrid:
    """The Gaussian memberships of one input: ``eta_r(x) = exp(-1/2 ((x - c_r) / sigma_r)^2)``.

    Attributes:
        centres: membership centres ``c_r``, shape (n,), finite and strictly increasing, in the
            unit of the input (e.g. [rad] for a joint angle).
        widths: membership widths ``sigma_r`` > 0, shape (n,), same unit as the centres.
        saturation: ``(x_lo, x_hi)``, set on construction: below ``x_lo`` and above ``x_hi``
            one membership dominates all others by more than ``exp(50)``; the normalised
            memberships clip their input to this interval.
    """

    centres: NDArray[np.float64]
    widths: NDArray[np.float64]
    saturation: tuple[float, float] = field(init=False, default=(-math.inf, math.inf))

    def __post_init__(self) -> None:
        centres = as_finite_vector(self.centres, "centres", error=ConfigError).copy()
        widths = as_finite_vector(self.widths, "widths", error=ConfigError).copy()
        if centres.shape[0] == 0:
            raise ConfigError("centres must hold at least one membership centre, got 0")
        if widths.shape != centres.shape:
            raise ConfigError(
                f"widths must have the same length as centres ({centres.shape[0]}), "
                f"got length {widths.shape[0]}"
            )
        bad = np.flatnonzero(widths <= 0.0)
        if bad.size:
            i = int(bad[0])
            raise ConfigError(f"widths must be > 0; widths[{i}] is {widths[i]:g}")
        steps = np.diff(centres)
        bad = np.flatnonzero(steps <= 0.0)
        if bad.size:
            i = int(bad[0])
            raise ConfigError(
                "centres must be strictly increasing; "
                f"centres[{i}]={centres[i]:g} >= centres[{i + 1}]={centres[i + 1]:g}"
            )
        centres.setflags(write=False)
        widths.setflags(write=False)
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "widths", widths)
        object.__setattr__(self, "saturation", _saturation(centres, widths))

    @classmethod
    def uniform(cls, lo: float, hi: float, n: int, overlap: float = 0.5) -> GaussianGrid:
        """``n`` equally spaced memberships on ``[lo, hi]`` with equal widths.

        The centres are ``linspace(lo, hi, n)``, spaced ``d = (hi - lo) / (n - 1)``. The width
        is chosen so that neighbouring memberships cross at membership level ``overlap``
        (midway between their centres): ``sigma = d / (2 sqrt(-2 ln overlap))``.

        Args:
            lo: first centre, in the unit of the input.
            hi: last centre, > lo, same unit.
            n: number of memberships, >= 2.
            overlap: membership value where neighbours cross, in (0, 1). 0.5 is the usual
                choice; larger values give smoother, more overlapping memberships.
        """
        if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 2:
            raise ConfigError(f"n must be an integer >= 2, got {n!r}")
        if not (np.isfinite(lo) and np.isfinite(hi)) or not lo < hi:
            raise ConfigError(f"lo and hi must be finite with lo < hi, got lo={lo!r}, hi={hi!r}")
        if not (np.isfinite(overlap) and 0.0 < overlap < 1.0):
            raise ConfigError(f"overlap must be in the open interval (0, 1), got {overlap!r}")
        spacing = (float(hi) - float(lo)) / (int(n) - 1)
        sigma = spacing / (2.0 * np.sqrt(-2.0 * np.log(overlap)))
        return cls(np.linspace(float(lo), float(hi), int(n)), np.full(int(n), sigma))

    @property
    def size(self) -> int:
        """Number of memberships ``n``."""
        return int(self.centres.shape[0])

    def scaled_distance(self, x: Any) -> NDArray[np.float64]:
        """``z_r = (x - c_r) / sigma_r``, shape ``x.shape + (n,)``, clipped to +-:data:`Z_CLIP`."""
        xa = np.asarray(x, dtype=float)[..., None]
        z = (xa - self.centres) / self.widths
        return np.clip(z, -Z_CLIP, Z_CLIP, out=z)

    def log_membership(self, x: Any) -> NDArray[np.float64]:
        """``ln eta_r(x) = -1/2 z_r^2``, shape ``x.shape + (n,)``; finite for finite ``x``."""
        z = self.scaled_distance(x)
        return -0.5 * z * z

    def membership(self, x: Any) -> NDArray[np.float64]:
        """Membership degrees ``eta_r(x)`` in [0, 1], shape ``x.shape + (n,)``.

        Vectorised over any batch shape of ``x``. Far from every centre the degrees underflow to
        0 (the true values are below the smallest double); use :meth:`normalized` for weights.
        """
        return np.exp(self.log_membership(x))

    def clip(self, x: Any) -> NDArray[np.float64]:
        """``x`` clipped to the saturation points (see :attr:`saturation`)."""
        lo, hi = self.saturation
        return np.clip(np.asarray(x, dtype=float), lo, hi)

    def relative_log_membership(self, x: Any) -> NDArray[np.float64]:
        """``ln eta_r(x) - max_l ln eta_l(x)`` (<= 0, 0 for the largest), shape ``x.shape + (n,)``.

        The input is clipped to the saturation points first (see the module docstring).
        """
        return relative_log_from_scaled(self.scaled_distance(self.clip(x)))

    def normalized(self, x: Any) -> NDArray[np.float64]:
        """Normalised memberships ``mu_r(x) = eta_r(x) / sum_l eta_l(x)``, shape ``x.shape + (n,)``.

        Computed as ``exp(ln eta_r - max_l ln eta_l)`` divided by its sum, so the result sums to
        1, is finite and non-negative for every finite ``x``, and is strictly positive wherever
        the exact value exceeds the smallest double.
        """
        w = np.exp(self.relative_log_membership(x))
        w /= w.sum(axis=-1, keepdims=True)
        return w

    def normalized_and_derivative(self, x: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Normalised memberships ``mu_r(x)`` and their derivatives ``d mu_r / dx``.

        With ``rho_r = d ln eta_r / dx = -(x - c_r) / sigma_r^2``,
        ``d mu_r / dx = mu_r (rho_r - sum_l mu_l rho_l)``. Both arrays have shape
        ``x.shape + (n,)``; the derivative is in [1 / unit of x] (beyond the saturation points
        it is that at the saturation point, below ``1e-20`` relative).
        """
        z = self.scaled_distance(self.clip(x))
        mu = np.exp(relative_log_from_scaled(z))
        mu /= mu.sum(axis=-1, keepdims=True)
        rho = -z / self.widths
        dmu = mu * (rho - (mu * rho).sum(axis=-1, keepdims=True))
        return mu, dmu


def relative_log_from_scaled(z: NDArray[np.float64]) -> NDArray[np.float64]:
    """Relative log-memberships ``-1/2 (z_r^2 - z_m^2)`` along the last axis of ``z``.

    ``z`` holds scaled distances ``(x - c_r) / sigma_r``; ``m`` is the entry of smallest
    ``|z|``, whose relative log-membership is exactly 0, so ``exp`` of the result has its
    largest entry equal to 1. Factors are clipped to +-:data:`Z_CLIP` so nothing overflows.
    """
    zm = np.take_along_axis(z, np.abs(z).argmin(axis=-1)[..., None], axis=-1)
    a = np.clip(z - zm, -Z_CLIP, Z_CLIP)
    b = np.clip(z + zm, -Z_CLIP, Z_CLIP)
    a *= b
    a *= -0.5
    return a


def _saturation(centres: NDArray[np.float64], widths: NDArray[np.float64]) -> tuple[float, float]:
    """Points beyond which one membership beats every other by ``SATURATION_NATS`` for good.

    Far to the right the widest membership wins (ties: the one with the largest centre). Its
    log-ratio to membership ``r`` is a quadratic (or, for equal widths, linear) in ``x`` that
    eventually grows without bound; the saturation point is the largest ``x`` where any of
    those log-ratios still equals ``SATURATION_NATS``. Likewise to the left.
    """
    n = centres.shape[0]
    if n == 1:
        return (-math.inf, math.inf)
    iw2 = 1.0 / (widths * widths)
    out = []
    for side in (+1.0, -1.0):
        # Winner: widest; among equally wide, the outermost on this side.
        order = np.lexsort((side * centres, widths))
        m = int(order[-1])
        ends = [float(centres[-1] if side > 0 else centres[0])]
        for r in range(n):
            if r == m:
                continue
            # delta(x) = ln eta_r - ln eta_m + SATURATION_NATS = a x^2 + b x + c
            a = -0.5 * (iw2[r] - iw2[m])
            b = iw2[r] * centres[r] - iw2[m] * centres[m]
            c = -0.5 * (iw2[r] * centres[r] ** 2 - iw2[m] * centres[m] ** 2) + SATURATION_NATS
            if a == 0.0:
                if b != 0.0:
                    ends.append(-c / b)
                continue
            disc = b * b - 4.0 * a * c
            if disc < 0.0:
                continue
            roots = ((-b - math.sqrt(disc)) / (2 * a), (-b + math.sqrt(disc)) / (2 * a))
            ends.append(max(roots) if side > 0 else min(roots))
        out.append(max(ends) if side > 0 else min(ends))
    return (out[1], out[0])
