"""Controllers in the MuJoCo plant: free tracking of any reference, an optional payload, a torque.

The controller tests run on the real plant and the one loop (the free-tracking task with a
reference given as a function of time, an ideal sensor so the law sees the true state), with
two additions a test can ask for: a rigid payload at each tool frame the controller's model
may not know, and a joint torque disturbance ``d(t, q, v)`` applied at every physics step.
"""

import numpy as np

from dualarm.planning.base import TrajectoryBase, TrajectorySample
from dualarm.sim import Episode, Hook, IdealSensor, MismatchSection, Plant, Timing, run
from dualarm.tasks import FreeTrackingTask

NO_MISMATCH = MismatchSection(mass_scale_range=(1.0, 1.0))


class FunctionReference(TrajectoryBase):
    """A reference ``t -> (q, v, a)`` over [0, duration_s]."""

    def __init__(self, fn, duration_s):
        self.fn, self._duration, self.names = fn, float(duration_s), ()

    @property
    def duration(self):
        return self._duration

    def sample(self, t):
        t = np.asarray(t, dtype=float)
        rows = [self.fn(float(x)) for x in np.atleast_1d(t)]
        q, v, a = (np.array([r[i] for r in rows]) for i in range(3))
        if t.ndim == 0:
            q, v, a = q[0], v[0], a[0]
        return TrajectorySample(q, v, a)


class TrackWithPayload(FreeTrackingTask):
    """Free tracking from ``q0`` (not necessarily the reference's start), with a payload."""

    def __init__(self, robot, reference, q0, payload_kg=0.0):
        super().__init__(robot, reference)
        self._q0 = np.asarray(q0, dtype=float)
        self.payload_kg = float(payload_kg)

    @property
    def q0(self):
        return self._q0

    def build(self, spec):
        if self.payload_kg <= 0.0:
            return
        for side in ("left", "right"):
            body = spec.body(self.robot.tool_frames[side]).add_body(name=f"payload_{side}")
            body.explicitinertial = True
            body.mass = self.payload_kg
            body.inertia = [1e-6, 1e-6, 1e-6]  # a point mass at the tool frame


class _Watch(Hook):
    def __init__(self, record):
        self.record = record

    def on_step(self, episode, step):
        self.record(step, episode)


def closed_loop(  # noqa: PLR0913 - a test helper's options
    controller,
    robot,
    reference,
    duration_s,
    q0=None,
    *,
    n_sub=2,
    payload_kg=0.0,
    disturbance=None,
    record=None,
):
    """Run ``controller`` on the MuJoCo plant tracking ``reference(t) -> (q, v, a)``.

    Returns ``(t, q, q_ref, tau)``: q is the true state the controller saw at each t (at the
    same time as the reference), tau what it commanded. ``record(step, episode)`` is called
    after every control step (``step.q_meas``/``step.v_meas`` are the true state it saw).
    """
    ref = FunctionReference(reference, duration_s)
    q0 = ref.sample(0.0).q if q0 is None else q0
    task = TrackWithPayload(robot, ref, q0, payload_kg)
    control_dt_s = controller.control_dt_s
    timing = Timing(control_dt_s / n_sub, control_dt_s, 0.0, n_sub)
    plant = Plant(robot, timing.physics_dt_s, NO_MISMATCH, world=task)
    plant.joint_disturbance = disturbance
    episode = Episode(plant, controller, task, IdealSensor(robot.nv), timing)
    res = run(episode, [] if record is None else [_Watch(record)])
    return res.t, res.q_meas, res.q_ref, res.tau
