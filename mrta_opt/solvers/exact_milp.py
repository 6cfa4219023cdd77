"""Where the MILP solver lived before :mod:`mrta_opt.solvers.milp`; kept so that outside code
importing ``MilpSolver``/``MilpParams`` from here keeps working."""

from __future__ import annotations

from mrta_opt.solvers.milp.solver import MilpParams, MilpSolver

__all__ = ["MilpParams", "MilpSolver"]
