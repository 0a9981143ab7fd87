"""The evaluation tables of a :class:`~dualarm.fuzzy.FuzzyDynamics`: features and sparse maps.

Every element of ``M_hat`` and ``g_hat`` is a sum of terms ``mu_a^T Theta mu_b`` (pair),
``mu_a^T theta`` (single) and a bias (see :mod:`dualarm.fuzzy.dynamics`). All term bases,
and the bases of their derivatives, are entries of one outer product

    O = u (x) [mu, 1],   u = [mu_0, dmu_0, mu_1, dmu_1, ...] (length 2 n r),
    mu = [mu_0, mu_1, ...] (length n r)

of the stacked per-joint normalised memberships ``mu_i(q_i)`` and their derivatives, so the
values of ``M_hat`` and ``g_hat`` and the derivatives ``dM_hat_e / dq_p`` are one sparse
matrix-vector product whose non-zeros are parameters. The rows of that product are laid out
as :class:`Layout` describes, with zero rows where a gather needs a structural zero.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.sparse
from numpy.typing import NDArray

from dualarm.errors import ConfigError
from dualarm.fuzzy.membership import GaussianGrid

try:  # the BSR product kernel behind scipy.sparse (private, but there since scipy 1.8)
    from scipy.sparse._sparsetools import bsr_matvec as _bsr_matvec
except ImportError:  # pragma: no cover - another scipy layout: the public product
    _bsr_matvec = None

__all__ = [
    "EvaluationTables",
    "SparseTable",
    "check_grids",
    "check_structure",
    "check_terms",
    "int_array",
    "term_inputs",
    "term_sizes",
]


def int_array(value: Any, name: str, cols: int) -> NDArray[np.intp]:
    """An integer array of shape (rows, cols), or ConfigError naming ``name``."""
    arr = np.asarray(value)
    if arr.size == 0:
        return np.zeros((0, cols), dtype=np.intp)
    if arr.ndim != 2 or arr.shape[1] != cols or arr.dtype.kind not in "iu":
        raise ConfigError(
            f"{name} must be an integer array of shape (rows, {cols}), got shape {arr.shape} "
            f"and dtype {arr.dtype}"
        )
    return arr.astype(np.intp)


def term_sizes(terms: NDArray[np.intp], r: int) -> NDArray[np.intp]:
    """Parameters per term: ``r*r`` for a pair, ``r`` for a single joint."""
    return np.where(terms[:, 2] >= 0, r * r, r).astype(np.intp)


def term_inputs(terms: NDArray[np.intp]) -> tuple[int, ...]:
    """The joints a set of terms ``(element, a, b)`` depends on."""
    return tuple(sorted({int(i) for i in terms[:, 1:].ravel() if i >= 0}))


def check_terms(terms: NDArray[np.intp], name: str, n_rows: int, n: int) -> None:
    """ConfigError unless every row of ``terms`` is ``(row in 0..n_rows-1, a, b)`` on n joints."""
    if terms.size and (
        np.any(terms[:, 0] < 0)
        or np.any(terms[:, 0] >= n_rows)
        or np.any(terms[:, 1] < 0)
        or np.any(terms[:, 1:] >= n)
        or np.any(terms[:, 2] < -1)
    ):
        raise ConfigError(
            f"{name} rows must be (element in 0..{n_rows - 1}, a, b) with joint a in "
            f"0..{n - 1} and b in -1..{n - 1} (-1: single-joint term)"
        )


def check_grids(grids: tuple[GaussianGrid, ...]) -> int:
    """The common number of memberships ``r``, or ConfigError."""
    if not grids or not all(isinstance(g, GaussianGrid) for g in grids):
        raise ConfigError("grids must be a non-empty sequence of GaussianGrid, one per joint")
    r = grids[0].size
    for i, g in enumerate(grids):
        if g.size != r:
            raise ConfigError(
                f"grids[{i}] has {g.size} memberships; every joint needs {r} (as grids[0])"
            )
    return r


def check_structure(
    grids: tuple[GaussianGrid, ...], mass_elements: Any, mass_terms: Any, gravity_terms: Any
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """The validated ``(mass_elements, mass_terms, gravity_terms)`` of a FuzzyDynamics.

    Raises:
        ConfigError: naming what is wrong (see the FuzzyDynamics class docstring for the form).
    """
    check_grids(grids)
    n = len(grids)
    elements = int_array(mass_elements, "mass_elements", 2)
    if elements.size and (
        np.any(elements < 0) or np.any(elements >= n) or np.any(elements[:, 0] > elements[:, 1])
    ):
        raise ConfigError(f"mass_elements must hold pairs (j, k) with 0 <= j <= k < {n}")
    if np.unique(elements, axis=0).shape[0] != elements.shape[0]:
        raise ConfigError("mass_elements must not repeat an element")
    m_terms = int_array(mass_terms, "mass_terms", 3)
    g_terms = int_array(gravity_terms, "gravity_terms", 3)
    check_terms(m_terms, "mass_terms", elements.shape[0], n)
    check_terms(g_terms, "gravity_terms", n, n)
    return elements, m_terms, g_terms


def _entries(
    terms: NDArray[np.intp], sizes: NDArray[np.intp], offset: int, n: int, r: int
) -> dict[str, NDArray[np.intp]]:
    """Sparse entries of a term set in the outer-product feature vector.

    Entry ``((a, c, i), (b, j))`` of ``O`` (``c`` = 0: ``mu_a``, 1: ``dmu_a``) is at
    ``((2 a + c) r + i) (n r + 1) + b r + j``; the constant 1 is at column ``n r`` of each row.
    """
    nb = n * r + 1
    starts = offset + np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.intp)
    pair = terms[:, 2] >= 0
    out: dict[str, list[NDArray[np.intp]]] = {k: [] for k in ("el", "a", "par", "col_v", "col_da")}
    outb: dict[str, list[NDArray[np.intp]]] = {k: [] for k in ("el_b", "b", "par_b", "col_db")}
    # Pair terms: Theta[i, j] multiplies mu_a[i] mu_b[j].
    tp = terms[pair]
    if tp.shape[0]:
        k = np.arange(r * r)
        i, j = np.divmod(k, r)
        el = np.repeat(tp[:, 0], r * r)
        a = np.repeat(tp[:, 1], r * r)
        b = np.repeat(tp[:, 2], r * r)
        ii = np.tile(i, tp.shape[0])
        jj = np.tile(j, tp.shape[0])
        par = (np.repeat(starts[pair], r * r) + np.tile(k, tp.shape[0])).astype(np.intp)
        out["el"].append(el)
        out["a"].append(a)
        out["par"].append(par)
        out["col_v"].append(((2 * a) * r + ii) * nb + b * r + jj)
        out["col_da"].append(((2 * a + 1) * r + ii) * nb + b * r + jj)
        outb["el_b"].append(el)
        outb["b"].append(b)
        outb["par_b"].append(par)
        outb["col_db"].append(((2 * b + 1) * r + jj) * nb + a * r + ii)
    # Single terms: theta[i] multiplies mu_a[i].
    ts = terms[~pair]
    if ts.shape[0]:
        i = np.tile(np.arange(r), ts.shape[0])
        a = np.repeat(ts[:, 1], r)
        out["el"].append(np.repeat(ts[:, 0], r))
        out["a"].append(a)
        out["par"].append((np.repeat(starts[~pair], r) + i).astype(np.intp))
        out["col_v"].append(((2 * a) * r + i) * nb + n * r)
        out["col_da"].append(((2 * a + 1) * r + i) * nb + n * r)
    return {
        key: (np.concatenate(val) if val else np.zeros(0, dtype=np.intp)).astype(np.intp)
        for key, val in {**out, **outb}.items()
    }


def _flat_factor(row: NDArray[np.intp], k: NDArray[np.intp], n: int, r: int) -> NDArray[np.intp]:
    """Position of entry ``k`` of block-factor row ``row`` in the flat ``[mu, dmu, e_0]``."""
    a, c = np.divmod(row, 2)
    inside = c * r * n + k * n + a
    return np.where(row == 2 * n, 2 * r * n + k, inside).astype(np.intp)


class SparseTable:
    """The non-zeros of a sparse matrix whose entries are parameters, sorted by row.

    Entry ``t`` is ``parameters[params[t]]`` at ``(rows[t], cols[t])``.
    """

    def __init__(
        self, rows: NDArray[np.intp], cols: NDArray[np.intp], params: NDArray[np.intp]
    ) -> None:
        order = np.argsort(rows, kind="stable")
        self.rows = rows[order]
        self.cols = cols[order]
        self.params = params[order]


class EvaluationTables:
    """Feature constants, sparse tables and the row layout of one FuzzyDynamics structure.

    Layout of the evaluation vector ``out = S O + bias`` (``S`` the stacked sparse matrix):
    ``out[:E]`` the modelled elements of ``M`` (``E`` of them), ``out[E]`` a zero,
    ``out[E + 1 : E + 1 + n]`` ``g``, then ``(E + 1) n`` derivatives with
    ``out[deriv].reshape(E + 1, n)[e, p] = dM_e / dq_p`` (its last row zero).

    Args:
        grids: one GaussianGrid per joint, each with ``r`` memberships.
        elements: the modelled elements ``(j, k)`` of ``M``, shape (E, 2).
        m_terms: the terms of ``M``'s elements, shape (T_m, 3).
        g_terms: the terms of ``g``, shape (T_g, 3).
    """

    def __init__(
        self,
        grids: Sequence[GaussianGrid],
        elements: NDArray[np.intp],
        m_terms: NDArray[np.intp],
        g_terms: NDArray[np.intp],
    ) -> None:
        n, r, n_el = len(grids), grids[0].size, elements.shape[0]
        self.elements = elements
        self.n_elements = n_el
        self._init_memberships(grids)
        size_m, size_g = term_sizes(m_terms, r), term_sizes(g_terms, r)
        self.n_parameters = int(size_m.sum() + n_el + size_g.sum() + n)
        self.n_mass_parameters = int(size_m.sum() + n_el)
        off_bm = int(size_m.sum())
        off_tg = off_bm + n_el
        off_bg = off_tg + int(size_g.sum())
        self.bias_index = np.concatenate(
            [np.arange(off_bm, off_bm + n_el), np.arange(off_bg, off_bg + n)]
        ).astype(np.intp)
        m_ent = _entries(m_terms, size_m, 0, n, r)
        g_ent = _entries(g_terms, size_g, off_tg, n, r)
        # Values: rows 0..E-1 are M elements, E..E+n-1 are g entries.
        self.values = SparseTable(
            np.concatenate([m_ent["el"], n_el + g_ent["el"]]),
            np.concatenate([m_ent["col_v"], g_ent["col_v"]]),
            np.concatenate([m_ent["par"], g_ent["par"]]),
        )
        self.n_mass_values = m_ent["el"].shape[0]  # the M entries come first in ``values``
        # Derivatives of M: row e*n + p holds dM_e/dq_p.
        self.derivs = SparseTable(
            np.concatenate([m_ent["el"] * n + m_ent["a"], m_ent["el_b"] * n + m_ent["b"]]),
            np.concatenate([m_ent["col_da"], m_ent["col_db"]]),
            np.concatenate([m_ent["par"], m_ent["par_b"]]),
        )
        self._init_layout(n, r, elements)

    def _init_memberships(self, grids: Sequence[GaussianGrid]) -> None:
        # per-joint constants as (r, n) arrays: memberships down, joints across
        self.c = np.stack([g.centres for g in grids], axis=1)
        self.iw = 1.0 / np.stack([g.widths for g in grids], axis=1)
        # Inputs are clipped to the universe of discourse [first centre, last centre].
        self.q_lo = self.c[0].copy()
        self.q_hi = self.c[-1].copy()
        # Inside it the largest membership is at least exp(-1/2 max(gap / (s_i + s_i+1))^2);
        # only when that could underflow is the largest exponent subtracted first.
        worst = 0.0
        for g in grids:
            if g.size > 1:
                gaps = np.diff(g.centres) / (g.widths[:-1] + g.widths[1:])
                worst = max(worst, 0.5 * float(np.max(gaps)) ** 2)
        self.shift = worst > 600.0
        self._ones_r = np.ones(self.c.shape[0])
        self._minus_half = np.full(self.c.shape, -0.5)

    def _init_layout(self, n: int, r: int, elements: NDArray[np.intp]) -> None:
        n_el = elements.shape[0]
        # M assembly: sym[j, k] -> index into out, the zero at E for structural zeros.
        sym = np.full((n, n), n_el, dtype=np.intp)
        if n_el:
            sym[elements[:, 0], elements[:, 1]] = np.arange(n_el)
            sym[elements[:, 1], elements[:, 0]] = np.arange(n_el)
        self.sym = sym
        self.gravity = slice(n_el + 1, n_el + 1 + n)
        self.deriv = slice(n_el + 1 + n, n_el + 1 + n + (n_el + 1) * n)
        # The Coriolis vector C v = dM/dt v - 1/2 (v^T dM/dq_p v)_p; the second part is
        # sum_e weight_e v_j v_k dM_e/dq_p, with weight 1 for j != k (M_jk and M_kj) and 1/2
        # for j == k; the zero row gets weight 0.
        self.elem_j = np.append(elements[:, 0], 0).astype(np.intp)
        self.elem_k = np.append(elements[:, 1], 0).astype(np.intp)
        self.half_weight = np.append(np.where(elements[:, 0] != elements[:, 1], 1.0, 0.5), 0.0)
        self._init_matrix(n, r)

    def _init_matrix(self, n: int, r: int) -> None:
        """The stacked block-sparse matrix: values (g after the zero row), then derivatives."""
        n_el = self.n_elements
        vt, dt = self.values, self.derivs
        rows = np.concatenate(
            [np.where(vt.rows < n_el, vt.rows, vt.rows + 1), dt.rows + self.deriv.start]
        )
        n_rows = self.deriv.stop
        # Every entry of O is u_x m_y (module docstring), and those a term uses come in r x r
        # blocks: (mu_a or dmu_a) (x) mu_b for pairs, (mu_a or dmu_a) (x) 1 for singles. Blocks
        # are numbered by their (x, y) rows in the block factors G (see :meth:`features`), the
        # constant 1 as the unit row e_0, and stored as 1 x r^2 blocks of a BSR matrix.
        x, y = np.divmod(np.concatenate([vt.cols, dt.cols]), n * r + 1)
        x_row, i = np.divmod(x, r)  # G row 2 a + c: mu_a (c = 0) or dmu_a (c = 1)
        b, j = np.divmod(y, r)
        single = y == n * r
        y_row = np.where(single, 2 * n, 2 * b)  # G row 2 b (mu_b) or the unit row 2 n
        j = np.where(single, 0, j)
        keys, block = np.unique(x_row * (2 * n + 1) + y_row, return_inverse=True)
        block_x, block_y = np.divmod(keys, 2 * n + 1)
        # feature f = block * r^2 + i r + j is G[block_x, i] G[block_y, j], read from the flat
        # factors [mu, dmu, e_0] (mu, dmu as (r, n): row 2 a + c, column i at c r n + i n + a)
        grid_i, grid_j = np.divmod(np.arange(r * r), r)
        fx, fy = block_x[:, None], block_y[:, None]
        self._factor_x = _flat_factor(fx, grid_i, n, r).ravel()
        self._factor_y = _flat_factor(fy, grid_j, n, r).ravel()
        # feature index of each entry, for the adaptation's gradients
        position = i * r + j
        feature = block * (r * r) + position
        vt.cols, dt.cols = feature[: vt.cols.shape[0]], feature[vt.cols.shape[0] :]
        # one BSR block per (row, feature block) pair
        pairs, slot = np.unique(rows * keys.size + block, return_inverse=True)
        block_rows, block_cols = np.divmod(pairs, keys.size)
        indptr = np.zeros(n_rows + 1, dtype=np.int64)
        np.cumsum(np.bincount(block_rows, minlength=n_rows), out=indptr[1:])
        self.matrix = scipy.sparse.bsr_matrix(
            (np.zeros((pairs.size, 1, r * r)), block_cols.astype(np.int64), indptr),
            shape=(n_rows, keys.size * r * r),
        )
        self._data_position = (slot * (r * r) + position).astype(np.intp)
        self.params = np.concatenate([vt.params, dt.params])
        n_v = vt.rows.shape[0]
        self.mass_data = (slice(None, self.n_mass_values), slice(n_v, None))
        self.gravity_data = slice(self.n_mass_values, n_v)
        self.bias = np.zeros(n_rows)
        self._bias_rows = np.concatenate([np.arange(n_el), np.arange(n) + n_el + 1])
        # scratch for the flat factors [mu, dmu, e_0] (mu, dmu as (r, n)), refilled per call
        self._factors = np.zeros(2 * r * n + r)
        self._factors[2 * r * n] = 1.0
        self._factor_mu = self._factors[: r * n].reshape(r, n)
        self._factor_dmu = self._factors[r * n : 2 * r * n].reshape(r, n)
        self._data = self.matrix.data.reshape(-1)  # a view: set_parameters writes through it
        self._block_size = r * r
        if np.unique(self._data_position).shape[0] != self._data_position.shape[0]:
            raise ConfigError("two terms of one element share a feature block")  # pragma: no cover

    @property
    def n_features(self) -> int:
        """The length of :meth:`features`: the ``r x r`` feature blocks, flat."""
        return int(self._factor_x.shape[0])

    @property
    def data(self) -> NDArray[np.float64]:
        """The sparse matrix's values, flat (n_blocks r^2,): a view, writable."""
        return self._data

    @property
    def data_position(self) -> NDArray[np.intp]:
        """Where each entry of ``values`` then ``derivs`` sits in :attr:`data`."""
        return self._data_position

    @property
    def bias_rows(self) -> NDArray[np.intp]:
        """The rows of the evaluation vector that hold the biases of :attr:`bias_index`."""
        return self._bias_rows

    def set_parameters(
        self, parameters: NDArray[np.float64], mass: bool = True, gravity: bool = True
    ) -> None:
        """Copy ``parameters`` into the sparse matrix and the biases (M's, g's or both)."""
        data = self._data
        if mass:
            for sl in self.mass_data:
                data[self._data_position[sl]] = parameters[self.params[sl]]
        if gravity:
            sl = self.gravity_data
            data[self._data_position[sl]] = parameters[self.params[sl]]
        self.bias[self._bias_rows] = parameters[self.bias_index]

    def features(self, qa: NDArray[np.float64], key: bytes | None = None) -> NDArray[np.float64]:
        """The features at joint positions ``qa``: the r x r blocks of ``O`` terms use.

        Args:
            qa: joint positions [rad], a finite float array of shape (nv,).
            key: ``qa.tobytes()``, if the caller has it.
        """
        if key is None:
            key = qa.tobytes()
        qc = np.minimum(np.maximum(qa, self.q_lo), self.q_hi)
        z = qc - self.c
        z *= self.iw
        ell = z * z
        ell *= self._minus_half  # an array: numpy's scalar operands cost more per call
        if self.shift:
            ell -= ell.max(axis=0)
        w = np.exp(ell, out=ell)
        # mu and dmu are written into the flat factors [mu, dmu, e_0] the features are read from
        mu = np.divide(w, self._ones_r.dot(w), out=self._factor_mu)
        z *= self.iw  # (q - c) / sigma^2 = -(d ln eta / dq)
        mz = mu * z
        dmu = np.multiply(mu, self._ones_r.dot(mz), out=self._factor_dmu)
        dmu -= mz
        if qc.tobytes() != key:  # clipped inputs: the model is constant outside its box
            dmu[:, qc != qa] = 0.0
        factors = self._factors
        features: NDArray[np.float64] = factors.take(self._factor_x)
        features *= factors.take(self._factor_y)
        return features

    def evaluate(self, features: NDArray[np.float64]) -> NDArray[np.float64]:
        """The evaluation vector ``out`` (see the class docstring) for ``features``."""
        out = self.bias.copy()
        m = self.matrix
        if _bsr_matvec is None:
            out += m @ features
        else:  # scipy's own kernel without its wrapper's checks: out += m @ features
            n_rows, n_cols = m.shape
            k = self._block_size
            _bsr_matvec(n_rows, n_cols // k, 1, k, m.indptr, m.indices, self._data, features, out)
        return out

    def mass_derivative(self, out: NDArray[np.float64]) -> NDArray[np.float64]:
        """``dfull[j, k, p] = d M_hat_jk / d q_p``, shape (nv, nv, nv), from ``out``."""
        return out[self.deriv].reshape(-1, self.sym.shape[0])[self.sym]

    def coriolis(self, out: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        """The Christoffel ``C_hat(q, v)`` (nv, nv) from ``out`` at q and the velocities v."""
        dfull = self.mass_derivative(out)
        c = v @ dfull  # c[j, k] = sum_i dM_ji/dq_k v_i = ((dM/dq_k) v)_j
        c -= c.T.copy()
        c += dfull @ v  # dM/dt
        c *= 0.5
        return c

    def inverse_dynamics(
        self, out: NDArray[np.float64], v: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """``M_hat a + C_hat v + g_hat`` from ``out`` at q, without forming ``C_hat``.

        With the element derivatives ``D[e, p] = dM_hat_e / dq_p``,
        ``C_hat v = (dM_hat/dt) v - 1/2 (v^T (dM_hat/dq_p) v)_p`` and
        ``dM_hat/dt = sum_p D_p v_p``.
        """
        deriv = out[self.deriv].reshape(-1, v.shape[0])  # row e: dM_e/dq; the last row is zero
        quad = v.take(self.elem_j)
        quad *= v.take(self.elem_k)
        quad *= self.half_weight
        tau: NDArray[np.float64] = out.take(self.sym).dot(a)
        tau += deriv.dot(v).take(self.sym).dot(v)
        tau -= quad.dot(deriv)
        tau += out[self.gravity]
        return tau
