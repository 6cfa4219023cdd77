"""Every numeric tolerance of the toolkit, with what it guards, and the comparisons built on
them: one meaning of "equal objectives" (:func:`close`, :func:`exceeds`), of "gap"
(:func:`gap`) and of "proven optimal" (:func:`proven`) for solutions, episodes and reports alike."""

from __future__ import annotations

import math

#: Capacity slack tolerated for float demands (absolute, per resource): the evaluator, the
#: heuristics and the dynamic policies all accept a load up to capacity + CAPACITY_TOL.
CAPACITY_TOL = 1e-9
#: Smallest change a search counts as an improvement (guards against float-noise cycles).
EPS = 1e-9
#: A scaled number counts as an integer within this (relative, at least absolute) distance.
INTEGRAL_TOL = 1e-9
#: The same quantity computed twice by the same rules (a worker's objective re-evaluated, an
#: episode's logged numbers re-simulated): only float noise may separate them.
RECHECK_TOL = 1e-9
#: Equal objectives across solvers and references (relative): agreement of exact solvers,
#: a plan beating an optimum or its own bound, a gap counted as 0, "solved to the reference".
REL_TOL = 1e-6
#: Integer scaling warns when a plan's objective may move by more than this share of the
#: total reward (the rounding could then change which plan is best).
MONEY_TOL = 1e-3


def close(a: float, b: float, tol: float = REL_TOL) -> bool:
    """``a`` and ``b`` are equal within ``tol`` relative to the larger (at least 1)."""
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def exceeds(a: float, b: float, tol: float = REL_TOL) -> bool:
    """``a > b`` beyond the relative tolerance."""
    return a - b > tol * max(1.0, abs(b))


def gap(reference: float, value: float) -> float:
    """(reference − value) / |reference| (FORMATS.md), 0 within :data:`REL_TOL`; negative when
    ``value`` beats the reference (a wrong bound or optimum shows)."""
    diff = reference - value
    if abs(diff) <= REL_TOL * max(1.0, abs(reference)):
        return 0.0
    return diff / max(abs(reference), 1e-9)


def proven(bound: float | None, value: float) -> bool:
    """The one optimality rule: a plan worth ``value`` may be reported optimal only when a proven
    upper ``bound`` is no more than :data:`REL_TOL` above it. A solver's gap tolerance
    (``rel_gap``, ``mip_rel_gap``, ...) may stop its search early, but never certifies what it
    did not prove, and the bound it reports stays the proven one (never the incumbent). (A
    bound *below* ``value`` is a broken proof, not a gap: the bench reports it as such.)"""
    if bound is None or not math.isfinite(bound) or not math.isfinite(value):
        return False
    return not exceeds(bound, value)
