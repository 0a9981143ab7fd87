"""A new experiment is one file plus one registry line: an E6 only this test defines.

It runs two ~1 s handling trials (``short_trial``) through the reproduction's engine and
store, and gives a table, a target and rows; the reproduction runs it with no edit to
:mod:`dualarm.reproduce`, the scorecard judges its target, the report writes its table, and a
trial it shares with another experiment runs once.
"""

import json

import pandas as pd
import pytest

from dualarm.experiments.base import Experiment
from dualarm.experiments.paper import ExperimentOutput, Target
from dualarm.experiments.registry import EXPERIMENTS
from dualarm.report.outputs import write_reproduction
from dualarm.reproduce import STAGES, run_paper_experiments
from dualarm.scenario import load_scenario
from dualarm.trials.engine import Trial, TrialOptions, run_trials
from short_trial import SHORT

SCENARIO = "paper-vibration"


class E6(Experiment):
    """PID on the short lift, two seeds: its mean tracking error."""

    name = "E6"
    stage = "E6 trials"
    targets = (Target("E6", "mean error [rad]", ("E6", "pid", "error"), "<=", 1.0),)
    seeds = (0, 1)

    def run(self, ctx):
        scn = load_scenario(SCENARIO)
        trials = [
            Trial.for_scenario("pid", s, scn.with_overrides(SHORT), dict(SHORT), SCENARIO)
            for s in self.seeds
        ]
        options = TrialOptions(timeseries=False)
        ran = run_trials(ctx.store, trials, {SCENARIO: scn}, ctx.backend, options, ctx.progress)
        return [ctx.store.metrics(t.trial_id) for t in trials], ran

    def outputs(self, results, settings):
        out = ExperimentOutput(self.name)
        errors = [m["tracking_error_mean_rad"] for m in results]
        out.tables["E6 short lift"] = pd.DataFrame({"seed": self.seeds, "error": errors})
        out.summary = {"pid": {"error": max(errors)}}
        return [out]

    def measured(self, results, outputs):
        return {"E6": outputs[0].summary}

    def rows(self, results, settings):
        return [{"experiment": self.name, "seed": s, **m} for s, m in zip(self.seeds, results)]


class SameTrials(E6):
    """Another experiment asking for the same trials: they are shared, not run again."""

    name = "E6 again"
    stage = "E6 again trials"
    targets = ()


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("e6")
    rep = run_paper_experiments(quick=True, jobs=1, out_dir=out, experiments=(E6(), SameTrials()))
    return rep, out


def test_the_reproduction_runs_it_and_the_scorecard_judges_its_target(reproduction):
    rep, _ = reproduction
    assert [o.name for o in rep.experiments][:2] == ["E6", "E6 again"]
    (score,) = [s for s in rep.scores if s.target.scope == "E6"]
    # the worse seed's mean error of PID on the 0.1 m lift (about 0.01 rad: its integrator is
    # still taking the load): a real figure from the runs, under the test's 1 rad bound
    assert 1e-4 < score.value < 0.05 and score.status == "met"
    frame = rep.results_frame()
    assert list(frame["experiment"]) == ["E6", "E6", "E6 again", "E6 again"]
    assert rep.config["experiments"] == ["E6", "E6 again"]


def test_a_trial_two_experiments_ask_for_runs_once(reproduction):
    rep, _ = reproduction
    first, second = rep.trial_runs["E6 trials"], rep.trial_runs["E6 again trials"]
    assert (first.n_run, second.n_run, second.n_shared) == (2, 0, 2)


def test_the_report_writes_its_table_and_metrics(reproduction):
    rep, out = reproduction
    paths = write_reproduction(rep, out)
    table = pd.read_csv(out / "tables" / "E6_short_lift.csv")
    assert list(table["seed"]) == [0, 1]
    metrics = json.loads((out / "metrics.json").read_text())
    assert any(row["scope"] == "E6" for row in metrics["scorecard"])
    assert "E6 short lift" in paths["report.html"].read_text()
    assert set(pd.read_parquet(paths["results.parquet"])["experiment"]) == {"E6", "E6 again"}


def test_the_registry_lists_every_shipped_experiment_once():
    names = [e.name for e in EXPERIMENTS]
    assert len(set(names)) == len(names) and len(set(STAGES)) == len(STAGES)
    assert names[:5] == ["E1", "E2", "E3", "Grasp", "E4"]
    # every target is owned by exactly one experiment
    owned = [t for e in EXPERIMENTS for t in e.targets]
    assert len(owned) == len(set(owned)) == 17
