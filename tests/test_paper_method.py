"""The paper's method as written: the fuzzy model adapted online, its parameters, its variants."""

import math

import numpy as np
import pytest

import dualarm as da
from dualarm.control import make_controller
from dualarm.control.registry import fit_fuzzy_model
from dualarm.errors import ConfigError
from dualarm.experiments.ablation import (
    ABLATION,
    COMPOSITE_VARIANTS,
    FIXED_VARIANT,
    PAPER_VARIANT,
    RIGID_VARIANT,
    ablation_trials,
)
from dualarm.fuzzy import FuzzyDynamics
from dualarm.metrics import compute_all
from dualarm.run import prepare_run
from dualarm.scenario import load_scenario
from dualarm.sim.loop import run
from dualarm.trials.engine import Trial, trial_id
from dualarm.trials.store import TrialRecord

DT = 1e-3
SCENARIO = "paper-fast-nominal"
# the plant's links as described (no mass factors): the 12 kg box is what the model misses
EXACT_LINKS = {"mismatch.mass_scale_range": [1.0, 1.0]}


@pytest.fixture(scope="module")
def sda10_fuzzy(sda10):
    return fit_fuzzy_model(sda10, da.Dynamics(sda10))


def _fresh(model):
    return model.with_parameters(model.parameters)


# ------------------------------------------------------------- prediction error on the run
@pytest.fixture(scope="module")
def adapted_run():
    scenario = load_scenario(SCENARIO).with_overrides(EXACT_LINKS)
    variant = ABLATION[PAPER_VARIANT]
    setup = prepare_run(scenario, variant.controller, 0, variant.params, model=variant.model)
    result = run(setup.episode, seed=0, scenario=setup.scenario.to_dict())
    return setup, result.with_metrics(compute_all(result))


def _torque_error_rms(model, q, v, a, tau_true) -> float:
    """RMS over samples and joints of the model's inverse dynamics minus the truth [N m]."""
    pred = np.array([model.rnea(q[k], v[k], a[k]) for k in range(len(a))])
    return float(np.sqrt(np.mean((pred - tau_true) ** 2)))


def test_online_adaptation_reduces_the_fuzzy_models_torque_error_on_the_run(adapted_run):
    """The fuzzy model adapted online predicts the plant's torques better than its offline fit.

    The paper's variant runs paper-fast-nominal (seed 0, the links as described, the 12 kg
    box unknown to the model). On the states of the run (midpoints of every control period,
    the period's mean acceleration) the truth is the inverse dynamics of the robot holding the
    box (Pinocchio, the box split between the tools at its centre of mass). Torque error, RMS
    over 9 739 samples and 15 joints: the offline fit 23.3 N m, the model adapted during the
    run 9.9 N m (x0.42; measured 2026-12, ``model_gain_g`` 1000, ``model_gain_m`` 0.05). A
    model that does not adapt keeps the first number, so the bound x0.6 fails it.
    """
    setup, res = adapted_run
    assert res.info["completed"]
    adapted = setup.controller.model
    assert isinstance(adapted, FuzzyDynamics)
    offline = _fresh(adapted)
    offline.reset()
    assert not np.array_equal(adapted.parameters, offline.parameters)
    dt = setup.controller.control_dt_s
    q = 0.5 * (res.q[1:] + res.q[:-1])
    v = 0.5 * (res.v[1:] + res.v[:-1])
    a = np.diff(res.v, axis=0) / dt
    truth_model = setup.task.controller_model(payload_known=True)
    truth = np.array([truth_model.rnea(q[k], v[k], a[k]) for k in range(len(a))])
    before = _torque_error_rms(offline, q, v, a, truth)
    after = _torque_error_rms(adapted, q, v, a, truth)
    assert before > 15.0  # the box is a large part of the torque the fit misses
    assert after < 0.6 * before, (before, after)


def test_the_adapted_run_stays_within_the_balls_and_tracks(adapted_run):
    setup, res = adapted_run
    model, params = setup.controller.model, setup.controller.params
    offline = _fresh(model)
    offline.reset()
    dev = model.parameters - offline.parameters
    nm = model.n_mass_parameters
    assert np.linalg.norm(dev[:nm]) <= params.model_radius_m * (1 + 1e-9)
    assert np.linalg.norm(dev[nm:]) <= params.model_radius_g * (1 + 1e-9)
    assert 0.0 < np.linalg.norm(dev[:nm]) and 0.0 < np.linalg.norm(dev[nm:])  # both adapt
    # measured 0.0452 rad with the box lifted off the table (0.0035 when it was welded to the
    # grippers from the start): the load transfer at the lift is the hard part for this law.
    # At most 1.5x the measured value, as the headline guards allow
    assert res.metrics["tracking_error_max_rad"] < 1.5 * 0.0452


# ----------------------------------------------------------------- the law in the composite
def test_each_step_takes_one_step_of_the_adaptive_law(sda10, sda10_fuzzy):
    """The composite's step changes the model as FuzzyDynamics.adapt does on its own inputs.

    Governor off and no learning limit, so the learning signal is the sliding variable itself:
    ``adapt(q, s, dt, v=v, v_ref=v, a_ref=a_nom - theta_hat)`` with the per-joint gravity
    gains ``model_gain_g M_hat_jj(q_c)``.
    """
    model = _fresh(sda10_fuzzy)
    ctrl = make_controller(
        "composite",
        sda10,
        DT,
        model=model,
        governor="off",
        learn_limit=math.inf,
        model_adaptation=True,
        model_gain_g=500.0,
        model_gain_m=0.2,
    )
    law = ctrl.model_adaptation
    assert law is not None and law.model is model
    shadow = _fresh(sda10_fuzzy)
    rng = np.random.default_rng(5)
    ready = sda10.pose("ready")
    for k in range(4):
        q_d = ready + rng.normal(0, 0.05, sda10.nv)
        v_d, a_d = rng.normal(0, 0.2, sda10.nv), rng.normal(0, 0.5, sda10.nv)
        q, v = q_d + rng.normal(0, 2e-3, sda10.nv), v_d + rng.normal(0, 2e-2, sda10.nv)
        a_nom = ctrl.nominal_acceleration(q, v, q_d, v_d, a_d)
        ctrl.compute(DT * k, q, v, q_d, v_d, a_d)
        assert not ctrl.saturated.any()
        shadow.adapt(
            q,
            ctrl.info.s,
            DT,
            gain_g=law.gains_g,
            gain_m=0.2,
            v=v,
            v_ref=v,
            a_ref=a_nom - ctrl.theta_hat,
            radius_g=law.radius_g,
            radius_m=law.radius_m,
        )
        np.testing.assert_allclose(model.parameters, shadow.parameters, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        law.gains_g, 500.0 * np.diag(sda10_fuzzy.mass_matrix(_grid_centre(model))), rtol=1e-12
    )  # the offline fit's inertia: Gamma is constant
    # reset: the offline fit back
    ctrl.reset()
    offline = _fresh(sda10_fuzzy)
    offline.reset()
    np.testing.assert_array_equal(model.parameters, offline.parameters)


def _grid_centre(model):
    return np.array([0.5 * (g.centres[0] + g.centres[-1]) for g in model.grids])


def test_without_model_adaptation_the_fuzzy_model_stays_fixed(sda10, sda10_fuzzy):
    model = _fresh(sda10_fuzzy)
    before = model.parameters
    ctrl = make_controller("composite", sda10, DT, model=model)
    assert ctrl.model_adaptation is None
    ready = sda10.pose("ready")
    for k in range(5):
        ctrl.compute(
            DT * k, ready + 0.01, np.zeros(sda10.nv), ready, np.zeros(sda10.nv), np.zeros(sda10.nv)
        )
    np.testing.assert_array_equal(model.parameters, before)


# -------------------------------------------------------------------- parameter validation
@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"model_adaptation": "yes"}, r"model_adaptation must be true or false, got 'yes'"),
        ({"model_adaptation": 1}, r"model_adaptation must be true or false, got 1"),
        ({"model_gain_g": -1.0}, r"model_gain_g must be finite and >= 0 \[1/s\^2\], got -1.0"),
        ({"model_gain_g": math.nan}, r"model_gain_g must be finite and >= 0 .*got nan"),
        ({"model_gain_g": math.inf}, r"model_gain_g must be finite and >= 0 .*got inf"),
        ({"model_gain_m": -0.1}, r"model_gain_m must be finite and >= 0 \[kg m\^2 s\^2/rad\^2\]"),
        ({"model_gain_m": True}, r"model_gain_m must be finite and >= 0 .*got True"),
        (
            {"model_radius_g": 0.0},
            r"model_radius_g must be > 0 \[N m\] \(inf: no projection\), "
            r"got 0.0",
        ),
        ({"model_radius_m": -1.0}, r"model_radius_m must be > 0 \[kg m\^2\].*got -1.0"),
        ({"model_radius_m": math.nan}, r"model_radius_m must be > 0 .*got nan"),
        (
            {"model_adaptation": True, "model_gain_g": 0.0, "model_gain_m": 0.0},
            r"needs model_gain_g > 0 or model_gain_m > 0; got model_gain_g = 0.0, "
            r"model_gain_m = 0.0",
        ),
        ({"model_adaptation": True, "compensation": False}, r"needs compensation = true"),
    ],
)
def test_bad_model_adaptation_parameters_raise_config_error(sda10, params, message):
    with pytest.raises(ConfigError, match=message):
        make_controller("composite", sda10, DT, **params)


def test_model_adaptation_needs_a_fuzzy_model(sda10):
    with pytest.raises(ConfigError, match=r"adapts a fuzzy model \(model='fuzzy'\).*Dynamics"):
        make_controller("composite", sda10, DT, model="nominal", model_adaptation=True)


def test_model_adaptation_parameters_have_valid_defaults_and_an_infinite_radius(sda10):
    params = make_controller("composite", sda10, DT).params
    assert params.model_adaptation is False
    assert params.model_gain_g > 0 and params.model_gain_m >= 0
    make_controller("composite", sda10, DT, model_radius_g=math.inf, model_radius_m=math.inf)


# ------------------------------------------------------------------- variants and trials
def test_the_three_composite_variants():
    rigid, paper, fixed = (ABLATION[label] for label in COMPOSITE_VARIANTS)
    assert COMPOSITE_VARIANTS == (RIGID_VARIANT, PAPER_VARIANT, FIXED_VARIANT)
    assert (paper.controller, paper.model) == ("composite", "fuzzy")
    assert paper.params["model_adaptation"] is True
    assert (rigid.controller, rigid.model) == ("composite", "nominal")
    assert not rigid.params.get("model_adaptation", False)
    assert (fixed.controller, fixed.model) == ("composite", "fuzzy")
    assert not fixed.params.get("model_adaptation", False)


def test_the_left_right_coupling_is_on_in_the_papers_variant_only():
    assert ABLATION[PAPER_VARIANT].params["sync_gain"] == 10.0
    for name in ("paper-nominal", "paper-vibration", "paper-fast-nominal"):
        params = load_scenario(name).controller_params("composite")
        assert params.get("sync_gain", 0.0) == 0.0, name  # ours: off (docs/tuning.md)


def test_trials_carry_their_model_in_the_id():
    trials = dict(ablation_trials(0))
    scenario = "paper-fast-nominal"
    rigid, paper, fixed = (trials[(label, scenario)] for label in COMPOSITE_VARIANTS)
    assert (paper.model, rigid.model, fixed.model) == ("fuzzy", "nominal", "fuzzy")
    assert len({paper.trial_id, rigid.trial_id, fixed.trial_id}) == 3
    assert len({t.trial_id for t in trials.values()}) == len(trials)
    # a nominal trial keeps the id it had before trials carried a model
    scn = load_scenario(scenario)
    assert trial_id("composite", 0, scn) == trial_id("composite", 0, scn, model="nominal")
    assert trial_id("composite", 0, scn) != trial_id("composite", 0, scn, model="fuzzy")
    with pytest.raises(ConfigError, match="unknown model 'exact'; valid: nominal, fuzzy"):
        Trial.for_scenario("composite", 0, scn, {}, scenario, model="exact")


def test_old_trial_records_read_as_nominal():
    text = TrialRecord("composite-s0-0123456789ab", "composite", 0, {}, "ok", 1.0).to_json()
    record = TrialRecord.from_json(text.replace('  "model": "nominal",\n', ""))
    assert record.model == "nominal"
