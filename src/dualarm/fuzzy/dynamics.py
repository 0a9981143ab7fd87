"""Fuzzy approximation of the rigid-body dynamics ``M(q)``, ``C(q, v)``, ``g(q)`` (paper eq. 12-16).

The paper models every element of the inertia matrix ``A`` (here ``M``) and of ``B`` (here
``C``) by its own zero-order TSK system (eq. 13, 15) on the joint states, with ``3^5`` and
``3^10`` rules. A full product grid over all 15 joints of the SDA10 would need ``3^15``
(14 million) rules per element, so that is not what is built here. The structure below keeps
the paper's element-wise form ``a_jk(q) = zeta_jk(q)^T phi_jk`` (each element linear in its own
parameters, with a fuzzy basis) and makes it tractable.

Structure
---------
* **Memberships.** Every joint ``i`` has one GaussianGrid of ``r`` uniform memberships over
  its fitted interval ``[q_min_i, q_max_i]`` widened by a quarter of its width on each side
  (default ``r = 5``; neighbours cross at membership 0.8: the wide overlap and the margin make
  ``M_hat`` smooth up to the edges, which roughly halves the error of its derivatives, hence of
  ``C_hat``, against crossing at 0.5 without margin); ``mu_i(q_i)`` are its normalised
  memberships. Inputs are clipped to the outer centres (the universe of discourse), so outside
  the grid the model holds its boundary values and its derivatives there are zero.
* **Elements.** ``M`` is symmetric, so only ``j <= k`` is modelled. Each element ``y`` of ``M``
  and each entry of ``g`` is an *additive fuzzy system* (a second-order ANOVA / HDMR form): a
  bias, 2-input zero-order TSK systems on pairs of joints (full ``r x r`` grids, product
  t-norm, normalised basis) and 1-input TSK systems on single joints,

      y(q) ~ b + sum_{(a, b) in P} mu_a(q_a)^T Theta_ab mu_b(q_b)
               + sum_{i in S} mu_i(q_i)^T theta_i.

  The terms are chosen per element from the nominal model by central finite differences on
  sample states: the pairs ``P`` are the (at most ``max_pairs``, default 6) joint pairs with the
  largest range-scaled interaction ``RMS(d^2 y / dq_a dq_b) h_a h_b`` (``h_i`` the half range
  of joint ``i``), and the singles ``S`` the (at most ``max_singles``, default 6) joints with the
  largest range-scaled sensitivity ``RMS(dy / dq_i) h_i`` not already in a pair. For a serial
  chain ``M`` never depends on the first joint, and in a tree two joints on different branches
  (left and right arm) have ``M_jk = 0`` identically: elements that vanish on every sample are
  *structural zeros* and carry no parameters; elements that do not vary get a bias only.
* **Coriolis from M (Christoffel symbols).** ``C`` is not fitted separately: it is derived
  from the fuzzy ``M_hat`` analytically (the basis is differentiable in closed form),

      C_hat_jk = sum_i 1/2 (dM_hat_jk/dq_i + dM_hat_ji/dq_k - dM_hat_ik/dq_j) v_i,

  so ``C_hat v`` is exactly the Coriolis/centrifugal vector of the kinetic energy
  ``1/2 v^T M_hat v``, ``dM_hat/dt - 2 C_hat`` is skew-symmetric for any parameters, and
  ``C_hat`` has no parameters of its own: adapting ``M_hat`` adapts ``C_hat`` consistently.
  (Pinocchio's ``computeCoriolisMatrix`` is the same Christoffel form of the true ``M``.)

Accuracy, and what to fit over
------------------------------
The fit is ridge least squares of every element on ``n_samples`` states drawn uniformly in the
box ``[q_min, q_max]``; :attr:`FuzzyDynamics.fit_report` gives errors on held-out states. A
second-order additive form cannot represent the many-joint products of sines and cosines that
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

Evaluation
----------
All term bases are read from one outer product of the stacked per-joint memberships and their
derivatives; the elements, and their derivatives for ``C_hat``, are then one sparse
matrix-vector product each. The last state's features are cached, so ``mass_matrix(q)``,
``coriolis_matrix(q, v)`` and ``gravity(q)`` called on the same ``q`` cost little more than
:meth:`FuzzyDynamics.evaluate`: about 0.12 ms together for the SDA10 on the development machine,
some 25 Pinocchio ``rnea`` calls (see ``benchmarks/bench_fuzzy.py``). An :meth:`adapt` step
costs about 0.1 ms for ``g_hat`` alone and 0.3 ms with ``M_hat``.

Online adaptation
-----------------
:meth:`FuzzyDynamics.adapt` is a Slotine-Li style gradient law on the parameters, driven by the
sliding variable ``s = e' + Lambda e`` (``e = q - q_d``), with ``v_ref = q_d' - Lambda e`` and
``a_ref = q_d'' - Lambda e'``. The model is linear in its parameters ``p``:
``Y(q, v, v_ref, a_ref) p = M_hat(q) a_ref + C_hat(q, v) v_ref + g_hat(q)``, and one explicit
Euler step of ``p' = -Gamma Y^T s`` is taken, with ``Gamma = gain_m I`` on the parameters of
``M_hat`` (hence also of ``C_hat``) and ``gain_g I`` on those of ``g_hat``, followed by a
projection of each group onto a ball of radius ``radius_m`` / ``radius_g`` around the offline
fit, so the parameters stay bounded under persistent disturbance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import numpy as np
import scipy.linalg
import scipy.sparse
from numpy.typing import NDArray

from dualarm._validation import as_finite_vector
from dualarm.dynamics import DynamicsModel
from dualarm.errors import ConfigError, ModelError
from dualarm.fuzzy.membership import GaussianGrid

__all__ = ["DynamicsModel", "DynamicsTerms", "FitReport", "FuzzyDynamics"]

#: Relative size below which an element of M or g counts as identically zero.
_ZERO_TOL = 1e-9
#: Relative size below which a sensitivity or interaction is ignored.
_TERM_TOL = 1e-6
#: Finite-difference step for the sensitivity estimates [rad or m].
_FD_STEP = 1e-3


class DynamicsTerms(NamedTuple):
    """``M(q)`` (nv, nv), ``C(q, v)`` (nv, nv) and ``g(q)`` (nv,) at one state."""

    mass: NDArray[np.float64]
    coriolis: NDArray[np.float64]
    gravity: NDArray[np.float64]


@dataclass(frozen=True)
class FitReport:
    """Accuracy of a fitted FuzzyDynamics on held-out states (uniform in the fitted box).

    ``m_*`` are per-state ``||M_hat - M||_F / ||M||_F``. Because ``C`` and ``g`` can vanish at
    some states, their errors are normalised by the RMS norm over the held-out set:
    ``c_*`` = ``||C_hat - C||_F / RMS ||C||_F``, ``cv_*`` = ``||C_hat v - C v|| / RMS ||C v||``
    (velocities uniform in ``+-v_max``), ``g_*`` = ``||g_hat - g|| / RMS ||g||``. Each has the
    median and the max over the held-out states.

    Attributes:
        n_train: number of training states.
        n_test: number of held-out states.
        n_parameters: number of fuzzy parameters.
        m_not_pd_fraction: fraction of held-out states where ``M_hat`` is not positive definite.
    """

    n_train: int
    n_test: int
    n_parameters: int
    m_rel_err_median: float
    m_rel_err_max: float
    c_rel_err_median: float
    c_rel_err_max: float
    cv_rel_err_median: float
    cv_rel_err_max: float
    g_rel_err_median: float
    g_rel_err_max: float
    m_not_pd_fraction: float

    def as_dict(self) -> dict[str, float]:
        """The report as a plain dict."""
        return {k: float(v) for k, v in asdict(self).items()}


class FuzzyDynamics:
    """Fuzzy ``M_hat(q)``, ``C_hat(q, v)`` and ``g_hat(q)``; see the module docstring.

    Usually built by :meth:`fit`. It has the interface of the nominal model
    (``nv``, ``mass_matrix``, ``coriolis_matrix``, ``gravity``), so a controller can use
    either. Its parameters change only through :meth:`adapt` and :meth:`reset`.

    Args:
        grids: one GaussianGrid per joint, all with the same number of memberships ``r``,
            in [rad] (or [m] for prismatic joints).
        mass_elements: integer array (E, 2) of the modelled elements ``(j, k)``, ``j <= k``,
            of ``M``; all others are structural zeros.
        mass_terms: integer array (T_m, 3) of terms ``(element, a, b)``: index into
            ``mass_elements`` and input joints ``a``, ``b`` of a pair term, or ``b = -1`` for a
            single-joint term on ``a``.
        gravity_terms: integer array (T_g, 3) of terms ``(j, a, b)`` of ``g_j``, same form.
        parameters: flat parameter vector ``[mass terms, bias_m (E,), gravity terms,
            bias_g (nv,)]``, each term ``r*r`` (pair, row-major ``Theta_ab``) or ``r`` (single)
            consecutive values, in term order; [kg m^2] for ``M``, [N m] for ``g``. None: zeros.
        fit_report: the offline fit's FitReport, if any.
    """

    def __init__(
        self,
        grids: Sequence[GaussianGrid],
        mass_elements: Any,
        mass_terms: Any,
        gravity_terms: Any,
        parameters: Any = None,
        fit_report: FitReport | None = None,
    ) -> None:
        grids = tuple(grids)
        if not grids or not all(isinstance(g, GaussianGrid) for g in grids):
            raise ConfigError("grids must be a non-empty sequence of GaussianGrid, one per joint")
        r = grids[0].size
        for i, g in enumerate(grids):
            if g.size != r:
                raise ConfigError(
                    f"grids[{i}] has {g.size} memberships; every joint needs {r} (as grids[0])"
                )
        n = len(grids)
        elements = _int_array(mass_elements, "mass_elements", 2)
        if elements.size and (
            np.any(elements < 0) or np.any(elements >= n) or np.any(elements[:, 0] > elements[:, 1])
        ):
            raise ConfigError(f"mass_elements must hold pairs (j, k) with 0 <= j <= k < {n}")
        if np.unique(elements, axis=0).shape[0] != elements.shape[0]:
            raise ConfigError("mass_elements must not repeat an element")
        n_el = elements.shape[0]
        m_terms = _int_array(mass_terms, "mass_terms", 3)
        g_terms = _int_array(gravity_terms, "gravity_terms", 3)
        for name, terms, n_rows in (("mass_terms", m_terms, n_el), ("gravity_terms", g_terms, n)):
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
        size_m = _term_sizes(m_terms, r)
        size_g = _term_sizes(g_terms, r)
        n_par = int(size_m.sum() + n_el + size_g.sum() + n)
        if parameters is None:
            params = np.zeros(n_par)
        else:
            params = as_finite_vector(parameters, "parameters", size=n_par, error=ConfigError)
            params = params.copy()

        self._grids = grids
        self._n = n
        self._r = r
        self._elements = elements
        self._m_terms = m_terms
        self._g_terms = g_terms
        self._params = params
        self._reference = params.copy()
        self._reference.setflags(write=False)
        self._fit_report = fit_report
        self._n_m_params = int(size_m.sum() + n_el)
        self._cache: list[Any] | None = None
        self._build_tables(size_m, size_g)

    # -- construction helpers -------------------------------------------------------------

    def _build_tables(self, size_m: NDArray[np.intp], size_g: NDArray[np.intp]) -> None:
        """Stacked memberships, index tables and the sparse evaluation matrices."""
        n, r, n_el = self._n, self._r, self._elements.shape[0]
        self._c = np.stack([g.centres for g in self._grids])
        self._iw = 1.0 / np.stack([g.widths for g in self._grids])
        # Inputs are clipped to the universe of discourse [first centre, last centre].
        self._q_lo = self._c[:, 0].copy()
        self._q_hi = self._c[:, -1].copy()
        # Inside it the largest membership is at least exp(-1/2 max(gap / (s_i + s_i+1))^2);
        # only when that could underflow is the largest exponent subtracted first.
        worst = 0.0
        for g in self._grids:
            if g.size > 1:
                gaps = np.diff(g.centres) / (g.widths[:-1] + g.widths[1:])
                worst = max(worst, 0.5 * float(np.max(gaps)) ** 2)
        self._shift = worst > 600.0
        self._block_sum = np.kron(np.eye(n), np.ones((r, 1)))  # (n r, n): per-joint sums
        self._one = np.ones(1)
        # M assembly: sym[j, k] -> element index, or n_el for structural zeros.
        sym = np.full((n, n), n_el, dtype=np.intp)
        if n_el:
            sym[self._elements[:, 0], self._elements[:, 1]] = np.arange(n_el)
            sym[self._elements[:, 1], self._elements[:, 0]] = np.arange(n_el)
        self._sym = sym
        off_bm = int(size_m.sum())
        off_tg = off_bm + n_el
        off_bg = off_tg + int(size_g.sum())
        self._bias_index = np.concatenate(
            [np.arange(off_bm, off_bm + n_el), np.arange(off_bg, off_bg + n)]
        ).astype(np.intp)
        m_ent = _entries(self._m_terms, size_m, 0, n, r)
        g_ent = _entries(self._g_terms, size_g, off_tg, n, r)
        # Values: rows 0..n_el-1 are M elements, n_el..n_el+n-1 are g entries.
        rows_v = np.concatenate([m_ent["el"], n_el + g_ent["el"]])
        cols_v = np.concatenate([m_ent["col_v"], g_ent["col_v"]])
        par_v = np.concatenate([m_ent["par"], g_ent["par"]])
        # Derivatives of M: row e*n + p holds dM_e/dq_p.
        rows_d = np.concatenate([m_ent["el"] * n + m_ent["a"], m_ent["el_b"] * n + m_ent["b"]])
        cols_d = np.concatenate([m_ent["col_da"], m_ent["col_db"]])
        par_d = np.concatenate([m_ent["par"], m_ent["par_b"]])
        n_cols = 2 * n * r * (n * r + 1)
        self._values = _CsrTable(rows_v, cols_v, par_v, n_el + n, n_cols)
        self._derivs = _CsrTable(rows_d, cols_d, par_d, n_el * n, n_cols)
        self._n_mv = m_ent["el"].shape[0]  # value entries of M (the rest, after sorting, are g)
        self._refresh()

    def _refresh(self, mass: bool = True, gravity: bool = True) -> None:
        """Copy parameters into the sparse matrices and the bias vector; drop cached values."""
        n_mv = self._n_mv
        if mass:
            self._values.set_data(self._params, slice(None, n_mv))
            self._derivs.set_data(self._params)
        if gravity:
            self._values.set_data(self._params, slice(n_mv, None))
        self._bias = self._params[self._bias_index]
        if self._cache is not None:
            self._cache[2] = None  # the features stay valid, the values do not

    # -- public properties ----------------------------------------------------------------

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self._n

    @property
    def grids(self) -> tuple[GaussianGrid, ...]:
        """The per-joint membership grids."""
        return self._grids

    @property
    def n_parameters(self) -> int:
        """Number of fuzzy parameters (rule consequents and biases)."""
        return int(self._params.shape[0])

    @property
    def n_mass_parameters(self) -> int:
        """Number of parameters of ``M_hat`` (they come first in :attr:`parameters`)."""
        return self._n_m_params

    @property
    def parameters(self) -> NDArray[np.float64]:
        """A copy of the current flat parameter vector (layout: see the class docstring)."""
        return self._params.copy()

    @property
    def fit_report(self) -> FitReport | None:
        """Held-out accuracy of the offline fit, or None when not built by :meth:`fit`."""
        return self._fit_report

    @property
    def mass_elements(self) -> NDArray[np.intp]:
        """The modelled ``(j, k)`` elements of ``M`` (``j <= k``), shape (E, 2)."""
        return self._elements.copy()

    @property
    def mass_terms(self) -> NDArray[np.intp]:
        """The terms ``(element, a, b)`` of ``M_hat`` (``b = -1``: single joint), (T_m, 3)."""
        return self._m_terms.copy()

    @property
    def gravity_terms(self) -> NDArray[np.intp]:
        """The terms ``(j, a, b)`` of ``g_hat`` (``b = -1``: single joint), (T_g, 3)."""
        return self._g_terms.copy()

    def mass_inputs(self, j: int, k: int) -> tuple[int, ...]:
        """The joints the fuzzy ``M_jk`` depends on (empty: constant or structural zero)."""
        e = int(self._sym[j, k])
        return _inputs(self._m_terms[self._m_terms[:, 0] == e])

    def gravity_inputs(self, j: int) -> tuple[int, ...]:
        """The joints the fuzzy ``g_j`` depends on."""
        return _inputs(self._g_terms[self._g_terms[:, 0] == j])

    def with_parameters(self, parameters: Any) -> FuzzyDynamics:
        """Same structure, fit report and offline reference, with ``parameters``."""
        out = FuzzyDynamics(
            self._grids,
            self._elements,
            self._m_terms,
            self._g_terms,
            parameters,
            self._fit_report,
        )
        out._reference = self._reference
        return out

    def reset(self) -> None:
        """Undo all adaptation: restore the offline parameters."""
        self._params[:] = self._reference
        self._refresh()

    # -- evaluation -----------------------------------------------------------------------

    def _vector(self, value: Any, name: str) -> NDArray[np.float64]:
        """A finite (nv,) float array (fast path for the 1 kHz loop), or ConfigError."""
        arr = np.asarray(value, dtype=float)
        if arr.shape == (self._n,) and math.isfinite(arr.sum()):
            return arr
        return as_finite_vector(value, name, size=self._n, error=ConfigError)

    def _features(self, q: Any) -> list[Any]:
        """Cached ``[key, outer product, values]`` of state ``q`` (values filled lazily)."""
        qa = self._vector(q, "q")
        key = qa.tobytes()
        cache = self._cache
        if cache is not None and cache[0] == key:
            return cache
        qc = np.minimum(np.maximum(qa, self._q_lo), self._q_hi)
        z = (qc[:, None] - self._c) * self._iw
        ell = z * z
        ell *= -0.5
        if self._shift:
            ell -= ell.max(axis=1, keepdims=True)
        w = np.exp(ell, out=ell)
        mu = w / (w.ravel() @ self._block_sum)[:, None]
        z *= self._iw  # (q - c) / sigma^2 = -(d ln eta / dq)
        mz = mu * z
        dmu = mu * (mz.ravel() @ self._block_sum)[:, None]
        dmu -= mz
        if qc.tobytes() != key:
            dmu[qc != qa] = 0.0  # clipped inputs: the model is constant outside its box
        u = np.concatenate((mu, dmu), axis=1).ravel()
        mu_ext = np.concatenate((mu.ravel(), self._one))
        cache = [key, np.multiply.outer(u, mu_ext).ravel(), None]
        self._cache = cache
        return cache

    def _values_of(self, cache: list[Any]) -> NDArray[np.float64]:
        if cache[2] is None:
            cache[2] = self._values.matvec(cache[1]) + self._bias
        values: NDArray[np.float64] = cache[2]
        return values

    def _mass_from(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        n_el = self._elements.shape[0]
        y = np.empty(n_el + 1)
        y[:n_el] = values[:n_el]
        y[n_el] = 0.0
        return y[self._sym]

    def _dmass(self, o: NDArray[np.float64]) -> NDArray[np.float64]:
        """``dfull[j, k, p] = d M_hat_jk / d q_p``, shape (nv, nv, nv)."""
        n, n_el = self._n, self._elements.shape[0]
        d = np.empty((n_el + 1, n))
        d[:n_el] = self._derivs.matvec(o).reshape(n_el, n)
        d[n_el] = 0.0
        return d[self._sym]

    def _coriolis(self, o: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        dfull = self._dmass(o)
        c = v @ dfull  # c[j, k] = sum_i dM_ji/dq_k v_i = ((dM/dq_k) v)_j
        c -= c.T.copy()
        c += dfull @ v  # dM/dt
        c *= 0.5
        return c

    def mass_matrix(self, q: Any) -> NDArray[np.float64]:
        """Fuzzy inertia matrix ``M_hat(q)`` [kg m^2], shape (nv, nv), symmetric.

        Args:
            q: joint positions [rad], shape (nv,).
        """
        return self._mass_from(self._values_of(self._features(q)))

    def gravity(self, q: Any) -> NDArray[np.float64]:
        """Fuzzy generalised gravity ``g_hat(q)`` [N m], shape (nv,).

        Args:
            q: joint positions [rad], shape (nv,).
        """
        return self._values_of(self._features(q))[self._elements.shape[0] :].copy()

    def mass_matrix_derivative(self, q: Any) -> NDArray[np.float64]:
        """``dM_hat/dq``: array (nv, nv, nv) with ``[j, k, p] = d M_hat_jk / d q_p``."""
        return self._dmass(self._features(q)[1])

    def coriolis_matrix(self, q: Any, v: Any) -> NDArray[np.float64]:
        """Christoffel Coriolis matrix of ``M_hat``: ``C_hat(q, v)`` [kg m^2/s], (nv, nv).

        ``C_hat = 1/2 (dM_hat/dt + T - T^T)`` with ``T[:, k] = (dM_hat/dq_k) v``, so that
        ``dM_hat/dt - 2 C_hat`` is skew-symmetric.

        Args:
            q: joint positions [rad], shape (nv,).
            v: joint velocities [rad/s], shape (nv,).
        """
        o = self._features(q)[1]
        return self._coriolis(o, self._vector(v, "v"))

    def evaluate(self, q: Any, v: Any) -> DynamicsTerms:
        """``M_hat(q)``, ``C_hat(q, v)`` and ``g_hat(q)`` together.

        Args:
            q: joint positions [rad], shape (nv,).
            v: joint velocities [rad/s], shape (nv,).
        """
        cache = self._features(q)
        values = self._values_of(cache)
        n_el = self._elements.shape[0]
        return DynamicsTerms(
            self._mass_from(values),
            self._coriolis(cache[1], self._vector(v, "v")),
            values[n_el:].copy(),
        )

    # -- adaptation -----------------------------------------------------------------------

    def adapt(
        self,
        q: Any,
        s: Any,
        dt: float,
        *,
        gain_g: float,
        gain_m: float = 0.0,
        v: Any = None,
        v_ref: Any = None,
        a_ref: Any = None,
        radius_g: float = math.inf,
        radius_m: float = math.inf,
    ) -> None:
        """One step of the gradient adaptation law, in place.

        With the model linear in its parameters ``p``,
        ``Y p = M_hat(q) a_ref + C_hat(q, v) v_ref + g_hat(q)``, the step is

            p <- p - dt Gamma Y^T s,   Gamma = diag(gain_m I_m, gain_g I_g),

        followed by projection of the ``M_hat`` and ``g_hat`` parameter groups onto balls of
        radius ``radius_m`` and ``radius_g`` (Euclidean norm) around the offline fit. With
        ``e = q - q_d``, ``s = e' + Lambda e``, ``v_ref = q_d' - Lambda e`` and
        ``a_ref = q_d'' - Lambda e'``, this is the Slotine-Li law for ``tau = Y p - K s``.
        Terms whose inputs are None are left out: with only ``q`` and ``s`` it adapts
        ``g_hat`` alone, ``p_g' = -gain_g zeta_g(q)^T s`` (``zeta_g`` the gravity bases).

        Large ``gain_m`` or ``radius_m`` can make ``M_hat`` indefinite; keep the M ball small.

        Args:
            q: joint positions [rad], shape (nv,).
            s: sliding variable [rad/s], shape (nv,).
            dt: time step [s], > 0.
            gain_g: adaptation gain of the gravity parameters, >= 0 [N m / rad].
            gain_m: adaptation gain of the inertia parameters, >= 0 (needs ``a_ref``, or
                ``v`` with ``v_ref``).
            v: joint velocities [rad/s], for the ``C_hat v_ref`` term.
            v_ref: reference velocity ``q_d' - Lambda e`` [rad/s].
            a_ref: reference acceleration ``q_d'' - Lambda e'`` [rad/s^2].
            radius_g: ball radius of the gravity parameters [N m], > 0.
            radius_m: ball radius of the inertia parameters [kg m^2], > 0.
        """
        sa = self._vector(s, "s")
        for name, val in (("dt", dt), ("radius_g", radius_g), ("radius_m", radius_m)):
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not val > 0.0:
                raise ConfigError(f"{name} must be > 0, got {val!r}")
        for name, val in (("gain_g", gain_g), ("gain_m", gain_m)):
            if (
                isinstance(val, bool)
                or not isinstance(val, (int, float))
                or not (math.isfinite(val) and val >= 0.0)
            ):
                raise ConfigError(f"{name} must be finite and >= 0, got {val!r}")
        use_c = v is not None and v_ref is not None
        if gain_m > 0.0 and a_ref is None and not use_c:
            raise ConfigError("gain_m > 0 needs a_ref, or v and v_ref, to form the M_hat regressor")
        o = self._features(q)[1]
        n_el = self._elements.shape[0]
        n_m = self._n_m_params
        vt = self._values
        if gain_g > 0.0:
            sl = slice(self._n_mv, None)  # the gravity entries of the value table
            grad_g = np.bincount(
                vt.params[sl] - n_m,
                sa[vt.rows[sl] - n_el] * o[vt.cols[sl]],
                minlength=self._params.shape[0] - n_m,
            ).astype(float)
            grad_g[self._bias_index[n_el:] - n_m] += sa
            self._params[n_m:] -= (dt * gain_g) * grad_g
            self._project(slice(n_m, None), radius_g)
        if gain_m > 0.0 and n_el:
            j, k = self._elements[:, 0], self._elements[:, 1]
            grad: NDArray[np.float64] = np.zeros(n_m)
            if a_ref is not None:
                ar = self._vector(a_ref, "a_ref")
                # s^T M_hat a_ref: element (j, k) enters as s_j a_k + s_k a_j (once if j == k).
                w = sa[j] * ar[k] + np.where(j != k, sa[k] * ar[j], 0.0)
                sl = slice(None, self._n_mv)
                grad += np.bincount(vt.params[sl], w[vt.rows[sl]] * o[vt.cols[sl]], minlength=n_m)
                grad[self._bias_index[:n_el]] += w
            if use_c:
                va = self._vector(v, "v")
                vr = self._vector(v_ref, "v_ref")
                # s^T C_hat v_ref = sum_{p,a,b} coef[p, a, b] dM_ab/dq_p, with
                # coef = 1/2 (s_a v_p vr_b + s_a v_b vr_p - s_p v_b vr_a); element (j, k) gets
                # coef[p, j, k] + coef[p, k, j] (M_jk and M_kj share parameters; once if j == k).
                half = np.where(j != k, 0.5, 0.25)
                wd = np.multiply.outer(half * (sa[j] * vr[k] + sa[k] * vr[j]), va)
                wd += np.multiply.outer(half * (sa[j] * va[k] + sa[k] * va[j]), vr)
                wd -= np.multiply.outer(half * (va[k] * vr[j] + va[j] * vr[k]), sa)
                wd = wd.ravel()  # (n_el * n,): row e*n + p
                dtab = self._derivs
                grad += np.bincount(dtab.params, wd[dtab.rows] * o[dtab.cols], minlength=n_m)
            self._params[:n_m] -= (dt * gain_m) * grad
            self._project(slice(None, n_m), radius_m)
        self._refresh(mass=gain_m > 0.0, gravity=gain_g > 0.0)

    def _project(self, sl: slice, radius: float) -> None:
        dev = self._params[sl] - self._reference[sl]
        norm = float(np.linalg.norm(dev))
        if norm > radius:
            self._params[sl] = self._reference[sl] + dev * (radius / norm)

    # -- offline fit ----------------------------------------------------------------------

    @classmethod
    def fit(
        cls,
        model: DynamicsModel,
        q_min: Any,
        q_max: Any,
        v_max: Any,
        n_samples: int = 3000,
        seed: int | np.random.Generator | None = 0,
        *,
        n_memberships: int = 5,
        overlap: float = 0.8,
        grid_margin: float = 0.25,
        max_pairs: int = 6,
        max_singles: int = 6,
        n_test: int = 200,
        n_sensitivity: int = 16,
        ridge: float = 1e-8,
    ) -> FuzzyDynamics:
        """Fit fuzzy ``M_hat`` and ``g_hat`` to a nominal model by ridge least squares.

        States are drawn uniformly in the box ``[q_min, q_max]`` from
        ``numpy.random.default_rng(seed)``: ``n_samples`` for training, then ``n_test``
        held-out states (with velocities uniform in ``+-v_max``) for :attr:`fit_report`.
        Give the task's operating box rather than the joint limits (see the module docstring).

        Args:
            model: any object with ``nv`` and ``mass_matrix(q)``, ``coriolis_matrix(q, v)``,
                ``gravity(q)`` (see :class:`DynamicsModel`).
            q_min: lower corner of the fitted box [rad], shape (nv,).
            q_max: upper corner [rad], shape (nv,), > q_min.
            v_max: velocity bound [rad/s], shape (nv,), > 0 (held-out velocities).
            n_samples: training states, >= 10 times the parameters of the largest element.
            seed: seed or Generator for the sampling.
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
        n = _check_model(model)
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
        for name, val, lo in (
            ("n_memberships", n_memberships, 2),
            ("max_pairs", max_pairs, 0),
            ("max_singles", max_singles, 0),
            ("n_test", n_test, 1),
            ("n_sensitivity", n_sensitivity, 1),
        ):
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < lo:
                raise ConfigError(f"{name} must be an integer >= {lo}, got {val!r}")
        if isinstance(grid_margin, bool) or not (
            isinstance(grid_margin, (int, float))
            and math.isfinite(grid_margin)
            and grid_margin >= 0
        ):
            raise ConfigError(f"grid_margin must be finite and >= 0, got {grid_margin!r}")
        if isinstance(overlap, bool) or not (
            isinstance(overlap, (int, float)) and 0.0 < overlap < 1.0
        ):
            raise ConfigError(f"overlap must be in the open interval (0, 1), got {overlap!r}")
        if isinstance(ridge, bool) or not (
            isinstance(ridge, (int, float)) and math.isfinite(ridge) and ridge > 0.0
        ):
            raise ConfigError(f"ridge must be finite and > 0, got {ridge!r}")
        r = int(n_memberships)
        n_min = 10 * (int(max_pairs) * r * r + int(max_singles) * r + 1)
        if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)):
            raise ConfigError(f"n_samples must be an integer >= {n_min}, got {n_samples!r}")
        if n_samples < n_min:
            raise ConfigError(
                f"n_samples must be >= {n_min} (10 per parameter of the largest element), "
                f"got {n_samples}"
            )
        rng = np.random.default_rng(seed)
        grids = tuple(
            GaussianGrid.uniform(
                float(lo) - grid_margin * float(hi - lo),
                float(hi) + grid_margin * float(hi - lo),
                r,
                float(overlap),
            )
            for lo, hi in zip(q_lo, q_hi)
        )
        iu = np.triu_indices(n)
        n_up = iu[0].shape[0]

        def sample(q: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.concatenate([_mass(model, q, n)[iu], _grav(model, q, n)])

        q_train = rng.uniform(q_lo, q_hi, size=(int(n_samples), n))
        y_train = np.stack([sample(q) for q in q_train])
        s1, s2 = _sensitivities(sample, q_train[: int(n_sensitivity)], 0.5 * (q_hi - q_lo))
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
            for a, b in _select_terms(s1[col], s2[col], max_pairs, max_singles, zero):
                m_terms.append((e, a, b))
        g_terms: list[tuple[int, int, int]] = []
        for j in range(n):
            zero = _ZERO_TOL * scale_g
            for a, b in _select_terms(s1[n_up + j], s2[n_up + j], max_pairs, max_singles, zero):
                g_terms.append((j, a, b))

        solver = _RidgeSolver(grids, q_train, float(ridge))
        m_theta: list[NDArray[np.float64]] = []
        m_bias = np.zeros(len(elements))
        for e, col in enumerate(columns):
            terms = [(a, b) for ee, a, b in m_terms if ee == e]
            sol = solver.solve(terms, y_train[:, col])
            m_theta.append(sol[:-1])
            m_bias[e] = sol[-1]
        g_theta: list[NDArray[np.float64]] = []
        g_bias = np.zeros(n)
        for j in range(n):
            terms = [(a, b) for jj, a, b in g_terms if jj == j]
            sol = solver.solve(terms, y_train[:, n_up + j])
            g_theta.append(sol[:-1])
            g_bias[j] = sol[-1]
        parameters = np.concatenate(m_theta + [m_bias] + g_theta + [g_bias])
        fuzzy = cls(
            grids,
            np.array(elements, dtype=np.intp).reshape(-1, 2),
            np.array(m_terms, dtype=np.intp).reshape(-1, 3),
            np.array(g_terms, dtype=np.intp).reshape(-1, 3),
            parameters,
        )
        fuzzy._fit_report = _report(fuzzy, model, rng, q_lo, q_hi, v_hi, int(n_samples), n_test)
        return fuzzy


# -- helpers ----------------------------------------------------------------------------------


def _int_array(value: Any, name: str, cols: int) -> NDArray[np.intp]:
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


def _term_sizes(terms: NDArray[np.intp], r: int) -> NDArray[np.intp]:
    """Parameters per term: ``r*r`` for a pair, ``r`` for a single joint."""
    return np.where(terms[:, 2] >= 0, r * r, r).astype(np.intp)


def _inputs(terms: NDArray[np.intp]) -> tuple[int, ...]:
    return tuple(sorted({int(i) for i in terms[:, 1:].ravel() if i >= 0}))


def _entries(
    terms: NDArray[np.intp], sizes: NDArray[np.intp], offset: int, n: int, r: int
) -> dict[str, NDArray[np.intp]]:
    """Sparse entries of a term set in the outer-product feature vector.

    The features are ``O = u (x) [mu, 1]`` flattened, with ``u = [mu_0, dmu_0, mu_1, ...]``
    (length ``2 n r``) and ``mu = [mu_0, mu_1, ...]`` (length ``n r``); entry
    ``((a, c, i), (b, j))`` is at ``((2 a + c) r + i) (n r + 1) + b r + j`` and the constant
    1 at column ``n r`` of each row.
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
    res = {
        key: (np.concatenate(val) if val else np.zeros(0, dtype=np.intp)).astype(np.intp)
        for key, val in {**out, **outb}.items()
    }
    return res


class _CsrTable:
    """A sparse matrix whose non-zeros are parameters: ``data = parameters[params]``."""

    def __init__(
        self,
        rows: NDArray[np.intp],
        cols: NDArray[np.intp],
        params: NDArray[np.intp],
        n_rows: int,
        n_cols: int,
    ) -> None:
        order = np.argsort(rows, kind="stable")
        self.rows = rows[order]
        self.cols = cols[order]
        self.params = params[order]
        indptr = np.zeros(n_rows + 1, dtype=np.int64)
        np.cumsum(np.bincount(self.rows, minlength=n_rows), out=indptr[1:])
        self.matrix = scipy.sparse.csr_matrix(
            (np.zeros(self.rows.shape[0]), self.cols.astype(np.int64), indptr),
            shape=(n_rows, n_cols),
        )

    def set_data(self, parameters: NDArray[np.float64], sl: slice = slice(None)) -> None:
        """Copy ``parameters`` into the non-zeros (those in ``sl`` only)."""
        self.matrix.data[sl] = parameters[self.params[sl]]

    def matvec(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(self.matrix @ x)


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


def _check_model(model: Any) -> int:
    """The model's ``nv``, or ConfigError naming what is missing."""
    for name in ("mass_matrix", "coriolis_matrix", "gravity"):
        if not callable(getattr(model, name, None)):
            raise ConfigError(
                f"model must have a method {name}(); it needs mass_matrix(q), "
                f"coriolis_matrix(q, v), gravity(q) and nv, got {type(model).__name__}"
            )
    nv = getattr(model, "nv", None)
    if isinstance(nv, bool) or not isinstance(nv, (int, np.integer)) or nv < 1:
        raise ConfigError(f"model.nv must be an integer >= 1, got {nv!r}")
    return int(nv)


def _mass(model: DynamicsModel, q: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    m = np.asarray(model.mass_matrix(q), dtype=float)
    if m.shape != (n, n) or not np.all(np.isfinite(m)):
        raise ModelError(
            f"model.mass_matrix(q) must be finite with shape ({n}, {n}), got {m.shape}"
        )
    return m


def _grav(model: DynamicsModel, q: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    g = np.asarray(model.gravity(q), dtype=float)
    if g.shape != (n,) or not np.all(np.isfinite(g)):
        raise ModelError(f"model.gravity(q) must be finite with shape ({n},), got {g.shape}")
    return g


def _report(
    fuzzy: FuzzyDynamics,
    model: DynamicsModel,
    rng: np.random.Generator,
    q_lo: NDArray[np.float64],
    q_hi: NDArray[np.float64],
    v_hi: NDArray[np.float64],
    n_train: int,
    n_test: int,
) -> FitReport:
    """Held-out errors of ``fuzzy`` against ``model``."""
    n = fuzzy.nv
    q_test = rng.uniform(q_lo, q_hi, size=(n_test, n))
    v_test = rng.uniform(-v_hi, v_hi, size=(n_test, n))
    em, ec, ecv, eg = (np.zeros(n_test) for _ in range(4))
    nc, ncv, ng = (np.zeros(n_test) for _ in range(3))
    not_pd = 0
    for i, (q, v) in enumerate(zip(q_test, v_test)):
        m_hat, c_hat, g_hat = fuzzy.evaluate(q, v)
        m = _mass(model, q, n)
        c = np.asarray(model.coriolis_matrix(q, v), dtype=float)
        if c.shape != (n, n) or not np.all(np.isfinite(c)):
            raise ModelError(f"model.coriolis_matrix(q, v) must be finite with shape ({n}, {n})")
        g = _grav(model, q, n)
        em[i] = np.linalg.norm(m_hat - m) / np.linalg.norm(m)
        ec[i], nc[i] = np.linalg.norm(c_hat - c), np.linalg.norm(c)
        ecv[i], ncv[i] = np.linalg.norm((c_hat - c) @ v), np.linalg.norm(c @ v)
        eg[i], ng[i] = np.linalg.norm(g_hat - g), np.linalg.norm(g)
        not_pd += int(np.linalg.eigvalsh(m_hat)[0] <= 0.0)

    def rel(err: NDArray[np.float64], norms: NDArray[np.float64]) -> tuple[float, float]:
        scale = float(np.sqrt(np.mean(norms * norms)))
        if scale == 0.0:
            return (0.0, 0.0) if not np.any(err) else (math.inf, math.inf)
        return float(np.median(err) / scale), float(np.max(err) / scale)

    c_med, c_max = rel(ec, nc)
    cv_med, cv_max = rel(ecv, ncv)
    g_med, g_max = rel(eg, ng)
    return FitReport(
        n_train=n_train,
        n_test=n_test,
        n_parameters=fuzzy.n_parameters,
        m_rel_err_median=float(np.median(em)),
        m_rel_err_max=float(np.max(em)),
        c_rel_err_median=c_med,
        c_rel_err_max=c_max,
        cv_rel_err_median=cv_med,
        cv_rel_err_max=cv_max,
        g_rel_err_median=g_med,
        g_rel_err_max=g_max,
        m_not_pd_fraction=not_pd / n_test,
    )
