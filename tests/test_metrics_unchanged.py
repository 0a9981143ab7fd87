"""The core redesign (one plant, one loop, task channels) changed no metric.

``tests/data/metrics_seed0_before_redesign.json`` holds every metric of paper-nominal and
paper-vibration at seed 0 for every controller (and the composite without its governor), as
the loop computed them before the plant became the robot alone and the box moved into the
handling task. The same runs today must agree to 1e-6 relative.
"""

import json
import math
from pathlib import Path

import pytest

import dualarm as da

GOLDEN = json.loads(
    (Path(__file__).parent / "data" / "metrics_seed0_before_redesign.json").read_text()
)
RTOL = 1e-6


def _params(key: str) -> tuple[str, str, dict]:
    scenario, controller, *variant = key.split("/")
    return scenario, controller, ({"governor": "off"} if variant == ["no-governor"] else {})


@pytest.mark.slow
@pytest.mark.parametrize("key", sorted(GOLDEN))
def test_metrics_match_the_record_from_before_the_redesign(key):
    scenario, controller, params = _params(key)
    res = da.simulate(scenario, controller=controller, seed=0, controller_params=params)
    before = GOLDEN[key]
    assert set(before) <= set(res.metrics)
    for name, old in before.items():
        new = res.metrics[name]
        assert math.isclose(new, old, rel_tol=RTOL, abs_tol=1e-300), (name, old, new)
