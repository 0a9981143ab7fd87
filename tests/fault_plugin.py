"""A sweep plugin whose controllers kill the process that runs them (tests/test_faults.py).

A sweep lists this module in ``plugins``; every worker imports it before its trial, which
registers the controllers below. Each is PID until its first ``compute`` call, then:

- ``crash_exit``: ``os._exit(1)``, as a C library calling ``exit`` would;
- ``crash_segv``: reads address 0 through ``ctypes``: a real segmentation fault (SIGSEGV);
- ``crash_once``: ``os._exit(1)`` the first time (it leaves its ``marker`` file), PID after.
"""

import ctypes
import os
from dataclasses import dataclass
from pathlib import Path

from dualarm.control import PID, PIDParams, register_controller


@register_controller
class CrashExit(PID):
    name = "crash_exit"

    def _compute(self, q, v, q_d, v_d, a_d):
        os._exit(1)


@register_controller
class CrashSegfault(PID):
    name = "crash_segv"

    def _compute(self, q, v, q_d, v_d, a_d):
        ctypes.string_at(0)  # dereferences NULL
        raise AssertionError("unreachable: reading address 0 must crash")


@dataclass(frozen=True)
class CrashOnceParams(PIDParams):
    marker: str = ""  # a file path: absent, the first call creates it and exits


@register_controller
class CrashOnce(PID):
    name = "crash_once"
    Params = CrashOnceParams

    def _compute(self, q, v, q_d, v_d, a_d):
        marker = Path(self.params.marker)
        if not marker.exists():
            marker.write_text(str(os.getpid()))
            os._exit(1)
        return super()._compute(q, v, q_d, v_d, a_d)
