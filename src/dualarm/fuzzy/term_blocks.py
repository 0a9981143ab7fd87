"""A FuzzyDynamics's terms as blocks of its tables: the adaptation's gradient and parameter copy.

A term's parameters (``r*r`` of a pair, ``r`` of a single, consecutive in the parameter
vector) meet the sparse matrix of :class:`~dualarm.fuzzy.tables.EvaluationTables` in whole
``r x r`` blocks: in each row the term enters (its ``M_hat`` element or ``g_hat`` entry, and for
``M_hat`` the derivative rows ``dM_e/dq_a``, ``dM_e/dq_b``) its parameters multiply one feature
block, in order (value and ``dM/dq_a`` of a pair), transposed (``dM/dq_b`` of a pair) or along
its first column (a single). So the gradient of ``lam^T out`` (``out`` the evaluation vector)
and the copy of the parameters into the matrix are a few gathers of whole blocks instead of one
gather per matrix entry (a few times faster at the SDA10's 25 000 entries).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dualarm.fuzzy.tables import EvaluationTables

__all__ = ["TermBlocks"]


def _slots(
    term: NDArray[np.intp], *columns: NDArray[np.intp], pad: tuple[int, ...], n_terms: int
) -> list[NDArray[np.intp]]:
    """``columns`` of the blocks of each term laid out as (slots, n_terms), padded with ``pad``.

    Slot ``k`` of term ``t`` is its k-th block (in block order); terms with fewer blocks get
    the padding, so each slot is one gather over every term.
    """
    order = np.argsort(term, kind="stable")
    term = term[order]
    rank = np.arange(term.shape[0]) - np.searchsorted(term, term)
    n_slots = int(rank.max()) + 1 if rank.size else 0
    out = []
    for col, value in zip(columns, pad):
        table = np.full((n_slots, n_terms), value, dtype=np.intp)
        table[rank, term] = col[order]
        out.append(table)
    return out


class TermBlocks:
    """The block structure of one :class:`EvaluationTables` (see the module docstring).

    The weights ``lam`` of :meth:`gradient` follow the layout of
    :func:`dualarm.fuzzy.adaptation.model_gradient`: ``[M_hat elements (E), g_hat entries (n),
    dM_e/dq_p (E n, row e n + p), 0]``, length :attr:`n_weights`.

    Args:
        tables: the tables (kept as :attr:`tables`).
    """

    def __init__(self, tables: EvaluationTables) -> None:
        r = tables.c.shape[0]
        n, n_el = tables.sym.shape[0], tables.n_elements
        r2 = r * r
        vt, dt = tables.values, tables.derivs
        params = tables.params
        weight_row = np.concatenate([vt.rows, n_el + n + dt.rows])
        feature = np.concatenate([vt.cols, dt.cols])
        block, pos = np.divmod(tables.data_position, r2)
        n_blocks = tables.data.shape[0] // r2
        start = np.full(n_blocks, params.max(initial=0) + 1, dtype=np.intp)
        np.minimum.at(start, block, params)
        size = np.bincount(block, minlength=n_blocks)
        row_of = np.zeros(n_blocks, dtype=np.intp)
        row_of[block] = weight_row
        fblock_of = np.zeros(n_blocks, dtype=np.intp)
        fblock_of[block] = feature // r2
        # a pair's block is transposed when its parameter k = 1 (i = 0, j = 1) sits at j r + i
        transposed = np.zeros(n_blocks, dtype=bool)
        second = (pos == 1) & (size[block] == r2)
        transposed[block[second]] = (params[second] - start[block[second]]) == r
        zero = n_el + n + n_el * n  # the zero weight
        self.n_weights = zero + 1
        self._r = r
        self.tables = tables

        pair_blocks = np.flatnonzero(size == r2)
        single_blocks = np.flatnonzero(size == r)
        pair_starts = np.unique(start[pair_blocks])
        single_starts = np.unique(start[single_blocks])
        self._pair_params = pair_starts[:, None] + np.arange(r2)
        self._single_params = single_starts[:, None] + np.arange(r)
        pair_term = np.searchsorted(pair_starts, start[pair_blocks])
        single_term = np.searchsorted(single_starts, start[single_blocks])
        n_pair, n_single = pair_starts.shape[0], single_starts.shape[0]
        groups = []
        for blocks, terms, n_terms in (
            (pair_blocks[~transposed[pair_blocks]], pair_term[~transposed[pair_blocks]], n_pair),
            (pair_blocks[transposed[pair_blocks]], pair_term[transposed[pair_blocks]], n_pair),
            (single_blocks, single_term, n_single),
        ):
            slots = _slots(terms, row_of[blocks], fblock_of[blocks], pad=(zero, 0), n_terms=n_terms)
            groups.append((blocks, terms, *slots))
        self._in_order, self._transposed, self._single = groups
        # the pair slots over the stacked sources [features; features transposed per block]
        n_fblocks = tables.n_features // r2
        self._pair_rows = np.vstack((self._in_order[2], self._transposed[2]))
        self._pair_fblocks = np.vstack((self._in_order[3], self._transposed[3] + n_fblocks))
        self._single_rows, self._single_fblocks = self._single[2], self._single[3]
        # the gradient is assembled as [pairs, singles, biases] and permuted into place
        order = np.concatenate(
            [self._pair_params.ravel(), self._single_params.ravel(), tables.bias_index]
        )
        if not np.array_equal(np.sort(order), np.arange(tables.n_parameters)):  # pragma: no cover
            raise ValueError("the terms and biases do not partition the parameters")
        self._assemble = np.argsort(order)
        self._stacked = np.empty((2 * n_fblocks, r2))
        self._n_fblocks = n_fblocks
        self._bias_weights = slice(0, n_el + n)

    def gradient(self, o: NDArray[np.float64], lam: NDArray[np.float64]) -> NDArray[np.float64]:
        """``d (lam^T out) / d parameters`` at the features ``o`` (``out = S(p) o + bias``).

        Args:
            o: the features at q (:meth:`EvaluationTables.features`).
            lam: the weights of the evaluation rows (layout: the class docstring).
        """
        r, nf = self._r, self._n_fblocks
        stacked = self._stacked  # rows: the feature blocks, then each transposed
        stacked[:nf] = o.reshape(-1, r * r)
        stacked[nf:].reshape(-1, r, r)[:] = stacked[:nf].reshape(-1, r, r).transpose(0, 2, 1)
        # sum over a term's blocks k of its weight times its features (einsum: ~2x a product)
        pair = np.einsum(
            "kt,ktj->tj", lam.take(self._pair_rows), stacked.take(self._pair_fblocks, axis=0)
        )
        single_source = stacked[:nf, ::r]  # a single term's features: its block's first column
        single = np.einsum(
            "kt,ktj->tj",
            lam.take(self._single_rows),
            single_source.take(self._single_fblocks, axis=0),
        )
        parts = (pair.ravel(), single.ravel(), lam[self._bias_weights])
        grad: NDArray[np.float64] = np.concatenate(parts).take(self._assemble)
        return grad

    def copy_parameters(self, parameters: NDArray[np.float64]) -> None:
        """Write every parameter into the tables' sparse matrix and biases."""
        r, t = self._r, self.tables
        data = t.data.reshape(-1, r * r)
        pair = parameters.take(self._pair_params)
        blocks, terms = self._in_order[:2]
        data[blocks] = pair.take(terms, axis=0)
        blocks, terms = self._transposed[:2]
        data[blocks] = pair.reshape(-1, r, r).transpose(0, 2, 1).reshape(-1, r * r)[terms]
        blocks, terms = self._single[:2]
        t.data.reshape(-1, r, r)[blocks, :, 0] = parameters.take(self._single_params)[terms]
        t.bias[t.bias_rows] = parameters[t.bias_index]
