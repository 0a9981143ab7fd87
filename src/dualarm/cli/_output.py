"""What every command prints with: the console, errors, numbers, tables that fit 80 columns."""

from __future__ import annotations

import sys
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


def _table(title: str, headers: Sequence[str], rows: Sequence[Sequence[str]],
           left: Sequence[bool]) -> Table:  # fmt: skip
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
        table = _table(title, [headers[i] for i in trial], [[r[i] for i in trial] for r in rows],
                       [left[i] for i in trial])  # fmt: skip
        if current and _width(table) > WIDTH:
            parts.append(current)
            current = [col]
        else:
            current.append(col)
    parts.append(current)
    for k, part in enumerate(parts):
        cols = key_cols + part
        name = title if len(parts) == 1 else f"{title} ({k + 1}/{len(parts)})"
        out.print(_table(name, [headers[i] for i in cols], [[r[i] for i in cols] for r in rows],
                         [left[i] for i in cols]))  # fmt: skip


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
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                  TextColumn("{task.percentage:>3.0f}%"), TimeRemainingColumn(),
                  console=out, transient=True) as bar:  # fmt: skip
        job = bar.add_task(escape(description), total=1.0)
        yield lambda done, total: bar.update(job, completed=done / max(total, 1))


@contextmanager
def stage_bars(out: Console, transient: bool = True) -> Iterator[Callable[[str, int, int], None]]:
    """Progress bars, one per stage; yields ``update(stage, done, total)``."""
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeRemainingColumn(), console=out, transient=transient) as bar:  # fmt: skip
        tasks: dict[str, Any] = {}

        def update(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(escape(stage), total=total)
            bar.update(tasks[stage], completed=done, total=total)

        yield update
