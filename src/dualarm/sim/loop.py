"""The fixed-rate control loop: sense, control, hold the torque for n physics steps, record.

One loop for every task. The :class:`Episode` owns the timing (as dm_control's environment
does): a control period that is not a whole number of physics steps is an error, and the
controller and the task never step the physics. Each control step::

    q_meas, v_meas = sensor(q)                      what the controller sees
    tau = controller.compute(t, q_meas, v_meas, q_ref[k], v_ref[k], a_ref[k])
    plant.step(tau, n_substeps)                     MuJoCo, held torque
    channels = task.after_step(plant, t + dt)       the task's own recorded channels
    stop = safety(a, saturated) or task.should_stop(plant, t + dt)
    hook.on_step(episode, step) for every hook      recording, video, probes, ...

Step k starts at ``t = k dt`` and is recorded at its end, ``t + dt``: the true state then,
the reference at that same time, and the executed acceleration of its physics substeps (each
joint's substep of largest magnitude, :attr:`Plant.a`), so the record covers ``(0, duration]``.
Before t = 0 the controller may hold the reference's start for ``settle_s`` (simulated, not
recorded, no safety checks); the plant's clock runs on the same time, from ``-settle_s``.
:func:`run` drives an episode to its end with the hooks and returns the
:class:`~dualarm.sim.result.SimResult`; :meth:`Episode.step` is the same loop one step at a
time (for environments).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from dualarm.errors import HookError, OutputError
from dualarm.sim.episode import Episode, LoopTask
from dualarm.sim.hooks import Hook, ProgressHook
from dualarm.sim.recorder import Recorder
from dualarm.sim.result import SimResult
from dualarm.sim.step import Step
from dualarm.sim.stop import Stop

__all__ = ["Episode", "Hook", "LoopTask", "ProgressHook", "Step", "Stop", "run"]


def _hook_error(hook: Hook, method: str, episode: Episode, exc: Exception) -> HookError:
    at = f"step {episode.k - 1}" if method == "on_step" else method
    return HookError(
        f"hook {type(hook).__name__}.{method} raised {type(exc).__name__} at {at} "
        f"(t = {episode.last_t_s:.4f} s): {exc}"
    )


def _call(hook: Hook, method: str, episode: Episode) -> None:
    try:
        getattr(hook, method)(episode)
    except OutputError:
        raise  # a file a hook writes (a bag, a video) failed: the error names it already
    except Exception as exc:
        raise _hook_error(hook, method, episode, exc) from exc


def run(
    episode: Episode,
    hooks: Iterable[Hook] = (),
    seed: int = 0,
    scenario: Mapping[str, Any] | None = None,
) -> SimResult:
    """Reset the episode with ``seed``, step it to its end, and return its record.

    The record only: **the result's ``metrics`` is empty** (``{}``). ``sim/`` computes no
    metric (the layer rules, docs/architecture.md); :func:`dualarm.simulate` runs the loop and
    adds them, or add them to this result yourself with the joint metrics and the task's own::

        res = run(setup.episode)
        res = res.with_metrics({**dualarm.metrics.compute_all(res), **setup.task.metrics(res)})

    Args:
        episode: the episode.
        hooks: watchers, called in order after the built-in recorder on every step.
        seed: the run's seed (plant mass factors, sensor noise, task randomness).
        scenario: the resolved scenario (JSON data), stored in the result.

    Returns:
        The :class:`SimResult` of the run, its ``metrics`` ``{}`` (see above).

    Raises:
        HookError: a hook raised (the run stops there; the original error is its cause).
        OutputError: a hook's output (a bag, a video) could not be written; passed on as it
            is, since it names the file and the reason.
        SimulationDiverged: the physics blew up.
    """
    episode.reset(seed)
    recorder = Recorder(episode)
    watchers: Sequence[Hook] = (recorder, *hooks)
    for hook in watchers:
        _call(hook, "on_reset", episode)
    while not episode.done:
        step = episode.step()
        for hook in watchers:
            try:
                hook.on_step(episode, step)
            except OutputError:
                raise
            except Exception as exc:
                raise _hook_error(hook, "on_step", episode, exc) from exc
    for hook in watchers:
        _call(hook, "on_end", episode)
    return recorder.result(episode, scenario)
