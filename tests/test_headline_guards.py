"""Regression guards of the headline figures: the composite on the binding scenarios.

Every figure is over all joints at every physics substep (docs/metrics.md), seed 0, with the
shipped SDA10 gains. The errors may not grow past 1.5x the values measured when the governor
of the executed acceleration landed; the violation counts may not grow at all. Where a target
is missed (violations on paper-fast-vibration and paper-at-limit) the guard holds the measured
count, so a regression fails CI while the miss stays reported in docs/paper-mapping.md.
"""

import pytest

import dualarm as da

pytestmark = pytest.mark.slow

# scenario: (mean error [rad], max error [rad], executed violations), measured at landing
MEASURED = {
    "paper-fast-nominal": (8.96e-5, 4.39e-3, 0),
    "paper-fast-vibration": (1.20e-4, 4.85e-3, 8),
    "paper-at-limit": (1.53e-3, 1.34e-1, 53),
    "paper-nominal": (2.08e-5, 1.67e-3, 0),
}
GROWTH = 1.5


@pytest.fixture(scope="module")
def composite_runs():
    return {name: da.simulate(name, "composite", seed=0).metrics for name in MEASURED}


@pytest.mark.parametrize("name", sorted(MEASURED))
def test_the_composite_holds_its_headline_figures(composite_runs, name):
    mean, peak_error, violations = MEASURED[name]
    m = composite_runs[name]
    assert m["tracking_error_mean_rad"] <= GROWTH * mean
    assert m["tracking_error_max_rad"] <= GROWTH * peak_error
    assert m["accel_limit_violations"] <= violations
    # the count is over every joint: the groups add up to it
    groups = ("left", "right", "torso")
    assert sum(m[f"accel_limit_violations_{g}"] for g in groups) == m["accel_limit_violations"]


def test_the_binding_reference_comes_near_the_limit(composite_runs):
    """The experiment can fail: the reference peaks at 0.8 a_max, the executed at ~a_max."""
    assert composite_runs["paper-fast-nominal"]["accel_peak_ratio"] > 0.9
    assert composite_runs["paper-nominal"]["accel_peak_ratio"] < 0.9  # the slow task does not


def test_the_governor_matters_where_it_binds(composite_runs):
    """The ablation row "composite, no governor" differs from the composite."""
    off = da.simulate("paper-fast-nominal", "composite", controller_params={"governor": "off"})
    assert off.metrics["accel_limit_violations"] > 100
    assert off.metrics["accel_peak_ratio"] > 1.2
    assert composite_runs["paper-fast-nominal"]["accel_limit_violations"] == 0


def test_pid_breaks_the_limit_on_the_binding_reference():
    """The comparison can go either way: PID, tuned as docs/tuning.md says, exceeds a_max."""
    m = da.simulate("paper-fast-nominal", "pid", seed=0).metrics
    assert m["accel_limit_violations"] > 100
    assert m["accel_peak_ratio"] > 2.0


def test_the_friction_grasp_targets_hold():
    """The grasp targets: the regulated composite, friction grasp, paper-fast-vibration."""
    scenario = da.load_scenario("paper-fast-vibration")
    friction = scenario.with_overrides({"task.grasp.mode": "friction"})
    m = da.simulate(friction, "composite", seed=0).metrics
    weld = da.simulate(scenario, "composite", seed=0).metrics
    assert m["box_dropped"] == 0.0
    assert m["slip_max_mm"] <= 1.0
    setpoint = m["squeeze_setpoint_n"]
    assert m["internal_force_error_rms_n"] <= 0.10 * setpoint
    assert m["internal_force_max_n"] <= 1.5 * setpoint
    assert m["accel_limit_violations"] == 0
    # the experiment comes near the limit: the executed acceleration peaks near a_max
    assert m["accel_peak_ratio"] > 0.9
    for key in ("tracking_error_mean_rad", "tracking_error_rms_rad", "tracking_error_max_rad"):
        assert m[key] <= 2.0 * weld[key], key


def test_the_lift_samples_are_set_by_the_encoder_noise():
    """docs/investigations/2026-12-16-what-it-would-take.md: exact encoders, a 300 rad/s observer.

    The same gains meet the binding targets (no violation, mismatch <= 0.05) once the
    encoders are exact, and break the limit at the shipped noise with that observer: the
    remaining misses are the sensing's, not the governor's.
    """
    fast = {"observer_bandwidth": {"carrier": 10.0, "torso": 10.0, "left": 300.0, "right": 300.0}}
    exact = da.load_scenario("paper-fast-vibration", overrides={"sensing.encoder_noise_rad": 0.0})
    m = da.simulate(exact, "composite", seed=0, controller_params=fast).metrics
    assert m["accel_limit_violations"] == 0
    assert m["lr_accel_mismatch_rms"] <= 0.05
    assert m["tracking_error_max_rad"] <= 0.01
    noisy = da.simulate("paper-fast-vibration", "composite", seed=0, controller_params=fast)
    assert noisy.metrics["accel_limit_violations"] > 20
