"""FuzzyDynamics fitted to the SDA10's nominal model, checked at held-out states."""

import numpy as np
import pytest

import dualarm as da
from dualarm.control.registry import fit_fuzzy_model


@pytest.mark.slow
def test_fuzzy_dynamics_fit_on_the_sda10(sda10):
    dyn = da.Dynamics(sda10)
    fuzzy = fit_fuzzy_model(sda10, dyn)  # the ready pose +- 0.6 rad
    rng = np.random.default_rng(11)
    centre = sda10.pose("ready")
    err_m, err_g, err_c = [], [], []
    for _ in range(40):
        q = np.clip(
            centre + rng.uniform(-0.5, 0.5, sda10.nv), sda10.limits.q_min, sda10.limits.q_max
        )
        v = rng.uniform(-0.5, 0.5, sda10.nv) * sda10.limits.v_max
        m, m_hat = dyn.mass_matrix(q), fuzzy.mass_matrix(q)
        err_m.append(np.linalg.norm(m_hat - m) / np.linalg.norm(m))
        g = dyn.gravity(q)
        err_g.append(np.linalg.norm(fuzzy.gravity(q) - g) / np.linalg.norm(g))
        cv = dyn.coriolis_matrix(q, v) @ v
        err_c.append(np.linalg.norm(fuzzy.coriolis_matrix(q, v) @ v - cv) / np.linalg.norm(cv))
        assert np.allclose(m_hat, m_hat.T)
        assert np.linalg.eigvalsh(m_hat).min() > 0
    # bounds stated in docs/paper-mapping.md (measured: M 0.5 %, g 3.4 %, C v 8 % medians)
    assert np.median(err_m) < 0.02 and max(err_m) < 0.06
    assert np.median(err_g) < 0.08
    assert np.median(err_c) < 0.15
    report = fuzzy.fit_report
    assert report is not None and report.m_not_pd_fraction == 0.0
