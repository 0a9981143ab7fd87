"""The machine and library versions a benchmark ran on, and its load."""

from __future__ import annotations

import math
import os
import platform
import sys
from typing import Any

import numpy as np

from dualarm import __version__

__all__ = ["load_average", "machine_info"]


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _version(module: str) -> str | None:
    try:
        mod = __import__(module)
    except ImportError:
        return None
    return str(getattr(mod, "__version__", "unknown"))


def machine_info() -> dict[str, Any]:
    """The machine and library versions a benchmark ran on, and its load when it started."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        usable = os.cpu_count() or 1

    return {
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "cpus_usable": usable,
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "mujoco": _version("mujoco"),
        "pinocchio": _version("pinocchio"),
        "ruckig": _version("ruckig"),
        "dualarm": __version__,
        "load_average_1_5_15min": [float(x) for x in load],
    }


def load_average() -> list[float] | None:
    """The 1, 5 and 15 min load averages now (None where the platform has none)."""
    return [float(x) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None
