"""Offline fit of a :class:`~dualarm.fuzzy.FuzzyDynamics` to a nominal model (least squares).

The fit is ridge least squares of every element of ``M`` and ``g`` on ``n_samples`` states
drawn uniformly in the box ``[q_min, q_max]``; a ``FitReport`` gives errors on held-out
states (:mod:`dualarm.fuzzy.accuracy`). The terms of every element are chosen first, from the
nominal model, by central finite differences on sample states (see
:mod:`dualarm.fuzzy.dynamics` for the structure).

Accuracy, and what to fit over
------------------------------
A second-order additive form cannot represent the many-joint products of sines and cosines that
``M`` and ``g`` of a 7-axis arm contain over its *whole* joint range. Measured on the project's
SDA10 (15 joints, defaults, 200 held-out states; median / max):

* fitted over the full joint limits: ``M`` 23 % / 58 %, ``g`` 56 % / 99 % (relative to the
  RMS of ``||g||``), ``C v`` 54 %, and ``M_hat`` not positive definite at 10 % of the states;
* fitted over a box of +-0.5 rad around mid-range: ``M`` 0.5 % / 1.6 %, ``g`` 3.4 % / 15 %,
  ``C v`` 7.6 % / 33 %, ``M_hat`` positive definite everywhere; about 9 100 parameters,
  1.5 s to fit.

So fit over the task's operating box (the joint range of the planned motion plus a margin),
not over the joint limits; joints that do not affect ``M`` or ``g`` (a vertical torso axis)
cost nothing whatever their range.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from dualarm._validation import as_finite_vector
from dualarm.dynamics import DynamicsModel
from dualarm.errors import ConfigError
from dualarm.fuzzy.accuracy import check_model, model_gravity, model_mass
from dualarm.fuzzy.membership import GaussianGrid

__all__ = ["FitOptions", "FittedStructure", "fit_structure"]

#: Relative size below which an element of M or g counts as identically zero.
_ZERO_TOL = 1e-9
#: Relative size below which a sensitivity or interaction is ignored.
_TERM_TOL = 1e-6
#: Finite-difference step for the sensitivity estimates [rad or m].
_FD_STEP = 1e-3


def _is_int(value: Any, least: int) -> bool:
    return (
        not isinstance(value, bool)
        and isinstance(value, (int, np.integer))
        and bool(value >= least)
    )


def _is_real(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float))


@dataclass(frozen=True)
class FitOptions:
    """The keyword options of :meth:`FuzzyDynamics.fit <dualarm.fuzzy.FuzzyDynamics.fit>`.

    Attributes:
        n_memberships: memberships per joint ``r``, >= 2.
        overlap: membership level where neighbours cross, in (0, 1); wide overlaps give
            smoother fits and better derivatives (``C_hat``).
        grid_margin: the membership grid of each joint spans the box widened by
            ``grid_margin`` times its width on each side, >= 0. Normalised Gaussians flatten
            at the outer centres, so a margin keeps the box edges inside the basis; it
            clearly improves ``dM_hat/dq`` (hence ``C_hat``) near the edges.
        max_pairs: most pair terms per element, >= 0.
        max_singles: most single-joint terms per element, >= 0.
        n_test: held-out states for the report, >= 1.
        n_sensitivity: states for the finite-difference term selection, >= 1; costs
            ``n_sensitivity (2 nv^2 + 2)`` evaluations of ``mass_matrix`` and ``gravity``.
        ridge: Tikhonov weight relative to the mean diagonal of each normal matrix, > 0
            (needed: overlapping terms make the plain normal matrix singular).
    """

    n_memberships: int = 5
    overlap: float = 0.8
    grid_margin: float = 0.25
    max_pairs: int = 6
    max_singles: int = 6
    n_test: int = 200
    n_sensitivity: int = 16
    ridge: float = 1e-8

    def __post_init__(self) -> None:
        for name, least in (
            ("n_memberships", 2),
            ("max_pairs", 0),
            ("max_singles", 0),
            ("n_test", 1),
            ("n_sensitivity", 1),
        ):
            value = getattr(self, name)
            if not _is_int(value, least):
                raise ConfigError(f"{name} must be an integer >= {least}, got {value!r}")
        margin, overlap, ridge = self.grid_margin, self.overlap, self.ridge
        if not (_is_real(margin) and math.isfinite(margin) and margin >= 0):
            raise ConfigError(f"grid_margin must be finite and >= 0, got {margin!r}")
        if not (_is_real(overlap) and 0.0 < overlap < 1.0):
            raise ConfigError(f"overlap must be in the open interval (0, 1), got {overlap!r}")
        if not (_is_real(ridge) and math.isfinite(ridge) and ridge > 0.0):
            raise ConfigError(f"ridge must be finite and > 0, got {ridge!r}")

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> FitOptions:
        """Build from keywords, rejecting unknown ones with the list of valid names."""
        valid = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise ConfigError(
                f"unknown fit option(s) {', '.join(map(repr, unknown))}; valid: {', '.join(valid)}"
            )
        return cls(**kwargs)

    def min_samples(self) -> int:
        """10 training states per parameter of the largest possible element."""
        r = int(self.n_memberships)
        return 10 * (int(self.max_pairs) * r * r + int(self.max_singles) * r + 1)


class FittedStructure(NamedTuple):
    """The constructor arguments of a fitted FuzzyDynamics (see its class docstring)."""

    grids: tuple[GaussianGrid, ...]
    mass_elements: NDArray[np.intp]
    mass_terms: NDArray[np.intp]
    gravity_terms: NDArray[np.intp]
    parameters: NDArray[np.float64]


def _check_box(
    model: DynamicsModel, q_min: Any, q_max: Any, v_max: Any
) -> tuple[int, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(nv, q_lo, q_hi, v_hi)`` validated against the model, or ConfigError."""
    n = check_model(model)
    q_lo = as_finite_vector(q_min, "q_min", size=n, error=ConfigError)
    q_hi = as_finite_vector(q_max, "q_max", size=n, error=ConfigError)
    v_hi = as_finite_vector(v_max, "v_max", size=n, error=ConfigError)
    bad = np.flatnonzero(q_lo >= q_hi)
    if bad.size:
        i = int(bad[0])
        raise ConfigError(
            f"q_min must be < q_max; joint {i} has q_min={q_lo[i]:g} >= q_max={q_hi[i]:g}"
        )
    bad = np.flatnonzero(v_hi <= 0.0)
    if bad.size:
        i = int(bad[0])
        raise ConfigError(f"v_max must be > 0; joint {i} has v_max={v_hi[i]:g}")
    return n, q_lo, q_hi, v_hi


def _check_samples(n_samples: Any, options: FitOptions) -> int:
    n_min = options.min_samples()
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)):
        raise ConfigError(f"n_samples must be an integer >= {n_min}, got {n_samples!r}")
    if n_samples < n_min:
        raise ConfigError(
            f"n_samples must be >= {n_min} (10 per parameter of the largest element), "
            f"got {n_samples}"
        )
    return int(n_samples)


def fit_structure(
    model: DynamicsModel,
    q_min: Any,
    q_max: Any,
    v_max: Any,
    n_samples: int,
    rng: np.random.Generator,
    options: FitOptions,
) -> tuple[FittedStructure, tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]]:
    """Terms and ridge least-squares parameters of a fuzzy ``M_hat``, ``g_hat`` for ``model``.

    Draws the training states from ``rng``. Returns the structure and the validated box
    ``(q_lo, q_hi, v_hi)`` (for :func:`dualarm.fuzzy.accuracy.fit_report`).
    """
    n, q_lo, q_hi, v_hi = _check_box(model, q_min, q_max, v_max)
    n_samples = _check_samples(n_samples, options)
    r = int(options.n_memberships)
    margin = options.grid_margin
    grids = tuple(
        GaussianGrid.uniform(
            float(lo) - margin * float(hi - lo),
            float(hi) + margin * float(hi - lo),
            r,
            float(options.overlap),
        )
        for lo, hi in zip(q_lo, q_hi)
    )
    iu = np.triu_indices(n)
    n_up = iu[0].shape[0]

    def sample(q: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.concatenate([model_mass(model, q, n)[iu], model_gravity(model, q, n)])

    q_train = rng.uniform(q_lo, q_hi, size=(n_samples, n))
    y_train = np.stack([sample(q) for q in q_train])
    s1, s2 = _sensitivities(sample, q_train[: int(options.n_sensitivity)], 0.5 * (q_hi - q_lo))
    scale_m = float(np.max(np.abs(y_train[:, :n_up])))
    scale_g = float(np.max(np.abs(y_train[:, n_up:])))

    # Structure: modelled elements of M, and the terms of every element.
    elements: list[tuple[int, int]] = []
    m_terms: list[tuple[int, int, int]] = []
    columns: list[int] = []  # column of y_train of each modelled element
    for col in range(n_up):
        zero = _ZERO_TOL * scale_m
        if np.max(np.abs(y_train[:, col])) <= zero and s1[col].max() <= zero:
            continue  # structural zero
        e = len(elements)
        elements.append((int(iu[0][col]), int(iu[1][col])))
        columns.append(col)
        for a, b in _select_terms(s1[col], s2[col], options.max_pairs, options.max_singles, zero):
            m_terms.append((e, a, b))
    g_terms: list[tuple[int, int, int]] = []
    for j in range(n):
        zero = _ZERO_TOL * scale_g
        for a, b in _select_terms(
            s1[n_up + j], s2[n_up + j], options.max_pairs, options.max_singles, zero
        ):
            g_terms.append((j, a, b))

    solver = _RidgeSolver(grids, q_train, float(options.ridge))
    m_theta, m_bias = solver.solve_all(m_terms, [y_train[:, col] for col in columns])
    g_theta, g_bias = solver.solve_all(g_terms, [y_train[:, n_up + j] for j in range(n)])
    structure = FittedStructure(
        grids,
        np.array(elements, dtype=np.intp).reshape(-1, 2),
        np.array(m_terms, dtype=np.intp).reshape(-1, 3),
        np.array(g_terms, dtype=np.intp).reshape(-1, 3),
        np.concatenate(m_theta + [m_bias] + g_theta + [g_bias]),
    )
    return structure, (q_lo, q_hi, v_hi)


def _sensitivities(
    sample: Any, states: NDArray[np.float64], half_range: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Range-scaled first-order sensitivities and pair interactions of every output.

    Returns ``s1`` (n_out, nv) with ``RMS(dy/dq_i) h_i`` and ``s2`` (n_out, nv, nv), upper
    triangle, with ``RMS(d^2 y / dq_a dq_b) h_a h_b``, from central differences.
    """
    n = states.shape[1]
    h = _FD_STEP
    step = np.eye(n) * h
    acc1: NDArray[np.float64] | None = None
    acc2: NDArray[np.float64] | None = None
    for q in states:
        plus = np.stack([sample(q + step[i]) for i in range(n)])
        minus = np.stack([sample(q - step[i]) for i in range(n)])
        d1 = ((plus - minus) / (2 * h)).T  # (n_out, n)
        d2 = np.zeros((d1.shape[0], n, n))
        for a in range(n):
            for b in range(a + 1, n):
                fpp = sample(q + step[a] + step[b])
                fpm = sample(q + step[a] - step[b])
                fmp = sample(q - step[a] + step[b])
                fmm = sample(q - step[a] - step[b])
                d2[:, a, b] = (fpp - fpm - fmp + fmm) / (4 * h * h)
        acc1 = d1 * d1 if acc1 is None else acc1 + d1 * d1
        acc2 = d2 * d2 if acc2 is None else acc2 + d2 * d2
    assert acc1 is not None and acc2 is not None
    m = states.shape[0]
    s1 = np.sqrt(acc1 / m) * half_range
    s2 = np.sqrt(acc2 / m) * half_range[:, None] * half_range[None, :]
    return s1, s2


def _select_terms(
    s1: NDArray[np.float64], s2: NDArray[np.float64], max_pairs: int, max_singles: int, zero: float
) -> list[tuple[int, int]]:
    """Pairs with the largest interaction, then singles for sensitive joints not in a pair."""
    n = s1.shape[0]
    tol = max(zero, _TERM_TOL * max(float(s1.max()), float(s2.max()) if s2.size else 0.0))
    ia, ib = np.triu_indices(n, 1)
    strength = s2[ia, ib]
    order = np.argsort(-strength, kind="stable")
    pairs = [(int(ia[t]), int(ib[t])) for t in order[:max_pairs] if strength[t] > tol]
    covered = {i for p in pairs for i in p}
    singles = [
        (int(i), -1)
        for i in np.argsort(-s1, kind="stable")
        if s1[i] > tol and int(i) not in covered
    ][:max_singles]
    return sorted(pairs) + sorted(singles)


class _RidgeSolver:
    """Ridge least squares on the additive fuzzy basis; Gram matrices shared between elements."""

    def __init__(
        self, grids: tuple[GaussianGrid, ...], q: NDArray[np.float64], ridge: float
    ) -> None:
        self.mu = [g.normalized(q[:, i]) for i, g in enumerate(grids)]
        self.n = q.shape[0]
        self.ridge = ridge
        self.features: dict[tuple[int, int], NDArray[np.float64]] = {}
        self.factors: dict[tuple[tuple[int, int], ...], tuple[Any, NDArray[np.float64]]] = {}

    def _feature(self, a: int, b: int) -> NDArray[np.float64]:
        """Basis of one term on the training states: (n, r) or (n, r * r)."""
        if (a, b) not in self.features:
            if b < 0:
                self.features[(a, b)] = self.mu[a]
            else:
                x, y = self.mu[a], self.mu[b]
                self.features[(a, b)] = (x[:, :, None] * y[:, None, :]).reshape(
                    self.n, x.shape[1] * y.shape[1]
                )
        return self.features[(a, b)]

    def solve_all(
        self, terms: list[tuple[int, int, int]], targets: list[NDArray[np.float64]]
    ) -> tuple[list[NDArray[np.float64]], NDArray[np.float64]]:
        """Per output ``i``: the parameters of its terms ``(i, a, b)`` and its bias."""
        theta: list[NDArray[np.float64]] = []
        bias = np.zeros(len(targets))
        for i, y in enumerate(targets):
            sol = self.solve([(a, b) for ii, a, b in terms if ii == i], y)
            theta.append(sol[:-1])
            bias[i] = sol[-1]
        return theta, bias

    def solve(self, terms: list[tuple[int, int]], y: NDArray[np.float64]) -> NDArray[np.float64]:
        """Parameters of ``terms`` (``(a, b)``, ``b = -1`` single) followed by the bias."""
        key = tuple(terms)
        if key not in self.factors:
            phi = np.hstack([self._feature(a, b) for a, b in terms] + [np.ones((self.n, 1))])
            gram = phi.T @ phi
            gram[np.diag_indices_from(gram)] += self.ridge * float(np.trace(gram)) / gram.shape[0]
            self.factors[key] = (scipy.linalg.cho_factor(gram), phi)
        factor, phi = self.factors[key]
        return np.asarray(scipy.linalg.cho_solve(factor, phi.T @ y))
