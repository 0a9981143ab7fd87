"""Gymnasium environments (the ``gym`` extra): ``import dualarm.envs`` registers them.

    import gymnasium, dualarm.envs
    env = gymnasium.make("dualarm/Handling-v0", scenario="paper-fast-nominal",
                         controller="composite")

Registering ``dualarm/Handling-v0`` with gymnasium's registry on import is this package's one
side effect. See docs/environments.md.
"""

try:
    import gymnasium
except ImportError as exc:  # pragma: no cover - depends on the installed extras
    raise ImportError(
        "dualarm.envs needs gymnasium, the 'gym' extra: pip install 'dualarm[gym]'"
    ) from exc

from dualarm.envs.handling_env import ACTIONS, HandlingEnv
from dualarm.envs.observation import (
    OBSERVATION_LIMIT,
    OBSERVATION_SLICES,
    ObservationScales,
    observation_size,
    observation_slices,
)
from dualarm.envs.reward import RewardWeights

__all__ = [
    "ACTIONS",
    "HANDLING_ID",
    "OBSERVATION_LIMIT",
    "OBSERVATION_SLICES",
    "HandlingEnv",
    "ObservationScales",
    "RewardWeights",
    "observation_size",
    "observation_slices",
]

HANDLING_ID = "dualarm/Handling-v0"
"""The registered id of :class:`HandlingEnv`."""

if HANDLING_ID not in gymnasium.registry:
    gymnasium.register(id=HANDLING_ID, entry_point="dualarm.envs.handling_env:HandlingEnv")
