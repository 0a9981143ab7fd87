"""The Experiment protocol: what ``dualarm reproduce`` asks of each experiment it runs.

An experiment runs its trials on the trial engine (:mod:`dualarm.trials`) into the
reproduction's store, then turns what it read back into its outputs (tables, figures, notes:
:class:`~dualarm.experiments.paper.ExperimentOutput`), the values its targets read, and its
rows of ``results.parquet``. :mod:`dualarm.reproduce` runs every experiment of
:data:`dualarm.experiments.registry.EXPERIMENTS` in order; the report and the scorecard pick up
whatever they return. Trials two experiments share (the same content-derived id) run once: the
second finds them in the store.

To add an experiment: one file with a subclass of :class:`Experiment`, and its line in the
registry.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from dualarm.experiments.paper import ExperimentOutput, Target
from dualarm.trials.engine import Backend, TrialRun
from dualarm.trials.store import TrialStore

__all__ = ["Context", "Experiment", "Settings"]


@dataclass(frozen=True)
class Settings:
    """What one reproduction asks for.

    Attributes:
        quick: the quick run's budget (each experiment says what it drops or shrinks).
        trials: the number of E4's randomised trials.
        seed: seeds the plants' mass factors and noise, and the trial generators.
    """

    quick: bool = False
    trials: int = 200
    seed: int = 0


@dataclass(frozen=True)
class Context:
    """Where an experiment runs its trials.

    Attributes:
        store: the reproduction's trial store (``out_dir/trials``).
        backend: the workers that run the trials.
        settings: the reproduction's settings.
        progress: this experiment's progress, ``progress(done, total)`` (or a
            :class:`~dualarm.trials.engine.WithFailures`), or None.
    """

    store: TrialStore
    backend: Backend
    settings: Settings
    progress: Callable[..., None] | None = None


class Experiment(ABC):
    """One experiment of the reproduction.

    Attributes:
        name: its name in the report and the key of its results (e.g. "E4").
        stage: the label of its trials in the progress and the summary (e.g. "E4 trials").
        targets: its targets on the scorecard; their paths read :meth:`measured`.
    """

    name: ClassVar[str]
    stage: ClassVar[str]
    targets: ClassVar[tuple[Target, ...]] = ()

    def included(self, settings: Settings) -> bool:
        """Whether this reproduction runs it (default: always)."""
        return True

    @abstractmethod
    def run(self, ctx: Context) -> tuple[Any, TrialRun]:
        """Run its trials; its results (what :meth:`outputs` reads) and what the engine ran.

        Raises:
            ConfigError: a trial whose result it cannot do without has none.
        """

    @abstractmethod
    def outputs(self, results: Any, settings: Settings) -> list[ExperimentOutput]:
        """Its tables, figures and notes (one or more report sections)."""

    def measured(self, results: Any, outputs: list[ExperimentOutput]) -> Mapping[str, Any]:
        """The values its targets read (nested by their paths; default: none)."""
        return {}

    def rows(self, results: Any, settings: Settings) -> list[dict[str, Any]]:
        """Its rows of ``results.parquet`` (default: none)."""
        return []

    def config(self, settings: Settings) -> Mapping[str, Any]:
        """What the report states of its setup, merged into the reproduction's config."""
        return {}
