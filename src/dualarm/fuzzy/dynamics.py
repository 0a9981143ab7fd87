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

Fit
---
:meth:`FuzzyDynamics.fit` is ridge least squares of every element on states drawn in a joint
box (:mod:`dualarm.fuzzy.fit`); :attr:`FuzzyDynamics.fit_report` gives the held-out errors
(:mod:`dualarm.fuzzy.accuracy`). Fit over the task's operating box, not the joint limits: over
the SDA10's full ranges ``M_hat`` is 23 % off (median), over +-0.5 rad 0.5 %.

Evaluation
----------
One sparse product gives the elements and their derivatives (:mod:`dualarm.fuzzy.tables`);
the last state's evaluation is cached for ``mass_matrix``, ``coriolis_matrix``, ``gravity``
and :meth:`FuzzyDynamics.evaluate` on the same ``q``. A controller's torque is
:meth:`FuzzyDynamics.rnea`, which never forms ``C_hat``.

Online adaptation: :meth:`FuzzyDynamics.adapt` (:mod:`dualarm.fuzzy.adaptation`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from dualarm._validation import as_finite_vector
from dualarm.dynamics import DynamicsModel
from dualarm.errors import ConfigError
from dualarm.fuzzy.accuracy import FitReport, fit_report
from dualarm.fuzzy.adaptation import check_adaptation, gravity_gradient, model_gradient
from dualarm.fuzzy.fit import FitOptions, fit_structure
from dualarm.fuzzy.membership import GaussianGrid
from dualarm.fuzzy.tables import EvaluationTables, check_structure, term_inputs, term_sizes
from dualarm.fuzzy.term_blocks import TermBlocks

__all__ = ["DynamicsModel", "DynamicsTerms", "FitReport", "FuzzyDynamics"]


class DynamicsTerms(NamedTuple):
    """``M(q)`` (nv, nv), ``C(q, v)`` (nv, nv) and ``g(q)`` (nv,) at one state."""

    mass: NDArray[np.float64]
    coriolis: NDArray[np.float64]
    gravity: NDArray[np.float64]


class FuzzyDynamics:
    """Fuzzy ``M_hat(q)``, ``C_hat(q, v)`` and ``g_hat(q)``; see the module docstring.

    Usually built by :meth:`fit`. It has the interface of the nominal model
    (``nv``, ``mass_matrix``, ``coriolis_matrix``, ``gravity``, and ``rnea`` for the
    inverse dynamics), so a controller can use either. Its parameters change only through
    :meth:`adapt` and :meth:`reset`.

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
        elements, m_terms, g_terms = check_structure(
            grids, mass_elements, mass_terms, gravity_terms
        )
        n, r = len(grids), grids[0].size
        n_par = int(
            term_sizes(m_terms, r).sum() + elements.shape[0] + term_sizes(g_terms, r).sum() + n
        )
        if parameters is None:
            params = np.zeros(n_par)
        else:
            params = as_finite_vector(parameters, "parameters", size=n_par, error=ConfigError)
            params = params.copy()

        self._grids = grids
        self._n = n
        self._elements = elements
        self._m_terms = m_terms
        self._g_terms = g_terms
        self._params = params
        self._reference = params.copy()
        self._reference.setflags(write=False)
        self._fit_report = fit_report
        self._tables = EvaluationTables(grids, elements, m_terms, g_terms)
        self._blocks = TermBlocks(self._tables)
        self._cache: list[Any] | None = None  # [key of q, features, evaluation or None]
        self._refresh()

    def _refresh(self, mass: bool = True, gravity: bool = True) -> None:
        """Copy the parameters into the evaluation tables; drop the cached evaluation."""
        if mass and gravity:
            self._blocks.copy_parameters(self._params)
        else:
            self._tables.set_parameters(self._params, mass=mass, gravity=gravity)
        if self._cache is not None:
            self._cache[2] = None  # the features stay valid, the evaluation does not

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
        return self._tables.n_mass_parameters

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
        e = int(self._tables.sym[j, k])
        return term_inputs(self._m_terms[self._m_terms[:, 0] == e])

    def gravity_inputs(self, j: int) -> tuple[int, ...]:
        """The joints the fuzzy ``g_j`` depends on."""
        return term_inputs(self._g_terms[self._g_terms[:, 0] == j])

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

    def _features(self, qa: NDArray[np.float64]) -> list[Any]:
        """Cached ``[key, features, evaluation]`` of the state ``qa`` (evaluated lazily)."""
        key = qa.tobytes()
        cache = self._cache
        if cache is not None and cache[0] == key:
            return cache
        cache = [key, self._tables.features(qa, key), None]
        self._cache = cache
        return cache

    def _evaluated(self, q: Any) -> NDArray[np.float64]:
        """The evaluation vector at the checked ``q`` (layout: :class:`EvaluationTables`)."""
        cache = self._features(self._vector(q, "q"))
        if cache[2] is None:
            cache[2] = self._tables.evaluate(cache[1])
        out: NDArray[np.float64] = cache[2]
        return out

    def mass_matrix(self, q: Any) -> NDArray[np.float64]:
        """Fuzzy inertia matrix ``M_hat(q)`` [kg m^2], shape (nv, nv), symmetric.

        Args:
            q: joint positions [rad], shape (nv,).
        """
        out = self._evaluated(q)
        return out[self._tables.sym]

    def gravity(self, q: Any) -> NDArray[np.float64]:
        """Fuzzy generalised gravity ``g_hat(q)`` [N m], shape (nv,).

        Args:
            q: joint positions [rad], shape (nv,).
        """
        out = self._evaluated(q)
        return out[self._tables.gravity].copy()

    def mass_matrix_derivative(self, q: Any) -> NDArray[np.float64]:
        """``dM_hat/dq``: array (nv, nv, nv) with ``[j, k, p] = d M_hat_jk / d q_p``."""
        out = self._evaluated(q)
        return self._tables.mass_derivative(out)

    def coriolis_matrix(self, q: Any, v: Any) -> NDArray[np.float64]:
        """Christoffel Coriolis matrix of ``M_hat``: ``C_hat(q, v)`` [kg m^2/s], (nv, nv).

        ``C_hat = 1/2 (dM_hat/dt + T - T^T)`` with ``T[:, k] = (dM_hat/dq_k) v``, so that
        ``dM_hat/dt - 2 C_hat`` is skew-symmetric.

        Args:
            q: joint positions [rad], shape (nv,).
            v: joint velocities [rad/s], shape (nv,).
        """
        out = self._evaluated(q)
        return self._tables.coriolis(out, self._vector(v, "v"))

    def evaluate(self, q: Any, v: Any) -> DynamicsTerms:
        """``M_hat(q)``, ``C_hat(q, v)`` and ``g_hat(q)`` together.

        Args:
            q: joint positions [rad], shape (nv,).
            v: joint velocities [rad/s], shape (nv,).
        """
        out = self._evaluated(q)
        t = self._tables
        return DynamicsTerms(
            out[t.sym], t.coriolis(out, self._vector(v, "v")), out[t.gravity].copy()
        )

    def rnea(
        self, q: NDArray[np.float64], v: NDArray[np.float64], a: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Inverse dynamics ``M_hat(q) a + C_hat(q, v) v + g_hat(q)`` [N m], unchecked.

        The controllers' 1 kHz path (named after Pinocchio's, which it stands in for): the
        Coriolis vector comes from the element derivatives ``D[e, p] = dM_hat_e / dq_p``
        without forming ``C_hat``,

            C_hat v = (dM_hat/dt) v - 1/2 (v^T (dM_hat/dq_p) v)_p,   dM_hat/dt = sum_p D_p v_p.

        Args:
            q: joint positions [rad], a finite float array of shape (nv,) (not checked).
            v: joint velocities [rad/s], likewise.
            a: joint accelerations [rad/s^2], likewise.
        """
        cache = self._features(q)  # kept for :meth:`adapt` at the same q
        if cache[2] is None:
            cache[2] = self._tables.evaluate(cache[1])
        return self._tables.inverse_dynamics(cache[2], v, a)

    # -- adaptation -----------------------------------------------------------------------

    def adapt(  # noqa: PLR0913 - one gradient step: its state, reference terms and gains
        self,
        q: Any,
        s: Any,
        dt: float,
        *,
        gain_g: float | NDArray[np.float64],
        gain_m: float = 0.0,
        v: Any = None,
        v_ref: Any = None,
        a_ref: Any = None,
        radius_g: float = math.inf,
        radius_m: float = math.inf,
    ) -> None:
        """One step of the gradient adaptation law, in place (see :mod:`dualarm.fuzzy.adaptation`).

        ``p <- p - dt Gamma Y^T s`` with ``Gamma = diag(gain_m I_m, Gamma_g)``, ``Gamma_g``
        ``gain_g`` on every parameter of ``g_hat`` or, per joint, ``gain_g[j]`` on those of
        ``g_hat_j`` (their gradient involves ``s_j`` alone), then the
        ``M_hat`` and ``g_hat`` parameter groups are projected onto balls of radius
        ``radius_m`` and ``radius_g`` around the offline fit. Terms whose inputs are None are
        left out: with only ``q`` and ``s`` it adapts ``g_hat`` alone. Large ``gain_m`` or
        ``radius_m`` can make ``M_hat`` indefinite; keep the M ball small.

        Args:
            q: joint positions [rad], shape (nv,).
            s: sliding variable [rad/s], shape (nv,).
            dt: time step [s], > 0.
            gain_g: adaptation gain of the gravity parameters, >= 0 [N m / rad]: a number,
                or one per joint, shape (nv,).
            gain_m: adaptation gain of the inertia parameters, >= 0 (needs ``a_ref``, or
                ``v`` with ``v_ref``).
            v: joint velocities [rad/s], for the ``C_hat v_ref`` term.
            v_ref: reference velocity ``q_d' - Lambda e`` [rad/s].
            a_ref: reference acceleration ``q_d'' - Lambda e'`` [rad/s^2].
            radius_g: ball radius of the gravity parameters [N m], > 0.
            radius_m: ball radius of the inertia parameters [kg m^2], > 0.
        """
        sa = self._vector(s, "s")
        gain_g, sa_g = self._gravity_signal(gain_g, sa)
        check_adaptation(dt, gain_g, gain_m, radius_g, radius_m)
        use_c = v is not None and v_ref is not None
        if gain_m > 0.0 and a_ref is None and not use_c:
            raise ConfigError("gain_m > 0 needs a_ref, or v and v_ref, to form the M_hat regressor")
        o = self._features(self._vector(q, "q"))[1]
        n_m = self._tables.n_mass_parameters
        if gain_m > 0.0 and self._elements.shape[0]:
            ar = None if a_ref is None else self._vector(a_ref, "a_ref")
            vel = (self._vector(v, "v"), self._vector(v_ref, "v_ref")) if use_c else None
            lam_g = gain_g * sa_g if gain_g > 0.0 else None
            grad = model_gradient(self._blocks, o, sa, lam_g, ar, vel)  # g part: gains in
            self._params[:n_m] -= (dt * gain_m) * grad[:n_m]
            self._project(slice(None, n_m), radius_m)
            if gain_g > 0.0:
                self._params[n_m:] -= dt * grad[n_m:]
                self._project(slice(n_m, None), radius_g)
        elif gain_g > 0.0:
            self._params[n_m:] -= (dt * gain_g) * gravity_gradient(self._tables, o, sa_g)
            self._project(slice(n_m, None), radius_g)
        self._refresh(mass=gain_m > 0.0, gravity=gain_g > 0.0)

    def _gravity_signal(
        self, gain_g: Any, sa: NDArray[np.float64]
    ) -> tuple[float, NDArray[np.float64]]:
        """``(gain, s_g)``: a scalar gain_g and ``s``, or per-joint gains folded into ``s``.

        The parameters of ``g_hat_j`` see ``s_j`` alone, so ``gain_g[j] s_j`` with gain 1 is
        the per-joint law (gain 0 when every joint's is 0).
        """
        if np.ndim(gain_g) == 0:
            return gain_g, sa
        gains = self._vector(gain_g, "gain_g")
        if np.any(gains < 0.0):
            raise ConfigError(f"gain_g must be >= 0 on every joint, got {gains.tolist()}")
        return (1.0 if np.any(gains > 0.0) else 0.0), sa * gains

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
        **options: Any,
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
            **options: the keyword options of :class:`~dualarm.fuzzy.fit.FitOptions`
                (``n_memberships``, ``overlap``, ``grid_margin``, ``max_pairs``,
                ``max_singles``, ``n_test``, ``n_sensitivity``, ``ridge``).

        Raises:
            ConfigError: an invalid argument or an unknown option.
        """
        opts = FitOptions.from_kwargs(**options)
        rng = np.random.default_rng(seed)
        structure, (q_lo, q_hi, v_hi) = fit_structure(
            model, q_min, q_max, v_max, n_samples, rng, opts
        )
        fuzzy = cls(*structure)
        fuzzy._fit_report = fit_report(
            fuzzy, model, rng, q_lo, q_hi, v_hi, int(n_samples), int(opts.n_test)
        )
        return fuzzy
