"""Fuzzy systems: Gaussian memberships, zero-order TSK systems, fuzzy robot dynamics."""

from dualarm.fuzzy.bank import FuzzyBank
from dualarm.fuzzy.dynamics import DynamicsModel, DynamicsTerms, FitReport, FuzzyDynamics
from dualarm.fuzzy.fit import FitOptions
from dualarm.fuzzy.membership import GaussianGrid, gaussian
from dualarm.fuzzy.system import FuzzySystem

__all__ = [
    "DynamicsModel",
    "DynamicsTerms",
    "FitOptions",
    "FitReport",
    "FuzzyBank",
    "FuzzyDynamics",
    "FuzzySystem",
    "GaussianGrid",
    "gaussian",
]
