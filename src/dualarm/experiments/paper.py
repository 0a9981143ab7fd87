"""The paper's experiments (section 4): what the paper reports, and one experiment's output.

The experiments themselves, each a function from simulation results to an
:class:`ExperimentOutput` (pandas tables and matplotlib figures; nothing prints):

- :mod:`dualarm.experiments.tracking`: E1 (Fig. 4), E2 (Fig. 5), E3 (Fig. 6, Table 2);
- :mod:`dualarm.experiments.handling`: E4 (Table 3), the randomised handling trials;
- :mod:`dualarm.experiments.ablation`: every controller variant on both scenarios;
- :mod:`dualarm.experiments.reproduce`: runs every simulation on the trial engine and builds
  all of them (``dualarm reproduce``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import pandas as pd
from matplotlib.figure import Figure

__all__ = ["PAPER", "SCENARIOS", "ExperimentOutput"]

#: The paper's reported figures.
PAPER: dict[str, Any] = {
    "e2_mean_rad": 0.062,
    "e2_max_rad": 0.08,
    "e3_mean_rad": 0.078,
    "e3_max_rad": 0.13,
    "table2": {  # t [s]: (left upper, left lower, right upper, right lower) [rad]
        2: (0.11, 0.11, 0.12, 0.11),
        4: (0.09, 0.11, 0.10, 0.12),
        6: (0.13, 0.08, 0.09, 0.09),
        8: (0.08, 0.10, 0.10, 0.10),
        10: (0.10, 0.07, 0.08, 0.08),
        12: (0.09, 0.08, 0.06, 0.07),
        14: (0.06, 0.07, 0.07, 0.05),
        16: (0.04, 0.05, 0.05, 0.06),
        18: (0.02, 0.04, 0.02, 0.03),
    },
    "table3": {  # [%]: precision ("accuracy rate"), recall, F1
        "composite": (96.4, 95.8, 96.1),
        "pid": (84.0, 85.2, 84.6),
    },
}


SCENARIOS = ("paper-nominal", "paper-vibration")
"""The shipped scenarios of E1-E3 and the ablation."""


@dataclass
class ExperimentOutput:
    """What one experiment produced.

    Attributes:
        name: e.g. "E3".
        tables: name -> DataFrame (the paper's figures beside ours).
        figures: file stem -> matplotlib Figure.
        summary: headline numbers for metrics.json.
        notes: observations to show with the tables (honest caveats).
    """

    name: str
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    figures: dict[str, Figure] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
