"""Accuracy of a fitted :class:`~dualarm.fuzzy.FuzzyDynamics` on held-out states.

Also the checked access to the nominal model that the fit and the report share.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from dualarm.dynamics import DynamicsModel
from dualarm.errors import ConfigError, ModelError

__all__ = [
    "FitReport",
    "FittedModel",
    "check_model",
    "fit_report",
    "model_gravity",
    "model_mass",
]


class FittedModel(Protocol):
    """What the report reads of a fitted model (:class:`~dualarm.fuzzy.FuzzyDynamics`)."""

    @property
    def nv(self) -> int:
        """Number of joints."""

    @property
    def n_parameters(self) -> int:
        """Number of adjustable parameters."""

    def evaluate(
        self, q: NDArray[np.float64], v: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(M_hat, C_hat, g_hat)`` at one state."""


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


def check_model(model: Any) -> int:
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


def model_mass(model: DynamicsModel, q: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """``model.mass_matrix(q)``, or ModelError unless finite with shape (n, n)."""
    m = np.asarray(model.mass_matrix(q), dtype=float)
    if m.shape != (n, n) or not np.all(np.isfinite(m)):
        raise ModelError(
            f"model.mass_matrix(q) must be finite with shape ({n}, {n}), got {m.shape}"
        )
    return m


def model_gravity(model: DynamicsModel, q: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """``model.gravity(q)``, or ModelError unless finite with shape (n,)."""
    g = np.asarray(model.gravity(q), dtype=float)
    if g.shape != (n,) or not np.all(np.isfinite(g)):
        raise ModelError(f"model.gravity(q) must be finite with shape ({n},), got {g.shape}")
    return g


def fit_report(
    fuzzy: FittedModel,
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
        m = model_mass(model, q, n)
        c = np.asarray(model.coriolis_matrix(q, v), dtype=float)
        if c.shape != (n, n) or not np.all(np.isfinite(c)):
            raise ModelError(f"model.coriolis_matrix(q, v) must be finite with shape ({n}, {n})")
        g = model_gravity(model, q, n)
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
