"""The restricted master on HiGHS (highspy): set packing over the generated routes.

Rows, in order: one per task (Σ visits ≤ 1), one per robot class (lo_c ≤ Σ its routes ≤
count_c, lo_c = 0 unless a branch raised it), optionally one fleet row (Σ routes ≤ M),
optionally one active-time row (Σ D_r x_r ≤ A: :mod:`.timing`, the time-aware episode bound), then
one row per branching constraint "class c visits task j" or "class c uses arc a → b"
(Σ ≥ 1), then one row per subset-row cut (Σ α_r x_r ≤ 1, :mod:`.cuts`). Each branching row,
and each class row whose lower bound a branch raised, has an
artificial column (objective −BIG), so the LP is always feasible; a solution using an
artificial is worth less than any plan, which prunes the node. (In the Lagrangian bound a
class's artificial is one more "route" of reduced profit −BIG ≤ the class's ``upper``.) Columns are
added incrementally; duals follow HiGHS's convention for a maximisation (≥ 0 on ≤ rows,
≤ 0 on ≥ rows).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import highspy
import numpy as np

from mrta_opt.solvers.colgen.cuts import SubsetRow
from mrta_opt.solvers.colgen.problem import Route
from mrta_opt.solvers.milp.highs import new_highs

INF = highspy.kHighsInf


@dataclass(frozen=True)
class RowSpec:
    """A branching row: ``kind`` "task" (``a`` = task) or "arc" (arc ``a`` -> ``b``) of class ``klass``."""

    kind: str
    klass: int
    a: int
    b: int = -1


@dataclass(frozen=True)
class LpSolution:
    optimal: bool
    value: float
    duals: np.ndarray  # one per row, sign-clipped to a valid Lagrangian multiplier
    x: np.ndarray  # one per route column (artificials left out)
    artificial: float  # total value of the artificial columns


class Master:
    def __init__(
        self,
        n: int,
        counts: list[int],
        class_lo: list[int],
        fleet: int | None,
        rows: list[RowSpec],
        big: float,
        seed: int = 0,
        time_row: tuple[float, Callable[[Route], float]] | None = None,
        cuts: Sequence[SubsetRow] = (),
    ):
        """``time_row``: (A, D) for the row Σ D(route) x_route ≤ A; ``cuts``: subset-row cuts."""
        self.n, self.nc = n, len(counts)
        self.counts = np.asarray(counts, dtype=float)
        self.class_lo = np.asarray(class_lo, dtype=float)
        self.fleet = fleet
        self.rows = list(rows)
        self.big = float(big)
        self.fleet_row = n + self.nc if fleet is not None else None
        self.time_cap: float | None = time_row[0] if time_row is not None else None
        self.duration: Callable[[Route], float] | None = time_row[1] if time_row is not None else None
        self.time_row = n + self.nc + (fleet is not None) if time_row is not None else None
        self.extra0 = n + self.nc + (fleet is not None) + (time_row is not None)
        self.cuts = list(cuts)
        self.cut0 = self.extra0 + len(rows)
        fleet_lo, fleet_hi = ([-INF], [float(fleet)]) if fleet is not None else ([], [])
        time_lo, time_hi = ([-INF], [float(time_row[0])]) if time_row is not None else ([], [])
        lo = np.concatenate(
            [np.full(n, -INF), self.class_lo, fleet_lo, time_lo, np.ones(len(rows)), np.full(len(self.cuts), -INF)]
        )
        hi = np.concatenate(
            [np.ones(n), self.counts, fleet_hi, time_hi, np.full(len(rows), INF), np.ones(len(self.cuts))]
        )
        self.lo, self.hi = lo, hi
        self.nrow = len(lo)
        h = new_highs(seed)
        h.setOptionValue("presolve", "off")
        h.changeObjectiveSense(highspy.ObjSense.kMaximize)
        h.addRows(self.nrow, lo, hi, 0, np.zeros(self.nrow, dtype=np.int32), np.array([], dtype=np.int32), np.array([]))
        # artificial columns first: one per branching row (ub 1) and per raised class row (ub lo_c)
        art_rows = np.concatenate([np.arange(self.extra0, self.cut0), n + np.flatnonzero(self.class_lo > 0)])
        art_ub = np.concatenate([np.ones(len(rows)), self.class_lo[self.class_lo > 0]])
        self.n_art = len(art_rows)
        if self.n_art:
            h.addCols(
                self.n_art,
                np.full(self.n_art, -self.big),
                np.zeros(self.n_art),
                art_ub,
                self.n_art,
                np.arange(self.n_art, dtype=np.int32),
                art_rows.astype(np.int32),
                np.ones(self.n_art),
            )
        self.h = h
        self.routes: list[Route] = []
        self._by_class = {(r.klass, r.a, r.b, r.kind): q for q, r in enumerate(rows)}

    # ------------------------------------------------------------- columns
    def coefficients(self, route: Route) -> tuple[np.ndarray, np.ndarray]:
        """Sparse column of ``route``: (row indices, values)."""
        coef: dict[int, float] = {}
        for j in route.tasks:
            coef[j] = coef.get(j, 0.0) + 1.0
        coef[self.n + route.klass] = 1.0
        if self.fleet_row is not None:
            coef[self.fleet_row] = 1.0
        if self.time_row is not None and self.duration is not None:
            coef[self.time_row] = float(self.duration(route))
        if self.rows:
            for j in route.tasks:
                q = self._by_class.get((route.klass, j, -1, "task"))
                if q is not None:
                    coef[self.extra0 + q] = coef.get(self.extra0 + q, 0.0) + 1.0
            for a, b in route.arcs(self.n):
                q = self._by_class.get((route.klass, a, b, "arc"))
                if q is not None:
                    coef[self.extra0 + q] = coef.get(self.extra0 + q, 0.0) + 1.0
        for c, cut in enumerate(self.cuts):
            alpha = cut.coefficient(route.tasks)
            if alpha:
                coef[self.cut0 + c] = float(alpha)
        idx = np.fromiter(coef.keys(), dtype=np.int32, count=len(coef))
        order = np.argsort(idx)
        return idx[order], np.fromiter(coef.values(), dtype=float, count=len(coef))[order]

    def reduced_cost(self, route: Route, duals: np.ndarray) -> float:
        idx, val = self.coefficients(route)
        return float(route.value - val @ duals[idx])

    def add(self, routes: list[Route]) -> None:
        if not routes:
            return
        starts: list[int] = []
        index: list[int] = []
        value: list[float] = []
        for r in routes:
            idx, val = self.coefficients(r)
            starts.append(len(index))
            index.extend(idx.tolist())
            value.extend(val.tolist())
        k = len(routes)
        self.h.addCols(
            k,
            np.array([r.value for r in routes]),
            np.zeros(k),
            np.full(k, INF),
            len(index),
            np.array(starts, dtype=np.int32),
            np.array(index, dtype=np.int32),
            np.array(value),
        )
        self.routes.extend(routes)

    # --------------------------------------------------------------- solve
    def solve(self, time_limit: float) -> LpSolution:
        if not self.n_art and not self.routes:  # HiGHS calls a model without columns empty
            return LpSolution(True, 0.0, np.zeros(self.nrow), np.zeros(0), 0.0)
        self.h.setOptionValue("time_limit", max(0.01, float(time_limit)))
        self.h.run()
        status = self.h.getModelStatus()
        sol = self.h.getSolution()
        y = np.asarray(sol.row_dual, dtype=float)
        cols = np.asarray(sol.col_value, dtype=float)
        ok = status == highspy.HighsModelStatus.kOptimal and len(y) == self.nrow
        if not ok:
            y = np.zeros(self.nrow)
            cols = np.zeros(self.n_art + len(self.routes))
        value = float(self.h.getInfo().objective_function_value) if ok else -np.inf
        return LpSolution(ok, value, self.clip(y), cols[self.n_art :], float(cols[: self.n_art].sum()))

    def clip(self, y: np.ndarray) -> np.ndarray:
        """Duals with the sign a Lagrangian multiplier of each row needs (≥ 0 on ≤ rows, ≤ 0 on ≥ rows;
        class rows, kept as constraints of the Lagrangian subproblem, are left as they are)."""
        y = np.array(y, dtype=float)
        y[: self.n] = np.maximum(y[: self.n], 0.0)
        if self.fleet_row is not None:
            y[self.fleet_row] = max(y[self.fleet_row], 0.0)
        if self.time_row is not None:
            y[self.time_row] = max(y[self.time_row], 0.0)
        y[self.extra0 : self.cut0] = np.minimum(y[self.extra0 : self.cut0], 0.0)
        y[self.cut0 :] = np.maximum(y[self.cut0 :], 0.0)
        return y

    def lagrangian(self, y: np.ndarray, upper: np.ndarray) -> float:
        """Upper bound from multipliers ``y`` and ``upper[c]`` ≥ the best reduced profit (prizes r − y
        over all rows but the class rows) of any route of class c."""
        total = float(y[: self.n].sum())
        if self.fleet_row is not None and self.fleet is not None:
            total += float(y[self.fleet_row]) * self.fleet
        if self.time_row is not None and self.time_cap is not None:
            total += float(y[self.time_row]) * self.time_cap
        extra = y[self.extra0 : self.cut0]
        total += float(extra.sum())  # rhs 1 on every branching row
        total += float(y[self.cut0 :].sum())  # ... and on every cut
        total += float(np.maximum(0.0, -self.big - extra).sum())  # artificials (ub 1)
        contrib = np.where(upper > 0, self.counts * upper, self.class_lo * upper)
        return total + float(contrib.sum())


def pack(
    routes: list[Route],
    n: int,
    counts: list[int],
    fleet: int | None,
    time_limit: float,
    start: list[int] | None = None,
    seed: int = 0,
) -> tuple[list[int], float, bool]:
    """Best packing of elementary ``routes`` as a MIP: (chosen indices, value, proved optimal)."""
    keep = [q for q, r in enumerate(routes) if r.elementary and r.value > 0]
    if not keep:
        return [], 0.0, True
    h = new_highs(seed)
    h.setOptionValue("presolve", "off")
    h.setOptionValue("mip_rel_gap", 1e-9)
    h.setOptionValue("mip_abs_gap", 1e-9)
    h.changeObjectiveSense(highspy.ObjSense.kMaximize)
    nc = len(counts)
    nrow = n + nc + (fleet is not None)
    hi = np.concatenate([np.ones(n), np.asarray(counts, dtype=float), [float(fleet)] if fleet is not None else []])
    h.addRows(
        nrow, np.full(nrow, -INF), hi, 0, np.zeros(nrow, dtype=np.int32), np.array([], dtype=np.int32), np.array([])
    )
    starts: list[int] = []
    index: list[int] = []
    for q in keep:
        r = routes[q]
        starts.append(len(index))
        index.extend(sorted(r.tasks))
        index.append(n + r.klass)
        if fleet is not None:
            index.append(n + nc)
    k = len(keep)
    h.addCols(
        k,
        np.array([routes[q].value for q in keep]),
        np.zeros(k),
        np.ones(k),
        len(index),
        np.array(starts, dtype=np.int32),
        np.array(index, dtype=np.int32),
        np.ones(len(index)),
    )
    h.changeColsIntegrality(k, np.arange(k, dtype=np.int32), np.array([highspy.HighsVarType.kInteger] * k))
    if start:
        pos = {q: i for i, q in enumerate(keep)}
        if all(q in pos for q in start):
            sol = highspy.HighsSolution()
            x = np.zeros(k)
            x[[pos[q] for q in start]] = 1.0
            sol.col_value = list(x)
            sol.value_valid = True
            h.setSolution(sol)
    h.setOptionValue("time_limit", max(0.01, float(time_limit)))
    h.run()
    info = h.getInfo()
    if info.primal_solution_status != 2:
        return [], 0.0, False
    x = np.asarray(h.getSolution().col_value)
    chosen = [keep[i] for i in np.flatnonzero(x > 0.5)]
    optimal = h.getModelStatus() == highspy.HighsModelStatus.kOptimal
    return chosen, float(sum(routes[q].value for q in chosen)), optimal
