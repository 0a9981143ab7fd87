"""The variant labels, defined here once.

Every experiment, the tuning protocol and the report read them: a label is a key of the
ablation's variants, of the stored tuning record and of the tables.
"""

__all__ = [
    "COMPUTED_TORQUE",
    "FIXED_VARIANT",
    "GRASP_REGULATED",
    "GRASP_UNREGULATED",
    "NO_COUPLING",
    "NO_GOVERNOR",
    "OURS",
    "PAPER_VARIANT",
    "PID",
    "SLOTINE_LI",
    "SMC_ALONE",
]

OURS = "composite, rigid-body model"
"""The method this project recommends in E1-E3, the ablation and E5: the composite on the
rigid-body model with the governor of the executed acceleration (the scorecard judges it)."""

PAPER_VARIANT = "composite, fuzzy model (paper)"
"""The paper's method as written: the fuzzy model, adapted online, left/right coupling on."""

FIXED_VARIANT = "composite, fuzzy model fixed"
"""The composite on the offline-fitted fuzzy model, not adapted online."""

NO_COUPLING = "composite, fuzzy model (paper), no coupling"
"""The paper's method without the left/right coupling (the ablation)."""

NO_GOVERNOR = "composite, rigid-body model, no governor"
"""Ours without the governor of the executed acceleration (the ablation)."""

SMC_ALONE = "sliding mode alone"
"""Plain sliding mode, no compensation."""

COMPUTED_TORQUE = "computed torque"
"""Computed torque on the rigid-body model."""

SLOTINE_LI = "Slotine-Li"
"""Slotine-Li adaptive control."""

PID = "PID"
"""Independent-joint PID with gravity feed-forward."""

GRASP_REGULATED = "composite, regulation"
"""Ours with the friction grasp and internal-force regulation (the grasp section's headline)."""

GRASP_UNREGULATED = "composite, no regulation"
"""Ours with the friction grasp and without the internal-force layer."""
