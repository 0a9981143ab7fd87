"""What every command prints with: the console, errors, numbers, tables that fit 80 columns."""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, NoReturn

import pandas as pd
import typer
from rich import box
from rich.console import Console
from rich.markup import escape
from rich.measure import Measurement
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table
from typer.core import TyperGroup

from dualarm._format import num
from dualarm.errors import DualArmError

__all__ = [
    "EXIT_INTERRUPTED",
    "EXIT_TRIALS_FAILED",
    "EXIT_UNEXPECTED",
    "EXIT_USER_ERROR",
    "WIDTH",
    "GuardedGroup",
    "ProgressLines",
    "StageUpdate",
    "console",
    "fail",
    "fail_on",
    "fraction_bar",
    "num",
    "print_frame",
    "print_rows",
    "stage_bars",
]

WIDTH = 80
"""Every table is laid out to fit this many columns (split into parts when it would not)."""


def console() -> Console:
    """The console every command prints to (stdout)."""
    return Console()


EXIT_USER_ERROR = 2
"""Exit code of a library error (bad input, an output that cannot be written)."""

EXIT_UNEXPECTED = 1
"""Exit code of an unexpected exception (a bug or an environment problem)."""

EXIT_TRIALS_FAILED = 3
"""Exit code of a sweep that ran to its end with failed trials (the summary is written)."""

EXIT_INTERRUPTED = 130
"""Exit code after Ctrl-C (128 + SIGINT, as shells report it)."""

DEBUG_HINT = "run again as `dualarm --debug ...` to see the traceback"


def paragraph(message: str) -> str:
    """A message as one paragraph: no blank lines, no trailing space."""
    return "\n".join(line.rstrip() for line in message.strip().splitlines() if line.strip())


def fail(message: str) -> NoReturn:
    """Print an error and exit with code 2."""
    console().print(f"[red]error:[/red] {escape(paragraph(message))}", highlight=False)
    raise typer.Exit(code=EXIT_USER_ERROR)


def fail_on(exc: BaseException) -> NoReturn:
    """Turn an exception that ended a command into a short message and an exit code.

    A library error (:class:`~dualarm.errors.DualArmError`, output errors included) and an
    ``OSError`` naming a file: its message, exit code 2. Ctrl-C: "interrupted", exit 130.
    Anything else is unexpected: its type and first line with the ``--debug`` hint, exit 1.
    """
    out = console()
    if isinstance(exc, DualArmError):
        fail(str(exc))
    if isinstance(exc, OSError) and exc.filename is not None:
        fail(f"{exc.strerror or exc}: {exc.filename}")
    if isinstance(exc, KeyboardInterrupt):
        out.print("[yellow]interrupted[/yellow]")
        raise typer.Exit(code=EXIT_INTERRUPTED)
    first = (str(exc).strip().splitlines() or [""])[0]
    text = f"{type(exc).__name__}: {first}" if first else type(exc).__name__
    out.print(f"[red]unexpected error:[/red] {escape(text)}", highlight=False)
    out.print(DEBUG_HINT, highlight=False, markup=False)
    raise typer.Exit(code=EXIT_UNEXPECTED)


class GuardedGroup(TyperGroup):
    """The root command group: every command's exceptions end as :func:`fail_on` says.

    Commands and sub-groups registered on the app (now or later) run inside
    :meth:`invoke`, so none of them needs its own handler. With the root option ``--debug``
    the exception propagates and Python prints its traceback.
    """

    def invoke(self, ctx: Any) -> Any:  # a typer (vendored click) Context
        """Run the command; turn what it raises into a message and an exit code."""
        try:
            return super().invoke(ctx)
        except (typer.Exit, typer.Abort, typer.TyperException):
            raise  # exits, usage errors: typer's own handling
        except BaseException as exc:
            if ctx.params.get("debug") or isinstance(exc, (SystemExit, GeneratorExit)):
                raise
            if not isinstance(exc, Exception | KeyboardInterrupt):
                raise
            sys.stdout.flush()
            fail_on(exc)


def _table(
    title: str, headers: Sequence[str], rows: Sequence[Sequence[str]], left: Sequence[bool]
) -> Table:
    table = Table(title=escape(title), box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True)
    for header, is_left in zip(headers, left):
        table.add_column(escape(header), justify="left" if is_left else "right", no_wrap=True)
    for row in rows:
        table.add_row(*(escape(cell) for cell in row))
    return table


def _width(table: Table) -> int:
    probe = Console(width=10_000)
    return Measurement.get(probe, probe.options, table).maximum


def print_rows(
    out: Console,
    title: str,
    headers: Sequence[str],
    rows: Sequence[Sequence[str]],
    left: Sequence[bool] | None = None,
    keys: int = 1,
) -> None:
    """Print a table of text cells; split by columns into parts when wider than :data:`WIDTH`.

    Args:
        out: the console.
        title: the table's title (each part's, with "(i/n)" when split).
        headers: column headers.
        rows: the cells, row by row.
        left: per column, whether it is left-aligned (text); default: the first ``keys``.
        keys: leading columns that identify a row, repeated in every part.
    """
    left = list(left) if left is not None else [i < keys for i in range(len(headers))]
    key_cols = list(range(min(keys, len(headers))))
    parts: list[list[int]] = []
    current: list[int] = []
    for col in range(len(key_cols), len(headers)):
        trial = key_cols + current + [col]
        table = _table(
            title,
            [headers[i] for i in trial],
            [[r[i] for i in trial] for r in rows],
            [left[i] for i in trial],
        )
        if current and _width(table) > WIDTH:
            parts.append(current)
            current = [col]
        else:
            current.append(col)
    parts.append(current)
    for k, part in enumerate(parts):
        cols = key_cols + part
        name = title if len(parts) == 1 else f"{title} ({k + 1}/{len(parts)})"
        out.print(
            _table(
                name,
                [headers[i] for i in cols],
                [[r[i] for i in cols] for r in rows],
                [left[i] for i in cols],
            )
        )


def print_frame(
    out: Console,
    title: str,
    frame: pd.DataFrame,
    header: Callable[[str], str] = str,
    keys: int = 1,
) -> None:
    """Print a DataFrame (numbers through :func:`num`) with :func:`print_rows`.

    Args:
        out: the console.
        title: the table's title.
        frame: the data; text columns are left-aligned. A column named as a count
            (:func:`dualarm._format.is_count`) shows whole numbers as integers.
        header: maps a column name to its header.
        keys: leading columns repeated in every part when the table is split.
    """
    headers = [header(str(c)) for c in frame.columns]
    left = [not pd.api.types.is_numeric_dtype(frame[c]) for c in frame.columns]
    names = [str(c) for c in frame.columns]
    rows = [[num(x, c) for x, c in zip(row, names)] for row in frame.itertuples(index=False)]
    print_rows(out, title, headers, rows, left, keys)


@contextmanager
def fraction_bar(out: Console, description: str) -> Iterator[Callable[[int, int], None]]:
    """A transient progress bar; yields ``update(done, total)``."""
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeRemainingColumn(),
        console=out,
        transient=True,
    ) as bar:
        job = bar.add_task(escape(description), total=1.0)
        yield lambda done, total: bar.update(job, completed=done / max(total, 1))


StageUpdate = Callable[..., None]
"""``update(stage, done, total, failed=None)``: a stage's trials done out of all, and of them
the failed ones (None: not counted)."""


@contextmanager
def stage_bars(out: Console, transient: bool = True) -> Iterator[StageUpdate]:
    """Progress of stages of trials; yields ``update(stage, done, total, failed=None)``.

    On a terminal (or in Jupyter): a progress bar per stage. Otherwise (output to a file or a
    pipe): plain progress lines (:class:`ProgressLines`), each flushed.
    """
    if not (out.is_terminal or out.is_jupyter):
        yield ProgressLines(out)
        return
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=out,
        transient=transient,
    ) as bar:
        tasks: dict[str, Any] = {}

        def update(stage: str, done: int, total: int, failed: int | None = None) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(escape(stage), total=total)
            bar.update(tasks[stage], completed=done, total=total)

        yield update


class ProgressLines:
    """Stage progress as plain lines, for output that is not a terminal (a log file).

    Called as ``update(stage, done, total, failed=None)``, like :func:`stage_bars`' bars. Per
    stage it prints a line at its first call (the start), one each time ``done`` passes
    another tenth of ``total``, and one when ``done`` reaches ``total`` (the end, which is
    also the last tenth's); e.g. ``E4 trials: 10/100 trials (2 failed), 41 s``. Each line is
    flushed at once.
    """

    def __init__(self, out: Console, clock: Callable[[], float] = time.monotonic) -> None:
        self.out = out
        self.clock = clock
        self._started: dict[str, float] = {}
        self._tenth: dict[str, int] = {}
        self._ended: set[str] = set()

    def __call__(self, stage: str, done: int, total: int, failed: int | None = None) -> None:
        if stage in self._ended:
            return
        tenth = 10 * done // total if total > 0 else 10
        if stage not in self._started:
            self._started[stage] = self.clock()
            self._tenth[stage] = tenth
            before = f", {done} of them finished before this stage" if done else ""
            self._line(f"{stage}: start, {total} trials{before}")
        elif tenth > self._tenth[stage] and done < total:
            self._tenth[stage] = tenth
            self._line(f"{stage}: {self._count(stage, done, total, failed)}")
        if done >= total:
            self._ended.add(stage)
            self._line(f"{stage}: end, {self._count(stage, done, total, failed)}")

    def _count(self, stage: str, done: int, total: int, failed: int | None) -> str:
        failures = "" if failed is None else f" ({failed} failed)"
        elapsed = self.clock() - self._started[stage]
        return f"{done}/{total} trials{failures}, {elapsed:.0f} s"

    def _line(self, text: str) -> None:
        self.out.print(text, highlight=False, markup=False, soft_wrap=True)
        with contextlib.suppress(OSError, ValueError):  # a closed or unflushable file
            self.out.file.flush()
