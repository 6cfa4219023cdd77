"""The certified exact MILP solver (registry name ``milp``) on HiGHS: :mod:`.solver` (the
solver and its params), :mod:`.packing` (set packing over enumerated routes), :mod:`.arcs`
(the per-robot arc-flow model) and :mod:`.highs` (the one HiGHS constructor, shared with
:mod:`mrta_opt.solvers.colgen`, and the bounded run)."""

from __future__ import annotations

from mrta_opt.solvers.milp.solver import MilpParams, MilpSolver

__all__ = ["MilpParams", "MilpSolver"]
