"""The trial store: one folder per finished trial, each written atomically.

Layout of an output folder ``out_dir`` (a sweep's, or ``dualarm reproduce``'s)::

    out_dir/
      .lock                       held (flock) while a run writes here
      sweep.json                  a sweep's definition and its trial ids (informational)
      summary.csv                 a sweep's mean / std of key metrics per grid point
      plots/<grid key>.png        a sweep's metrics against each grid key
      trials/
        <trial_id>/               one per FINISHED trial (ok or error)
          trial.json              controller, seed, overrides, status, wall time, error
          timeseries.parquet      ok trials only (SimResult.write), unless left out
          metrics.json            ok trials only

The same layout holds the runs of ``dualarm reproduce`` (its out folder then also has the
report, figures and tables).
        .tmp-<trial_id>-<pid>-<hex>/   a trial being written (stale if its writer died)

A trial is written into its ``.tmp-...`` folder first (result files, then ``trial.json``,
each fsynced), and the folder is then renamed to ``trials/<trial_id>`` (``os.rename``,
atomic on POSIX). So a trial is finished iff ``trials/<trial_id>/trial.json`` exists, a
finished folder is always complete, and a writer killed at any instant leaves at most a
``.tmp-...`` folder, which the next run removes (:meth:`TrialStore.clean_stale`). A second
writer of the same trial (a duplicated Dask task, a concurrent retry) finds the final folder
taken and discards its own copy: trials are never duplicated.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import secrets
import shutil
import socket
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import pandas as pd

from dualarm._io import output_dir, output_error
from dualarm.errors import ConfigError, OutputError
from dualarm.sim.result import TIMESERIES_FILE

if TYPE_CHECKING:
    from dualarm.sim.result import TIMESERIES_FILE, SimResult

__all__ = [
    "TRIALS_DIR",
    "TRIAL_FILE",
    "TrialRecord",
    "TrialStore",
    "load_results",
]

TRIALS_DIR = "trials"
"""Sub-folder of ``out_dir`` holding one folder per finished trial."""

TRIAL_FILE = "trial.json"
"""The file whose presence marks a trial folder as finished."""

METRICS_FILE = "metrics.json"
"""An ok trial's metrics (the name ``SimResult.write`` gives them)."""

LOCK_FILE = ".lock"
_TMP_PREFIX = ".tmp-"
_TRASH_PREFIX = ".trash-"
_FORMAT = {"name": "dualarm.Trial", "version": 1}
STATUSES = ("ok", "error")


@dataclass(frozen=True)
class TrialRecord:
    """What ``trial.json`` holds about one finished trial.

    Attributes:
        trial_id: the trial's content-derived id (also its folder name).
        controller: the controller's registry name.
        seed: the run's seed.
        overrides: the scenario overrides of this trial, dotted key -> value ([base] then
            the grid point).
        status: "ok" (result files present) or "error" (the run raised).
        wall_time_s: wall-clock time of the run, building the task included [s].
        scenario: the scenario the trial is built on (shipped name or file path).
        error_type: the exception's class name, for status "error".
        error: the exception's message, for status "error".
        traceback: the formatted traceback, for status "error".
        finished_at: UTC time the record was written, ISO 8601.
        host: the machine that ran the trial.
        pid: the process that ran the trial (None: not known, e.g. a lost Dask worker's).
        completed: for status "ok": the run reached the end of its reference.
        safety_stop: for status "ok": the reason of the run's first safety-stop condition
            ("acceleration", "torque_saturation", "grip_force"), or None.
        model: the controller's dynamics model ("nominal" or "fuzzy"; records written
            before trials carried one read as "nominal").
    """

    trial_id: str
    controller: str
    seed: int
    overrides: dict[str, Any]
    status: Literal["ok", "error"]
    wall_time_s: float
    scenario: str = ""
    error_type: str | None = None
    error: str | None = None
    traceback: str | None = None
    finished_at: str = field(default_factory=lambda: datetime.now(timezone.utc).isoformat())
    host: str = field(default_factory=socket.gethostname)
    pid: int | None = field(default_factory=os.getpid)
    completed: bool | None = None
    safety_stop: str | None = None
    model: str = "nominal"

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ConfigError(
                f"trial status must be one of {', '.join(STATUSES)}, got {self.status!r}"
            )

    def __hash__(self) -> int:
        return hash((self.trial_id, self.status, self.finished_at))

    def to_json(self) -> str:
        """``trial.json`` text: pretty, strict JSON with a format tag."""
        data = {"format": _FORMAT, **asdict(self)}
        return json.dumps(data, indent=2, allow_nan=False) + "\n"

    @classmethod
    def from_json(cls, text: str, label: str = TRIAL_FILE) -> TrialRecord:
        """Parse ``trial.json`` text (``label`` names the file in errors)."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{label}: not valid JSON: {exc}") from None
        if not isinstance(data, dict) or data.pop("format", None) != _FORMAT:
            raise ConfigError(f"{label}: not a dualarm trial record (format {_FORMAT})")
        try:
            return cls(**data)
        except TypeError as exc:
            raise ConfigError(f"{label}: malformed trial record: {exc}") from None


@dataclass(frozen=True)
class TrialStore:
    """The trial folders of one output folder (see the module docstring).

    The object also remembers (in memory only, nothing is written) which trials the trial
    engine ran into it (:meth:`mark_ran`, :meth:`ran_here`): the stages of one run share a
    store object, so a stage can tell a trial another stage ran (shared) from one an earlier
    run left in the folder (resumed).

    Attributes:
        root: the output folder ``out_dir``.
    """

    root: Path
    _ran: set[str] = field(default_factory=set, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root))

    def mark_ran(self, trial_id: str) -> None:
        """Remember that a run through this object finished ``trial_id`` (in memory)."""
        self._ran.add(trial_id)

    def ran_here(self) -> frozenset[str]:
        """The ids of the trials runs through this object finished (:meth:`mark_ran`)."""
        return frozenset(self._ran)

    @property
    def trials_dir(self) -> Path:
        """``root/trials``."""
        return self.root / TRIALS_DIR

    def path(self, trial_id: str) -> Path:
        """The final folder of a trial (which exists only once the trial is finished)."""
        if not trial_id or "/" in trial_id or trial_id.startswith("."):
            raise ConfigError(f"invalid trial id {trial_id!r}: must be a plain folder name")
        return self.trials_dir / trial_id

    def record(self, trial_id: str) -> TrialRecord | None:
        """The finished trial's record, or None when it is not finished."""
        file = self.path(trial_id) / TRIAL_FILE
        try:
            text = file.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        return TrialRecord.from_json(text, label=str(file))

    def metrics(self, trial_id: str) -> dict[str, float]:
        """The finished trial's metrics (empty for an error trial or an unfinished one)."""
        return _read_metrics(self.path(trial_id))

    def finished_ids(self) -> list[str]:
        """Ids of every finished trial in the store, sorted."""
        if not self.trials_dir.is_dir():
            return []
        return sorted(
            p.name
            for p in self.trials_dir.iterdir()
            if not p.name.startswith(".") and (p / TRIAL_FILE).is_file()
        )

    def records(self, trial_ids: Iterable[str] | None = None) -> list[TrialRecord]:
        """Records of the given trials that are finished (default: every finished trial)."""
        ids = self.finished_ids() if trial_ids is None else list(trial_ids)
        out = []
        for trial_id in ids:
            rec = self.record(trial_id)
            if rec is not None:
                out.append(rec)
        return out

    def clean_stale(self) -> int:
        """Remove the temp folders left by writers that died; returns how many.

        Only call this while no other process writes into this store (the trial engine
        holds :meth:`lock` when it does).
        """
        if not self.trials_dir.is_dir():
            return 0
        n = 0
        for p in self.trials_dir.iterdir():
            if p.name.startswith((_TMP_PREFIX, _TRASH_PREFIX)):
                shutil.rmtree(p, ignore_errors=True)
                n += 1
        return n

    def discard_partial(self, trial_id: str, pid: int) -> int:
        """Remove the temp folders process ``pid`` left writing ``trial_id``; returns how many.

        For a writer known to be dead (its worker process died mid-commit).
        """
        if not self.trials_dir.is_dir():
            return 0
        n = 0
        for p in self.trials_dir.glob(f"{_TMP_PREFIX}{self.path(trial_id).name}-{pid}-*"):
            shutil.rmtree(p, ignore_errors=True)
            n += 1
        return n

    @contextlib.contextmanager
    def lock(self) -> Iterator[Path]:
        """Hold an exclusive lock on ``root/.lock`` (POSIX ``flock``) for a run.

        The lock dies with its process (a SIGKILL leaves nothing to clean up). The folder is
        created and checked first (:func:`dualarm._io.output_dir`).

        Raises:
            ConfigError: another process holds the lock (a sweep is running into root).
            OutputError: root cannot be created or written (the message names it).
        """
        output_dir(self.root)
        path = self.root / LOCK_FILE
        try:
            import fcntl  # noqa: PLC0415 - POSIX only
        except ImportError:  # not POSIX: no lock
            yield path
            return
        try:
            fh = open(path, "a+b")  # closed by the with below
        except OSError as exc:
            raise output_error(path, exc) from None
        with fh:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise ConfigError(
                    f"out_dir {str(self.root)!r} is in use by another running sweep (lock "
                    f"{str(path)!r}); wait for it to end or choose another output folder"
                ) from None
            try:
                yield path
            finally:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)

    def commit(
        self,
        record: TrialRecord,
        result: SimResult | None = None,
        replace_error: bool = False,
        timeseries: bool = True,
    ) -> bool:
        """Write a finished trial atomically: temp folder first, then one rename.

        Args:
            record: the trial's record (written last, as ``trial.json``).
            result: the run's result for an ok trial (``SimResult.write`` into the folder).
            replace_error: replace an existing record whose status is "error" (a retry).
            timeseries: write the result's ``timeseries.parquet``; False writes its
                ``metrics.json`` only (for runs whose series nobody reads again).

        Returns:
            True if this call's folder became the trial's folder; False if the trial was
            already finished (by another writer, or an error record without
            ``replace_error``) and this copy was discarded.

        Raises:
            OutputError: the store cannot be written (full disk, read-only); the temp folder
                is removed and the trial stays unfinished.
        """
        final = self.path(record.trial_id)
        tmp = self.trials_dir / (
            f"{_TMP_PREFIX}{record.trial_id}-{os.getpid()}-{secrets.token_hex(4)}"
        )
        try:
            self.trials_dir.mkdir(parents=True, exist_ok=True)
            tmp.mkdir()
        except OSError as exc:
            raise output_error(tmp, exc, "folder") from None
        try:
            if result is not None and timeseries:
                result.write(tmp)
            elif result is not None:
                _write_synced(tmp / METRICS_FILE, _metrics_json(result.metrics))
            _write_synced(tmp / TRIAL_FILE, record.to_json())
            _fsync_dir(tmp)
            won = self._install(
                tmp, final, replace_error, adds_timeseries=result is not None and timeseries
            )
        except BaseException as exc:
            shutil.rmtree(tmp, ignore_errors=True)
            if isinstance(exc, OSError) and not isinstance(exc, OutputError):
                raise output_error(final, exc, "trial folder") from exc
            raise
        if not won:
            shutil.rmtree(tmp, ignore_errors=True)
        _fsync_dir(self.trials_dir)
        return won

    def _install(
        self, tmp: Path, final: Path, replace_error: bool, adds_timeseries: bool = False
    ) -> bool:
        """Rename ``tmp`` to ``final``; False when ``final`` is (or becomes) taken.

        A finished ``final`` is replaced only by a retry of an error (``replace_error``) or by
        the same ok trial with the time series ``final`` lacks (``adds_timeseries``: it was
        run metrics-only by another stage).
        """
        if final.exists():
            existing = self.record(final.name) if (final / TRIAL_FILE).is_file() else None
            status = None if existing is None else existing.status
            replaceable = (replace_error and status == "error") or (
                adds_timeseries and status == "ok" and not (final / TIMESERIES_FILE).is_file()
            )
            if existing is not None and not replaceable:
                return False
            trash = self.trials_dir / f"{_TRASH_PREFIX}{final.name}-{secrets.token_hex(4)}"
            try:
                os.rename(final, trash)
            except FileNotFoundError:
                pass  # another writer moved it first
            else:
                shutil.rmtree(trash, ignore_errors=True)
        try:
            os.rename(tmp, final)
        except FileNotFoundError:
            return False  # tmp removed by a newer run's clean_stale: that run redoes it
        except OSError:
            if (final / TRIAL_FILE).is_file():
                return False  # another writer finished it in between
            raise
        return True


def _write_synced(path: Path, text: str) -> None:
    with open(path, "wb") as fh:
        fh.write(text.encode("utf-8"))
        fh.flush()
        os.fsync(fh.fileno())


def _fsync_dir(path: Path) -> None:
    """Make a folder's entries durable (best effort; not every platform can open folders)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _metrics_json(metrics: Mapping[str, float]) -> str:
    """``metrics.json`` text as ``SimResult.write`` has it: strict JSON, non-finite as null."""
    strict = {k: (v if math.isfinite(v) else None) for k, v in metrics.items()}
    return json.dumps(strict, indent=2, allow_nan=False) + "\n"


def as_cell(value: Any) -> Any:
    """An override value as a DataFrame cell: scalars as they are, the rest as JSON text."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return json.dumps(value, separators=(",", ":"))


def _read_metrics(folder: Path) -> dict[str, float]:
    file = folder / METRICS_FILE
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {}
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{str(file)!r}: not valid JSON: {exc}") from None
    if not isinstance(data, Mapping):
        raise ConfigError(f"{str(file)!r}: must hold a JSON object of metrics")
    return {str(k): (math.nan if v is None else float(v)) for k, v in data.items()}


def load_results(
    out_dir: str | os.PathLike[str], trial_ids: Sequence[str] | None = None
) -> pd.DataFrame:
    """One row per finished trial of an output folder.

    Args:
        out_dir: the folder a sweep (or ``reproduce``) wrote.
        trial_ids: only these trials, in this order (unfinished ones are left out); default:
            every finished trial in the store, sorted by id.

    Returns:
        A DataFrame with the columns ``trial_id``, ``controller``, ``seed``, one column per
        override key (the dotted key; scalar values as they are, lists and tables as compact
        JSON text), ``status`` ("ok" / "error"), ``error_type``, ``error`` (message; missing,
        None or NaN, when ok), ``wall_time_s``, then every metric (NaN for error trials).
    """
    store = TrialStore(Path(out_dir))
    records = store.records(trial_ids)
    override_keys: dict[str, None] = {}
    metric_keys: dict[str, None] = {}
    rows = []
    for rec in records:
        metrics = _read_metrics(store.path(rec.trial_id)) if rec.status == "ok" else {}
        override_keys.update(dict.fromkeys(rec.overrides))
        metric_keys.update(dict.fromkeys(metrics))
        rows.append((rec, metrics))
    columns = [
        "trial_id",
        "controller",
        "seed",
        *override_keys,
        "status",
        "error_type",
        "error",
        "wall_time_s",
        *metric_keys,
    ]
    data = []
    for rec, metrics in rows:
        row: dict[str, Any] = {
            "trial_id": rec.trial_id,
            "controller": rec.controller,
            "seed": rec.seed,
        }
        row.update({k: as_cell(rec.overrides.get(k)) for k in override_keys})
        row.update(
            status=rec.status,
            error_type=rec.error_type,
            error=rec.error,
            wall_time_s=rec.wall_time_s,
        )
        row.update({k: metrics.get(k, math.nan) for k in metric_keys})
        data.append(row)
    return pd.DataFrame(data, columns=columns)
