"""A Pinocchio forward-dynamics plant for controller tests (the MuJoCo plant: dualarm.sim)."""

import numpy as np


class PinPlant:
    """Semi-implicit Euler on q'' = ABA(q, v, tau + d(t, q, v)), n_sub steps per control step."""

    def __init__(self, dyn, q0, dt_control=1e-3, n_sub=4, disturbance=None):
        self.dyn = dyn
        self.q = np.array(q0, dtype=float)
        self.v = np.zeros_like(self.q)
        self.t = 0.0
        self.h = dt_control / n_sub
        self.n_sub = n_sub
        self.disturbance = disturbance
        self.a = np.zeros_like(self.q)

    def step(self, tau):
        for _ in range(self.n_sub):
            d = 0.0 if self.disturbance is None else self.disturbance(self.t, self.q, self.v)
            self.a = self.dyn.aba(self.q, self.v, tau + d)
            self.v = self.v + self.h * self.a
            self.q = self.q + self.h * self.v
            self.t += self.h


def run(controller, plant, reference, duration, record=None):
    """Run controller + plant; reference(t) -> (q_d, v_d, a_d). Returns arrays t, q, qd."""
    n = int(round(duration / (plant.h * plant.n_sub)))
    ts, qs, qds, taus = [], [], [], []
    for _ in range(n):
        t = plant.t
        q_d, v_d, a_d = reference(t)
        tau = controller.compute(t, plant.q, plant.v, q_d, v_d, a_d)
        if record is not None:
            record(t, plant, controller, q_d, v_d, tau)
        ts.append(t)
        qs.append(plant.q.copy())
        qds.append(q_d.copy())
        taus.append(tau)
        plant.step(tau)
    return np.array(ts), np.array(qs), np.array(qds), np.array(taus)
