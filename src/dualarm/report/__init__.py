"""Reports: matplotlib figures and the self-contained HTML report."""

from dualarm.report.figures import plot_trajectory

__all__ = ["plot_trajectory"]
