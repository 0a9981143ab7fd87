"""Fuzzy systems: Gaussian memberships, zero-order TSK systems, fuzzy robot dynamics."""

from dualarm.fuzzy.membership import GaussianGrid, gaussian
from dualarm.fuzzy.system import FuzzyBank, FuzzySystem

__all__ = ["FuzzyBank", "FuzzySystem", "GaussianGrid", "gaussian"]
