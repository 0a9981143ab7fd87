"""The ``dualarm`` command: one module per command, each only wiring library calls together.

All terminal output (tables, progress bars, status lines) is printed here; the library
returns data.
"""

from dualarm.cli.app import app, main

__all__ = ["app", "main"]
