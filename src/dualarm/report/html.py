"""One self-contained HTML report.

Figures are embedded as PNG data; every table, the parameters, the software versions and the
run time are included, so the single file can be mailed or archived.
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

__all__ = ["figure_png", "render_report", "software_versions"]

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; }
table { border-collapse: collapse; margin: .8em 0; font-size: .85em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: right; }
th { background: #f3f3f3; } td:first-child, th:first-child { text-align: left; }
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


def _table(frame: pd.DataFrame) -> str:
    return frame.to_html(index=False, float_format=lambda x: f"{x:.6g}", border=0)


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
            "notes": [str]}.
        parameters: scenario and run parameters (JSON-able), shown verbatim.
        versions: software versions.
        run_time_s: wall time of the run [s].
    """
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f"<p>Run time {run_time_s:.1f} s. Paper numbers are shown beside ours wherever the "
        "paper reports them.</p>",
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
    parts.append("<h2>Parameters</h2>")
    parts.append(f"<pre>{html.escape(json.dumps(parameters, indent=2, default=str))}</pre>")
    parts.append("<h2>Software</h2>")
    parts.append(_table(pd.DataFrame(list(versions.items()), columns=["package", "version"])))
    parts.append("</body></html>")
    return "\n".join(parts)
