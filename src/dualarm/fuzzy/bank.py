"""Many zero-order TSK systems of one structure, evaluated at once (paper eq. 25-26).

:class:`FuzzyBank` evaluates many systems with the same structure at once (one per joint in the
adaptive compensator of paper eq. 25-26: ``n_systems`` 2-input systems on ``(e_i, e'_i)``). With
shared grids of equal widths per input it uses a linear form of the log-weights (one matrix
product for all rules of all systems) and needs about eight numpy calls: basis and output for
15 joints of 25 rules take about 15 us on the development machine, some 16 bare numpy ufunc
calls (``benchmarks/bench_fuzzy.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError
from dualarm.fuzzy.membership import Z_CLIP, GaussianGrid, relative_log_from_scaled
from dualarm.fuzzy.system import check_grids

__all__ = ["FuzzyBank", "rowdot"]

_F8 = np.dtype(np.float64)


@dataclass(frozen=True, eq=False)
class FuzzyBank:
    """``n_systems`` zero-order TSK systems with full grids of one shape, evaluated at once.

    System ``i`` sees input row ``x[i]`` (shape (n_in,)) and has its own consequents
    ``theta[i]`` (shape (n_rules,)); its basis is the outer product of its per-input normalised
    memberships (rule order as in :class:`FuzzySystem`: last input fastest), and its output is
    ``y_i = zeta_i(x_i)^T theta_i``. System ``i`` equals
    ``FuzzySystem(system_grids(i), theta=theta[i])``.

    The consequents are passed to each call rather than stored, because an adaptive controller
    owns and updates them every step (paper section 3: ``Theta_i' = Gamma_i zeta(x_i) s_i``).

    Build with :meth:`shared` (every system uses the same grids, e.g. 15 joints on
    ``(e_i, e'_i)``) or :meth:`per_system` (each system its own grids, same sizes). Shared grids
    with equal widths per input take the fast path: inputs are clipped to the grids'
    saturation points and the log-weights are ``x K + gamma`` (the squared terms cancel in the
    normalisation), so no max subtraction is needed; other grids take a general path with
    log-domain normalisation. Both agree with :class:`FuzzySystem` to rounding.

    Attributes:
        centres: membership centres per input, a tuple of n_in arrays of shape
            (n_systems, n_j), in the inputs' units.
        widths: membership widths, same shapes as ``centres``, > 0.
    """

    centres: tuple[NDArray[np.float64], ...]
    widths: tuple[NDArray[np.float64], ...]
    _stack_c: NDArray[np.float64] | None = field(init=False, repr=False, default=None)
    _stack_iw: NDArray[np.float64] | None = field(init=False, repr=False, default=None)
    _inv_w: tuple[NDArray[np.float64], ...] = field(init=False, repr=False, default=())
    _fast: tuple[NDArray[np.float64], ...] | None = field(init=False, repr=False, default=None)
    _sat: tuple[NDArray[np.float64], ...] = field(init=False, repr=False, default=())
    _ones: NDArray[np.float64] = field(init=False, repr=False, default_factory=lambda: np.ones(1))
    _input_shape: tuple[int, int] = field(init=False, repr=False, default=(0, 0))

    def __post_init__(self) -> None:
        centres = tuple(np.array(c, dtype=float) for c in self.centres)
        widths = tuple(np.array(w, dtype=float) for w in self.widths)
        if not centres or len(widths) != len(centres):
            raise ConfigError(
                f"centres and widths must be non-empty tuples of equal length (one per input), "
                f"got {len(centres)} and {len(widths)}"
            )
        n_sys = centres[0].shape[0] if centres[0].ndim == 2 else -1
        sat_lo: list[NDArray[np.float64]] = []
        sat_hi: list[NDArray[np.float64]] = []
        for j, (c, w) in enumerate(zip(centres, widths)):
            if c.ndim != 2 or c.shape[0] != n_sys or n_sys < 1 or w.shape != c.shape:
                raise ConfigError(
                    f"centres[{j}] and widths[{j}] must both have shape (n_systems, n_{j}) with "
                    f"the same n_systems >= 1, got {c.shape} and {w.shape}"
                )
            sat = np.array([GaussianGrid(c[i], w[i]).saturation for i in range(n_sys)])
            sat_lo.append(sat[:, 0])
            sat_hi.append(sat[:, 1])
            c.setflags(write=False)
            w.setflags(write=False)
        inv_w = tuple(1.0 / w for w in widths)
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "widths", widths)
        object.__setattr__(self, "_inv_w", inv_w)
        if len({c.shape[1] for c in centres}) == 1:
            object.__setattr__(self, "_stack_c", np.stack(centres, axis=1))
            object.__setattr__(self, "_stack_iw", np.stack(inv_w, axis=1))
        object.__setattr__(self, "_sat", (np.stack(sat_lo, axis=1), np.stack(sat_hi, axis=1)))
        fast = _linear_form(centres, widths, self._sat)
        if fast is not None:
            # constants at full shape, so the 1 kHz loop does not broadcast; the bounds in
            # Fortran order, as the compensator passes the transpose of its (2, nv) error rows
            lo, hi, k_mat, gamma = fast
            tile = (n_sys, 1)
            lo_f, hi_f = np.asfortranarray(np.tile(lo, tile)), np.asfortranarray(np.tile(hi, tile))
            fast = (lo_f, hi_f, k_mat, np.tile(gamma, tile))
        object.__setattr__(self, "_fast", fast)
        object.__setattr__(self, "_ones", np.ones(int(np.prod([c.shape[1] for c in centres]))))
        object.__setattr__(self, "_input_shape", (n_sys, len(centres)))

    @classmethod
    def shared(cls, grids: Sequence[GaussianGrid], n_systems: int) -> FuzzyBank:
        """``n_systems`` systems that all use ``grids`` (one GaussianGrid per input)."""
        gs = check_grids(grids, "grids")
        if isinstance(n_systems, bool) or not isinstance(n_systems, (int, np.integer)):
            raise ConfigError(f"n_systems must be an integer >= 1, got {n_systems!r}")
        if n_systems < 1:
            raise ConfigError(f"n_systems must be an integer >= 1, got {n_systems}")
        return cls(
            tuple(np.tile(g.centres, (int(n_systems), 1)) for g in gs),
            tuple(np.tile(g.widths, (int(n_systems), 1)) for g in gs),
        )

    @classmethod
    def per_system(cls, grids: Sequence[Sequence[GaussianGrid]]) -> FuzzyBank:
        """One tuple of per-input grids per system; all systems need the same grid sizes."""
        per = [check_grids(g, f"grids[{i}]") for i, g in enumerate(grids)]
        if not per:
            raise ConfigError("grids must describe at least one system, got 0")
        shape = tuple(g.size for g in per[0])
        for i, gs in enumerate(per):
            if tuple(g.size for g in gs) != shape:
                raise ConfigError(
                    f"grids[{i}] has sizes {tuple(g.size for g in gs)}; every system needs the "
                    f"sizes of grids[0], {shape}"
                )
        n_in = len(shape)
        return cls(
            tuple(np.stack([gs[j].centres for gs in per]) for j in range(n_in)),
            tuple(np.stack([gs[j].widths for gs in per]) for j in range(n_in)),
        )

    @property
    def n_systems(self) -> int:
        """Number of systems (rows of ``x`` and ``theta``)."""
        return int(self.centres[0].shape[0])

    @property
    def n_inputs(self) -> int:
        """Number of inputs per system."""
        return len(self.centres)

    @property
    def n_rules(self) -> int:
        """Rules per system, the product of the grid sizes."""
        return int(np.prod([c.shape[1] for c in self.centres]))

    def system_grids(self, i: int) -> tuple[GaussianGrid, ...]:
        """The per-input grids of system ``i``."""
        return tuple(GaussianGrid(c[i], w[i]) for c, w in zip(self.centres, self.widths))

    def basis(self, x: Any) -> NDArray[np.float64]:
        """Normalised bases ``zeta_i(x_i)``, shape (n_systems, n_rules); ``dy_i / dtheta_i``.

        Args:
            x: inputs, shape (n_systems, n_in), one row per system, in the inputs' units.
                Not checked for NaN (this is the 1 kHz inner loop): NaN in gives NaN out.
        """
        if self._fast is None:
            return self._general_basis(self._checked(x))
        w, total = self.weights(x)
        w /= total[:, None]
        return w

    @property
    def input_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(lo, hi)``, each (n_systems, n_in): the saturation points inputs are clipped to.

        Beyond them one membership of each input dominates the others by ``exp(50)``
        (:attr:`GaussianGrid.saturation`), so clipping changes no basis by more than about
        ``1e-21``.
        """
        return self._sat[0].copy(), self._sat[1].copy()

    def weights(
        self, x: Any, clipped: bool = False
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Rule weights ``w_i`` (n_systems, n_rules) and their sums, ``zeta_i = w_i / total_i``.

        The adaptive compensator's 1 kHz path: it folds the normalisation into its own
        per-system scalars instead of dividing every weight. On the general path (see the
        class docstring) the weights are the bases and the sums are 1.

        Args:
            x: inputs, shape (n_systems, n_in), one row per system (not checked for NaN).
            clipped: ``x`` is already within :attr:`input_bounds` (the caller clipped it).
        """
        fast = self._fast
        if (
            clipped
            and fast is not None
            and type(x) is np.ndarray
            and x.dtype is _F8
            and x.shape == self._input_shape
        ):
            log_w = x.dot(fast[2])  # the 1 kHz path: a float array the caller clipped
        else:
            xa = self._checked(x)
            if fast is None:
                return self._general_basis(xa), np.ones(self.n_systems)
            if not clipped:
                xa = np.minimum(np.maximum(xa, fast[0]), fast[1])
            log_w = xa.dot(fast[2])
        gamma = fast[3]
        log_w += gamma
        w = np.exp(log_w, out=log_w)
        return w, w.dot(self._ones)

    def _checked(self, x: Any) -> NDArray[np.float64]:
        xa = np.asarray(x, dtype=float)
        if xa.shape != self._input_shape:
            raise ConfigError(
                f"x must have shape ({self.n_systems}, {self.n_inputs}) (n_systems, n_inputs), "
                f"got shape {xa.shape}"
            )
        return xa

    def _general_basis(self, xa: NDArray[np.float64]) -> NDArray[np.float64]:
        n_sys = self.n_systems
        xa = np.minimum(np.maximum(xa, self._sat[0]), self._sat[1])
        if self._stack_c is not None and self._stack_iw is not None:
            mus = _normalized_inplace((xa[:, :, None] - self._stack_c) * self._stack_iw)
            zeta = mus[:, 0, :]
            for j in range(1, self.n_inputs):
                zeta = (zeta[:, :, None] * mus[:, j, None, :]).reshape(n_sys, -1)
            return zeta if self.n_inputs > 1 else zeta.copy()
        zeta = _normalized_inplace((xa[:, 0, None] - self.centres[0]) * self._inv_w[0])
        for j in range(1, self.n_inputs):
            mu = _normalized_inplace((xa[:, j, None] - self.centres[j]) * self._inv_w[j])
            zeta = (zeta[:, :, None] * mu[:, None, :]).reshape(n_sys, -1)
        return zeta

    def output(self, x: Any, theta: Any) -> NDArray[np.float64]:
        """Outputs ``y_i = zeta_i(x_i)^T theta_i``, shape (n_systems,).

        Args:
            x: inputs, shape (n_systems, n_in).
            theta: consequents, shape (n_systems, n_rules), in the outputs' unit.
        """
        return self.basis_and_output(x, theta)[1]

    def basis_and_output(
        self, x: Any, theta: Any
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Bases (n_systems, n_rules) and outputs (n_systems,) in one pass.

        The adaptive compensator needs both each step: the outputs for the torque and the bases
        for the update ``theta_i += dt Gamma_i zeta_i s_i``.
        """
        zeta = self.basis(x)
        th = np.asarray(theta, dtype=float)
        if th.shape != zeta.shape:
            raise ConfigError(
                f"theta must have shape {zeta.shape} (n_systems, n_rules), got shape {th.shape}"
            )
        return zeta, rowdot(zeta, th)


def _einsum_rowdot(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.einsum("ij,ij->i", a, b)


#: Row-wise dot product ``(a * b).sum(axis=-1)``: numpy >= 2 has the faster ``vecdot`` ufunc.
rowdot = getattr(np, "vecdot", _einsum_rowdot)


def _normalized_inplace(z: NDArray[np.float64]) -> NDArray[np.float64]:
    """Turn scaled distances ``z`` (..., n) into normalised memberships along the last axis.

    The log-memberships are taken relative to the largest one (exactly 0), so the largest weight
    is exactly 1 and the normalisation is never 0/0, however far out the input is.
    """
    np.clip(z, -Z_CLIP, Z_CLIP, out=z)
    w = np.exp(relative_log_from_scaled(z))
    w /= w.sum(axis=-1, keepdims=True)
    return w


#: Largest summed |log-weight| the fast path accepts (exp(600) is far from overflow).
_MAX_LOG_WEIGHT = 600.0
#: Largest |slope * input| the fast path accepts, bounding cancellation to ~1e-12.
_MAX_SLOPE_INPUT = 1.0e4


def _linear_form(
    centres: tuple[NDArray[np.float64], ...],
    widths: tuple[NDArray[np.float64], ...],
    saturation: tuple[NDArray[np.float64], ...],
) -> tuple[NDArray[np.float64], ...] | None:
    """Precomputed fast path for shared grids with equal widths per input, or None.

    With equal widths ``sigma_j`` the rule log-weights are ``-sum_j (x_j - c_j)^2 / (2 sigma_j^2)``;
    the ``x_j^2`` parts are common to all rules and cancel in the normalisation, leaving the
    linear form ``L(x) = x K + gamma``: one matrix product gives every rule's log-weight. Inputs
    are clipped to the grids' saturation points, which keeps ``|L|`` bounded, so ``exp`` needs
    no max subtraction. Returns ``(lo, hi, K, gamma)`` or None when the grids do not qualify.
    """
    n_in = len(centres)
    slopes, offsets, bound = [], [], 0.0
    for j, (c_all, w_all) in enumerate(zip(centres, widths)):
        c, w = c_all[0], w_all[0]
        if np.any(c_all != c) or np.any(w_all != w) or np.any(w != w[0]):
            return None  # per-system grids or unequal widths: general path
        sigma2 = float(w[0]) ** 2
        lo, hi = float(saturation[0][0, j]), float(saturation[1][0, j])
        if c.shape[0] == 1:
            slopes.append(np.zeros(1))
            offsets.append(np.zeros(1))
            continue
        mid = 0.5 * (c[0] + c[-1])
        cc = c - mid
        slope = cc / sigma2
        offset = -0.5 * cc * cc / sigma2
        ends = np.abs(np.outer([lo - mid, hi - mid], slope) + offset)
        bound += float(ends.max())
        if float(np.max(np.abs(slope))) * max(abs(lo), abs(hi)) > _MAX_SLOPE_INPUT:
            return None
        slopes.append(slope)
        offsets.append(offset - slope * mid)
    if bound > _MAX_LOG_WEIGHT:
        return None
    sizes = tuple(sl.shape[0] for sl in slopes)
    rules = np.indices(sizes).reshape(n_in, -1)
    k_mat = np.stack([slopes[j][rules[j]] for j in range(n_in)])
    gamma = np.sum([offsets[j][rules[j]] for j in range(n_in)], axis=0)
    return (saturation[0][0].copy(), saturation[1][0].copy(), k_mat, gamma)
