"""Zero-order Takagi-Sugeno-Kang fuzzy systems (paper eq. 9-10, 13, 15, 25-26).

A zero-order TSK system with ``n_in`` inputs has one :class:`~dualarm.fuzzy.GaussianGrid` per
input and a set of rules; rule ``k`` picks one membership index ``r_kj`` of every input ``j``.
With the product t-norm its firing strength is ``w_k(x) = prod_j eta_j^{r_kj}(x_j)``, the
normalised basis (paper eq. 10) is

    zeta_k(x) = w_k(x) / sum_l w_l(x)

and the output (paper eq. 9) is ``Y(x) = zeta(x)^T Theta``, linear in the rule consequents
``Theta`` (shape (n_rules,) or (n_rules, n_out)). Hence ``basis(x)`` is also the gradient of
``Y`` with respect to ``Theta``: ``dY / dTheta_k = zeta_k(x)``, which is what adaptive laws such
as ``Theta' = Gamma zeta(x) s`` (paper section 3) and least-squares fits use.

Rules are either the *full grid* (every combination, ``n_rules = prod_j n_j``, ordered like
``numpy.ndindex``: the last input's membership index varies fastest) or a *pruned* rule set given
as an integer array (n_rules, n_in) of per-input membership indices (the paper keeps 33 rules).
:meth:`FuzzySystem.prune` builds such a set from sample data.

Numerics: the full grid is separable, ``sum_k w_k = prod_j sum_r eta_j^r``, so the basis is the
outer product of per-input normalised memberships, each computed in the log domain (max
exponent subtracted). A pruned set is normalised in the log domain over its rules. Either way the
basis is finite, non-negative and sums to 1 for every finite input, however far from the centres.

Many systems of one structure evaluated at once: :class:`~dualarm.fuzzy.FuzzyBank`
(:mod:`dualarm.fuzzy.bank`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dualarm.errors import ConfigError
from dualarm.fuzzy.membership import GaussianGrid

__all__ = ["FuzzySystem", "check_grids"]


def check_grids(grids: Any, name: str) -> tuple[GaussianGrid, ...]:
    """``grids`` as a non-empty tuple of GaussianGrid, or ConfigError naming ``name``."""
    if isinstance(grids, GaussianGrid):
        grids = (grids,)
    try:
        out = tuple(grids)
    except TypeError as exc:
        raise ConfigError(f"{name} must be a sequence of GaussianGrid, got {grids!r}") from exc
    if not out:
        raise ConfigError(f"{name} must hold at least one GaussianGrid (one per input), got 0")
    for j, g in enumerate(out):
        if not isinstance(g, GaussianGrid):
            raise ConfigError(f"{name}[{j}] must be a GaussianGrid, got {type(g).__name__}")
    return out


@dataclass(frozen=True, eq=False)
class FuzzySystem:
    """A zero-order TSK fuzzy system ``Y(x) = zeta(x)^T Theta`` (paper eq. 9-10).

    Attributes:
        grids: one GaussianGrid per input, in input order.
        rules: None for the full grid, or an integer array (n_rules, n_in) whose row ``k`` holds
            the membership index of each input used by rule ``k``; rows must be distinct. After
            construction this always holds the rule array (the full grid in ``ndindex`` order).
        theta: rule consequents ``Theta``, shape (n_rules,) or (n_rules, n_out), in the unit of
            the output; None means zeros of shape (n_rules,).
        full_grid: True when the rules are the full grid (set on construction).
    """

    grids: tuple[GaussianGrid, ...]
    rules: NDArray[np.intp] | None = None
    theta: NDArray[np.float64] | None = None
    full_grid: bool = field(init=False, default=True)

    def __post_init__(self) -> None:
        grids = check_grids(self.grids, "grids")
        sizes = tuple(g.size for g in grids)
        full = self.rules is None
        if full:
            rules = np.indices(sizes).reshape(len(sizes), -1).T.copy()
        else:
            rules = _check_rules(self.rules, sizes)
        n_rules = rules.shape[0]
        if self.theta is None:
            theta = np.zeros(n_rules)
        else:
            theta = np.array(self.theta, dtype=float)
            if theta.ndim not in (1, 2) or theta.shape[0] != n_rules:
                raise ConfigError(
                    f"theta must have shape ({n_rules},) or ({n_rules}, n_out) for {n_rules} "
                    f"rules, got shape {theta.shape}"
                )
            if not np.all(np.isfinite(theta)):
                raise ConfigError("theta must be finite")
        rules.setflags(write=False)
        theta.setflags(write=False)
        object.__setattr__(self, "grids", grids)
        object.__setattr__(self, "rules", rules)
        object.__setattr__(self, "theta", theta)
        object.__setattr__(self, "full_grid", full)

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``n_in``."""
        return len(self.grids)

    @property
    def n_rules(self) -> int:
        """Number of rules (length of the basis)."""
        assert self.rules is not None
        return int(self.rules.shape[0])

    @property
    def n_outputs(self) -> int:
        """Number of outputs: 1 for a vector ``theta``, else ``theta.shape[1]``."""
        assert self.theta is not None
        return 1 if self.theta.ndim == 1 else int(self.theta.shape[1])

    def _inputs(self, x: Any) -> tuple[NDArray[np.float64], bool]:
        """``x`` as a finite (B, n_in) array and whether it was a single input."""
        try:
            xa = np.asarray(x, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"x must be an array of numbers, got {x!r}") from exc
        single = xa.ndim <= 1
        xa = xa.reshape(1, -1) if single else xa
        if xa.ndim != 2 or xa.shape[1] != self.n_inputs:
            raise ConfigError(
                f"x must have shape ({self.n_inputs},) or (B, {self.n_inputs}), "
                f"got shape {np.shape(x)}"
            )
        if not np.all(np.isfinite(xa)):
            raise ConfigError("x must be finite; got NaN or inf")
        return xa, single

    def basis(self, x: Any) -> NDArray[np.float64]:
        """Normalised basis ``zeta(x)`` (paper eq. 10), equal to ``dY / dTheta``.

        Args:
            x: one input, shape (n_in,), or a batch, shape (B, n_in), in the inputs' units.

        Returns:
            ``zeta``, shape (n_rules,) or (B, n_rules): non-negative, each row sums to 1.
        """
        xa, single = self._inputs(x)
        zeta = self._basis(xa)
        return zeta[0] if single else zeta

    def _basis(self, xa: NDArray[np.float64]) -> NDArray[np.float64]:
        """Basis of a checked (B, n_in) batch."""
        batch = xa.shape[0]
        if self.full_grid:
            zeta = self.grids[0].normalized(xa[:, 0])
            for j in range(1, self.n_inputs):
                mu = self.grids[j].normalized(xa[:, j])
                zeta = (zeta[:, :, None] * mu[:, None, :]).reshape(batch, -1)
            return zeta
        assert self.rules is not None
        ell = np.zeros((batch, self.n_rules))
        for j, grid in enumerate(self.grids):
            ell += grid.relative_log_membership(xa[:, j])[:, self.rules[:, j]]
        ell -= ell.max(axis=1, keepdims=True)
        w = np.exp(ell, out=ell)
        w /= w.sum(axis=1, keepdims=True)
        return w

    def output(self, x: Any) -> NDArray[np.float64]:
        """Output ``Y(x) = zeta(x)^T Theta`` (paper eq. 9).

        Args:
            x: one input (n_in,) or a batch (B, n_in).

        Returns:
            Shape (), (n_out,), (B,) or (B, n_out), following ``x`` and ``theta``.
        """
        assert self.theta is not None
        return self.basis(x) @ self.theta

    __call__ = output

    def with_theta(self, theta: Any) -> FuzzySystem:
        """The same rules with consequents ``theta`` (shape (n_rules,) or (n_rules, n_out))."""
        return dataclasses.replace(self, rules=None if self.full_grid else self.rules, theta=theta)

    def fit(self, x: Any, y: Any, ridge: float = 0.0) -> FuzzySystem:
        """Least-squares consequents: ``argmin ||zeta(X) Theta - Y||^2 + ridge ||Theta||^2``.

        Args:
            x: sample inputs, shape (B, n_in).
            y: sample outputs, shape (B,) or (B, n_out).
            ridge: Tikhonov weight >= 0 (0: minimum-norm least squares).

        Returns:
            A new system with the fitted ``theta``.
        """
        xa, _ = self._inputs(x)
        ya = np.asarray(y, dtype=float)
        if ya.ndim not in (1, 2) or ya.shape[0] != xa.shape[0] or not np.all(np.isfinite(ya)):
            raise ConfigError(
                f"y must be finite with shape ({xa.shape[0]},) or ({xa.shape[0]}, n_out), "
                f"got shape {ya.shape}"
            )
        if not (np.isfinite(ridge) and ridge >= 0.0):
            raise ConfigError(f"ridge must be finite and >= 0, got {ridge!r}")
        zeta = self._basis(xa)
        if ridge > 0.0:
            zeta = np.vstack([zeta, np.sqrt(ridge) * np.eye(self.n_rules)])
            pad = np.zeros((self.n_rules,) + ya.shape[1:])
            ya = np.concatenate([ya, pad])
        theta = np.linalg.lstsq(zeta, ya, rcond=None)[0]
        return self.with_theta(theta)

    def firing_totals(self, x: Any) -> NDArray[np.float64]:
        """Total normalised firing ``sum_b zeta_k(x_b)`` of each rule over sample inputs ``x``."""
        xa, _ = self._inputs(x)
        return self._basis(xa).sum(axis=0)

    def prune(self, x: Any, n_keep: int) -> FuzzySystem:
        """Keep the ``n_keep`` rules that fire most over the sample inputs ``x``.

        A rule's score is its total normalised firing ``sum_b zeta_k(x_b)`` over the samples
        (:meth:`firing_totals`): the rules the data never reaches are dropped. The kept rules stay
        in their original order and keep their ``theta`` rows; the basis is renormalised over the
        kept rules. Ties are broken towards the lower rule index.

        Args:
            x: representative inputs, shape (B, n_in).
            n_keep: number of rules to keep, 1 <= n_keep <= n_rules (the paper keeps 33).
        """
        if isinstance(n_keep, bool) or not isinstance(n_keep, (int, np.integer)):
            raise ConfigError(f"n_keep must be an integer, got {n_keep!r}")
        if not 1 <= n_keep <= self.n_rules:
            raise ConfigError(f"n_keep must be in [1, {self.n_rules}], got {n_keep}")
        totals = self.firing_totals(x)
        keep = np.sort(np.argsort(-totals, kind="stable")[: int(n_keep)])
        assert self.rules is not None and self.theta is not None
        return FuzzySystem(self.grids, rules=self.rules[keep], theta=self.theta[keep])


def _check_rules(rules: Any, sizes: tuple[int, ...]) -> NDArray[np.intp]:
    """Validated copy of a pruned rule array, shape (n_rules, n_in)."""
    arr = np.array(rules)
    n_in = len(sizes)
    if arr.ndim != 2 or arr.shape[1] != n_in or arr.shape[0] == 0:
        raise ConfigError(
            f"rules must be an integer array of shape (n_rules >= 1, {n_in}), got shape {arr.shape}"
        )
    if arr.dtype.kind not in "iu":
        raise ConfigError(f"rules must hold integer membership indices, got dtype {arr.dtype}")
    arr = arr.astype(np.intp)
    for j, n in enumerate(sizes):
        bad = np.flatnonzero((arr[:, j] < 0) | (arr[:, j] >= n))
        if bad.size:
            k = int(bad[0])
            raise ConfigError(
                f"rules[{k}, {j}] is {arr[k, j]}; input {j} has {n} memberships, valid 0..{n - 1}"
            )
    if np.unique(arr, axis=0).shape[0] != arr.shape[0]:
        raise ConfigError("rules must be distinct; rules has repeated rows")
    return arr
