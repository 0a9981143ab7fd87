"""One self-contained HTML report.

Figures are embedded as PNG data; every table, the parameters, the software versions and the
run time are included, so the single file can be mailed or archived. Numbers are written to 3
significant digits (:func:`dualarm._format.num`), a column of counts (its name:
:func:`dualarm._format.is_count`) as integers. The tables' headers are names for people with
their units ("max error / weld's", "slip max [mm]"), from the one mapping the compact summary
uses too (:func:`dualarm.report.brief.column_header`); the CSV files under ``tables/`` keep
the machine names (``tracking_error_max_rad_over_weld``), which is what scripts parse.
"""

from __future__ import annotations

import base64
import html
import io
import json
import platform
from importlib import metadata
from typing import Any

import pandas as pd
from matplotlib.figure import Figure

from dualarm._format import num
from dualarm.report.brief import column_header

__all__ = ["figure_png", "render_report", "software_versions"]

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; padding: 0 1em; max-width: 1100px;
       color: #222; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; }
table { border-collapse: collapse; margin: .8em 0; font-size: .8em; }
th, td { border: 1px solid #ccc; padding: .2em .4em; text-align: right; }
th { background: #f3f3f3; vertical-align: bottom; } td.text, th.text { text-align: left; }
td.met { color: #1a7f37; font-weight: 600; } td.missed, td.not-run { color: #c0392b;
font-weight: 600; }
img { max-width: 100%; border: 1px solid #ddd; margin: .5em 0; }
.note { background: #fff8e0; border-left: 4px solid #e0b000; padding: .4em .8em; }
pre { background: #f7f7f7; padding: .8em; overflow-x: auto; font-size: .8em; }
"""


def figure_png(fig: Figure, dpi: int = 110) -> bytes:
    """The figure as PNG bytes."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
    return buffer.getvalue()


def software_versions() -> dict[str, str]:
    """Python, the platform and the versions of dualarm and its main dependencies."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("dualarm", "numpy", "scipy", "pin", "mujoco", "mink", "pandas", "matplotlib"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


_STATUS_CLASS = {"met": "met", "missed": "missed", "not run": "not-run"}
"""A scorecard result cell's text -> its CSS class."""


def _header(column: object) -> str:
    """A column name as header HTML: its name for people, with its unit, escaped."""
    return html.escape(column_header(column))


def _cell(value: object, text_column: bool, column: object = None) -> str:
    """One cell: ``value`` through :func:`num` (a count column's whole values as integers)."""
    text = html.escape(num(value, None if column is None else str(column)))
    classes = [c for c in ("text" if text_column else "", _STATUS_CLASS.get(text, "")) if c]
    attr = f' class="{" ".join(classes)}"' if classes else ""
    return f"<td{attr}>{text}</td>"


def _is_number(value: object) -> bool:
    """A number, a number written as text, or a blank ("-", "", None, NaN)."""
    if value is None or isinstance(value, (int, float)):
        return True
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return value in ("", "-")
        return True
    return False


def _is_text(column: pd.Series) -> bool:
    """Whether a column holds text (left-aligned) rather than numbers (right-aligned)."""
    if pd.api.types.is_numeric_dtype(column):
        return False
    return not all(_is_number(v) for v in column)


def _table(frame: pd.DataFrame) -> str:
    """The frame as an HTML table: numbers to 3 significant digits, text columns left-aligned.

    The headers are :func:`_header`'s (names for people); the frame itself is not changed.
    """
    text = [_is_text(frame[c]) for c in frame.columns]
    head = "".join(
        ('<th class="text">' if t else "<th>") + f"{_header(c)}</th>"
        for c, t in zip(frame.columns, text)
    )
    cells = list(zip(text, frame.columns))
    body = "".join(
        "<tr>" + "".join(_cell(v, t, c) for v, (t, c) in zip(row, cells)) + "</tr>"
        for row in frame.itertuples(index=False)
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def render_report(
    title: str,
    sections: list[dict[str, Any]],
    parameters: dict[str, Any],
    versions: dict[str, str],
    run_time_s: float,
) -> str:
    """Render the report.

    Args:
        title: page title.
        sections: each {"name", "figures": {stem: png bytes}, "tables": {name: DataFrame},
            "notes": [str], "notes_below": [str]}: the notes above the figures and tables,
            the notes below them (each key optional but the name).
        parameters: scenario and run parameters (JSON-able), shown verbatim.
        versions: software versions.
        run_time_s: wall time of the run [s].
    """
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f"<p>Run time {num(float(run_time_s))} s. Paper numbers are shown beside ours wherever "
        "the paper reports them.</p>",
    ]
    for section in sections:
        parts.append(f"<h2>{html.escape(section['name'])}</h2>")
        for note in section.get("notes", []):
            parts.append(f'<p class="note">{html.escape(note)}</p>')
        for stem, png in section.get("figures", {}).items():
            data = base64.b64encode(png).decode("ascii")
            parts.append(f'<img alt="{html.escape(stem)}" src="data:image/png;base64,{data}">')
        for name, frame in section.get("tables", {}).items():
            parts.append(f"<h3>{html.escape(name)}</h3>{_table(frame)}")
        for note in section.get("notes_below", []):
            parts.append(f'<p class="note">{html.escape(note)}</p>')
    parts.append("<h2>Parameters</h2>")
    parts.append(f"<pre>{html.escape(json.dumps(parameters, indent=2, default=str))}</pre>")
    parts.append("<h2>Software</h2>")
    parts.append(_table(pd.DataFrame(list(versions.items()), columns=["package", "version"])))
    parts.append("</body></html>")
    return "\n".join(parts)
