"""Certified exact solver: a mixed-integer programme solved by HiGHS (via highspy).

Three-index formulation, per robot i (only tasks that fit i alone, only arcs a→b whose two
tasks fit i together):

* ``y_ij`` i serves j, ``u_i`` i is used (pays c_i);
* arcs ``x_i,s→j`` (first task), ``x_i,a→b``, ``x_i,j→t`` (last task; its cost is the return
  leg when ``return_to_start``, else 0): open paths from the robot's start to a sink;
* degree rows: in(j) = out(j) = y_ij, out(s) = u_i, y_ij ≤ u_i; Σ_i y_ij ≤ 1 (prize
  collecting: tasks may stay unserved); K capacity rows Σ_j t_jk y_ij ≤ a_ik u_i;
* subtours: single-commodity flow per robot (f = tasks still to visit): f_s→j ≤ Q_i x,
  f_a→b ≤ (Q_i − 1) x, f ≥ x, conservation in − out = y_ij; Q_i is a knapsack bound on
  how many tasks i can carry. Plus the 2-cycle cuts x_ab + x_ba ≤ y_a;
* identical robots are ordered (see :mod:`mrta_opt.solvers.symmetry`).

Objective eq. 4: Σ r_j y_ij − Σ c_i u_i − distance_cost · Σ d_ab x_ab, maximised.

Second formulation, ``formulation="routes"`` (and the ``"auto"`` default when it fits
``max_states``): set packing over enumerated routes. For every class of identical robots,
:mod:`mrta_opt.solvers.route_enum` lists every capacity-feasible task subset with its
shortest order (exact Held–Karp), dropping subsets that are beaten by one of their own
one-task-smaller subsets; then ``max Σ v_S z_S`` s.t. each task in at most one chosen
subset and at most |class| subsets per class. Its LP relaxation is far tighter than the arc
model's and it has no robot symmetry at all; it is exact because every optimal plan is a
packing of such subsets. Beyond ``max_states`` enumeration states the arc model is used.
The route LP is solved by column generation (pricing in numpy); an incumbent from greedy
packing (or a short MIP over the best reduced-cost columns) then fixes every column whose
reduced cost shows it cannot be in a better plan, and HiGHS solves the MIP on the rest.
Both formulations are built directly on highspy (addRows/addCols).

Budget: both start from the greedy solver's plan (HiGHS ``setSolution``), so the result is
never worse than greedy, and stop at the time limit. HiGHS checks its ``time_limit`` only at
some points of its presolve (probing, on the arc model, ran 20–40 s past a 2 s limit on a
loaded machine), so with little time left probing or the whole presolve is switched off, a
MIP-interrupt callback stops HiGHS once the hard stop (``HARD_FACTOR`` × limit +
``HARD_SLACK``) has passed, and HiGHS runs in a thread that is abandoned (still
interrupted at its next check) if it has not returned by then: the run returns its
incumbent.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import ClassVar

import highspy
import numpy as np

from mrta_opt.evaluator import IndexRoutes, evaluate_indices
from mrta_opt.instance import Instance
from mrta_opt.solvers.base import (SolveResult, Trace, Unsupported, exact_size_refusal, make_params,
                                   normalise_routes)
from mrta_opt.solvers.greedy import greedy_plan
from mrta_opt.solvers.route_enum import TooManyStates, enumerate_columns
from mrta_opt.solvers.symmetry import (can_serve, canonical_order, max_tasks_per_robot, pair_fits,
                                       robot_classes)

#: HiGHS presolve rules ``presolve_rule_off`` switches off when little time is left: probing
#: (bit 15) and dual-fixing probing (bit 20), the rules that check the time limit least often.
PROBING_RULES = (1 << 15) | (1 << 20)
#: The hard stop, after which a HiGHS run that has not returned is abandoned: this × the
#: time limit + HARD_SLACK seconds after the solve started (the promise is ≤ 1.1 × + 0.5 s).
HARD_FACTOR = 1.05
HARD_SLACK = 0.25


@dataclass(frozen=True)
class MilpParams:
    #: HiGHS threads (the reference machine has 2 cores).
    threads: int = 2
    #: Relative / absolute MIP gap at which HiGHS stops and declares optimality.
    mip_rel_gap: float = 1e-7
    mip_abs_gap: float = 1e-6
    #: Order identical robots (used ones first, by smallest task served).
    symmetry_breaking: bool = True
    #: Add the 2-cycle cuts x_ab + x_ba <= y_a.
    two_cycle_cuts: bool = True
    #: "auto" (routes when enumeration fits max_states, else arcs), "routes" or "arcs".
    formulation: str = "auto"
    #: Budget of (subset, last task) states for route enumeration, over all robot classes.
    max_states: int = 3_000_000
    #: Share of the time limit route enumeration may use before "auto" switches to arcs.
    enumeration_time_share: float = 0.3
    #: Columns added per round when the route LP is solved by column generation.
    lp_batch: int = 2000
    #: When more columns survive reduced-cost fixing, first solve a MIP over this many
    #: best-reduced-cost columns (a quarter of the remaining time) for a better incumbent.
    restricted_columns: int = 5000
    #: supports() refuses instances above these sizes (the model has m·n² arc columns).
    max_tasks: int = 60
    max_arcs: int = 40_000
    #: Start from the greedy solver's plan (never return less than greedy).
    greedy_start: bool = True
    #: With fewer seconds than this left for a HiGHS run, its presolve skips probing; with
    #: fewer than ``presolve_min_time``, HiGHS runs without presolve.
    probing_min_time: float = 60.0
    presolve_min_time: float = 15.0

    def __post_init__(self) -> None:
        if not 1 <= self.threads <= 1024:
            raise ValueError("threads must lie in [1, 1024]")
        if not (0 <= self.presolve_min_time <= self.probing_min_time < math.inf):
            raise ValueError("0 <= presolve_min_time <= probing_min_time (finite) required")
        if not (0 <= self.mip_rel_gap < 1 and self.mip_abs_gap >= 0):
            raise ValueError("mip gaps must be >= 0 (relative < 1)")
        if self.formulation not in ("auto", "routes", "arcs"):
            raise ValueError("formulation must be 'auto', 'routes' or 'arcs'")


#: info["status"] of a run whose HiGHS call was abandoned at the hard stop.
ABANDONED = "HiGHS abandoned at the hard time limit"


class _Model:
    """Columns and CSR rows collected in Python, passed to HiGHS in two calls."""

    def __init__(self) -> None:
        self.cost: list[float] = []
        self.upper: list[float] = []
        self.integer: list[int] = []
        self.row_lo: list[float] = []
        self.row_hi: list[float] = []
        self.starts: list[int] = []
        self.index: list[int] = []
        self.value: list[float] = []

    def col(self, cost: float, upper: float = 1.0, integer: bool = True) -> int:
        self.cost.append(float(cost))
        self.upper.append(float(upper))
        if integer:
            self.integer.append(len(self.cost) - 1)
        return len(self.cost) - 1

    def row(self, terms, lo: float, hi: float) -> None:
        self.starts.append(len(self.index))
        for c, v in terms:
            self.index.append(c)
            self.value.append(float(v))
        self.row_lo.append(lo)
        self.row_hi.append(hi)

    def to_highs(self, h: highspy.Highs) -> None:
        nc = len(self.cost)
        h.addCols(nc, np.array(self.cost), np.zeros(nc), np.array(self.upper), 0,
                  np.array([], dtype=np.int32), np.array([], dtype=np.int32), np.array([]))
        if self.integer:
            idx = np.array(self.integer, dtype=np.int32)
            h.changeColsIntegrality(len(idx), idx,
                                    np.array([highspy.HighsVarType.kInteger] * len(idx)))
        h.addRows(len(self.row_lo), np.array(self.row_lo), np.array(self.row_hi), len(self.index),
                  np.array(self.starts, dtype=np.int32), np.array(self.index, dtype=np.int32),
                  np.array(self.value))
        h.changeObjectiveSense(highspy.ObjSense.kMaximize)


class MilpSolver:
    name: ClassVar[str] = "milp"
    description: ClassVar[str] = ("certified exact MILP on HiGHS: task-set packing per robot class, "
                                   "per-robot arc-flow model when the sets are too many")
    params_type: ClassVar[type] = MilpParams
    warm_start: ClassVar[bool] = True

    def supports(self, instance: Instance, params: MilpParams | None = None) -> str | None:
        p = params or MilpParams()
        return exact_size_refusal("milp", instance, p.max_tasks, p.max_arcs)

    def solve(self, instance: Instance, *, time_limit: float, seed: int, params=None,
              initial: IndexRoutes | None = None) -> SolveResult:
        t0 = time.perf_counter()
        p = make_params(MilpParams, params)
        trace = Trace(instance, start=t0)
        n, m = instance.n, instance.m
        if n == 0 or m == 0:
            trace.offer(tuple(() for _ in range(m)), 0.0)
            return trace.result(optimal=True, bound=0.0, info={"status": "trivial"})
        trace.offer(tuple(() for _ in range(m)), 0.0)
        if initial is not None:
            init = normalise_routes(instance, initial)
            if evaluate_indices(instance, init).feasible:
                trace.offer(init)
        if p.greedy_start:
            trace.offer(greedy_plan(instance, t0 + time_limit))  # what greedy would return

        if p.formulation != "arcs":
            try:
                return self._solve_routes(instance, p, trace, time_limit, seed, initial)
            except TooManyStates as exc:
                if p.formulation == "routes":
                    raise Unsupported("params.formulation", f"route enumeration too large: {exc}") from None
        return self._solve_arcs(instance, p, trace, time_limit, seed, initial)

    @staticmethod
    def _highs(p: MilpParams, seed: int):
        # the public highspy.Highs constructor calls a HiGHS method (enableCallbacks) before any
        # option can be set, which prints the licence banner to stdout; solvers never print,
        # and no callbacks are used here, so build the core object and silence it first
        h = highspy._core._Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("threads", int(p.threads))
        h.setOptionValue("random_seed", int(seed) % (2**31))
        h.setOptionValue("mip_rel_gap", float(p.mip_rel_gap))
        h.setOptionValue("mip_abs_gap", float(p.mip_abs_gap))
        return h

    @staticmethod
    def _execute(h, trace: Trace, time_limit: float, p: MilpParams) -> bool:
        """``h.run()`` within what is left of the time limit; False if it was abandoned at the
        hard stop (then ``h`` must not be touched again: HiGHS may still be running)."""
        left = time_limit - trace.elapsed()
        if left < p.presolve_min_time:
            h.setOptionValue("presolve", "off")
        elif left < p.probing_min_time:
            h.setOptionValue("presolve_rule_off", PROBING_RULES)
        h.setOptionValue("time_limit", max(0.01, left))
        hard = trace.start + HARD_FACTOR * time_limit + HARD_SLACK
        stop = threading.Event()

        def interrupt(kind, message, data_out, data_in, user_data) -> None:
            if data_in is not None and (stop.is_set() or time.perf_counter() > hard):
                data_in.user_interrupt = True

        h.setCallback(interrupt, None)
        h.startCallback(highspy.cb.HighsCallbackType.kCallbackMipInterrupt)
        # the thread keeps h (and the callback) alive if it is abandoned
        worker = threading.Thread(target=h.run, name="mrta-milp-highs", daemon=True)
        worker.start()
        worker.join(max(0.0, hard - time.perf_counter()))
        if worker.is_alive():
            stop.set()  # HiGHS stops at its next interrupt check; its result is not waited for
            return False
        return True

    @classmethod
    def _run(cls, h, trace: Trace, time_limit: float, start: np.ndarray | None, p: MilpParams):
        """Run HiGHS within what is left of the time limit; (status, info, col values or None).
        status is None when the run was abandoned at the hard stop."""
        if start is not None:
            sol = highspy.HighsSolution()
            sol.col_value = list(start)
            sol.value_valid = True
            h.setSolution(sol)
        if not cls._execute(h, trace, time_limit, p):
            return None, None, None
        status, info = h.getModelStatus(), h.getInfo()
        values = np.asarray(h.getSolution().col_value) if info.primal_solution_status == 2 else None
        return status, info, values

    @staticmethod
    def _finish(h, trace: Trace, status, info, routes, extra: dict) -> SolveResult:
        if routes is not None:
            trace.offer(routes)
        else:
            trace.offer(tuple(() for _ in range(trace.instance.m)), 0.0)
        total = float(trace.instance.reward.sum())  # trivial bound: every cost is >= 0
        if status is None:
            return trace.result(optimal=False, bound=max(total, trace.best_value),
                                info={"status": ABANDONED, "nodes": 0, **extra})
        bound = float(info.mip_dual_bound)
        bound = min(total, bound) if math.isfinite(bound) else total
        bound = max(bound, trace.best_value)
        return trace.result(optimal=status == highspy.HighsModelStatus.kOptimal, bound=bound, info={
            "status": h.modelStatusToString(status), "mip_gap": float(info.mip_gap),
            "nodes": int(info.mip_node_count), **extra})

    def _solve_routes(self, instance, p, trace, time_limit, seed, initial) -> SolveResult:
        n, m = instance.n, instance.m
        classes = robot_classes(instance)
        budget = p.max_states
        deadline = trace.start + p.enumeration_time_share * time_limit
        cols_of = []
        for cls in classes:
            cols = enumerate_columns(instance, cls[0], budget, deadline)
            budget -= cols.states
            cols_of.append(cols)
        value = np.concatenate([c.value for c in cols_of])
        masks = np.concatenate([c.masks for c in cols_of])
        klass = np.concatenate([np.full(len(c.masks), q, dtype=np.int64) for q, c in enumerate(cols_of)])
        local = np.concatenate([np.arange(len(c.masks)) for c in cols_of])
        member = ((masks[:, None] >> np.arange(n)) & 1).astype(bool)
        limit = np.array([len(cls) for cls in classes], dtype=float)
        extra = {"formulation": "routes", "columns": int(len(value))}

        def plan(selected) -> list[list[int]]:
            routes = [[] for _ in range(m)]
            free = [list(cls) for cls in classes]
            for k in selected:
                routes[free[klass[k]].pop(0)] = cols_of[klass[k]].order(int(local[k]), n)
            return routes

        if len(value) == 0:
            trace.offer(tuple(() for _ in range(m)), 0.0)
            return trace.result(optimal=True, bound=0.0, info={"status": "Optimal", **extra})
        # 1. LP relaxation and its duals, by column generation over the enumerated columns
        #    (HiGHS's simplex is slow on 10^5 columns; pricing them in numpy is not). For any
        #    packing x and duals pi, sigma >= 0: value(x) <= dual_obj + sum of rc over x, so
        #    dual_obj + (the n largest positive rc) is a valid bound at every iteration, and
        #    columns with very negative rc can be fixed to 0 below.
        nrow = n + len(limit)
        active = np.argsort(-value, kind="stable")[:p.lp_batch]
        while True:
            h = self._packing(p, seed, value[active], member[active], klass[active], limit, integer=False)
            finished = self._execute(h, trace, time_limit, p)
            duals = np.asarray(h.getSolution().row_dual) if finished else np.zeros(0)
            if len(duals) != nrow:
                duals = np.zeros(nrow)
            elif duals.sum() < 0:
                duals = -duals  # HiGHS's sign convention for a maximisation
            duals = np.maximum(duals, 0.0)
            pi, sigma = duals[:n], duals[n:]
            rc = value - member @ pi - sigma[klass]
            if not finished or h.getModelStatus() != highspy.HighsModelStatus.kOptimal \
                    or trace.elapsed() >= time_limit:
                break
            rc_new = rc.copy()
            rc_new[active] = -np.inf
            new = np.flatnonzero(rc_new > 1e-9)
            if len(new) == 0:
                break
            new = new[np.argsort(-rc_new[new], kind="stable")[:p.lp_batch]]
            active = np.concatenate([active, new])
        dual_obj = float(pi.sum() + sigma @ limit)
        pos = float(np.sort(np.maximum(rc, 0.0))[-n:].sum())
        lp_bound = dual_obj + pos
        # 2. incumbent: greedy packings (by reduced cost, by value) and the initial plan
        best_sel, best_val = [], 0.0
        for order in (np.lexsort((-value, -rc)), np.argsort(-value, kind="stable")):
            sel, val = self._greedy(order, masks, klass, value, limit)
            if val > best_val:
                best_sel, best_val = sel, val
        # the incumbent from solve() (greedy, initial) as columns, when each of its routes is one
        known = self._as_columns(trace.best_routes, classes, masks, klass)
        if known is not None and value[known].sum() > best_val:
            best_sel, best_val = known, float(value[known].sum())
        trace.offer(plan(best_sel), best_val)
        lb = max(best_val, trace.best_value)
        tol = 1e-7 * (1.0 + abs(lb))
        keep = np.flatnonzero(rc >= lb - lp_bound - tol)
        out_of_time = trace.elapsed() >= time_limit
        if len(keep) > p.restricted_columns and not out_of_time:
            # greedy was too weak to fix many columns: a short MIP over the columns of best
            # reduced cost usually finds a near-optimal plan, which then fixes most of the rest
            top = np.union1d(np.argsort(-rc, kind="stable")[:p.restricted_columns],
                             np.asarray(best_sel, dtype=np.int64))
            hr = self._packing(p, seed, value[top], member[top], klass[top], limit, integer=True)
            budget = trace.start + min(time_limit, trace.elapsed() + 0.25 * (time_limit - trace.elapsed()))
            _, _, vals = self._run(hr, trace, budget - trace.start, np.isin(top, best_sel).astype(float), p)
            if vals is not None:
                sel = top[np.flatnonzero(vals > 0.5)]
                if value[sel].sum() > best_val:
                    best_sel, best_val = [int(k) for k in sel], float(value[sel].sum())
                    trace.offer(plan(best_sel), best_val)
            lb = max(best_val, trace.best_value)
            keep = np.flatnonzero(rc >= lb - lp_bound - tol)
        # 3. keep only columns that can be in a plan at least as good as the incumbent
        keep = np.union1d(keep, np.asarray(best_sel, dtype=np.int64))
        extra["kept_columns"] = int(len(keep))
        if lp_bound <= lb + max(p.mip_abs_gap, p.mip_rel_gap * abs(lb)):
            return trace.result(optimal=True, bound=max(lb, lp_bound),
                                info={"status": "Optimal", "mip_gap": 0.0, "nodes": 0, **extra})
        if trace.elapsed() >= time_limit:
            bound = max(min(lp_bound, float(instance.reward.sum())), trace.best_value)
            return trace.result(optimal=False, bound=bound,
                                info={"status": "Time limit reached", "nodes": 0, **extra})
        h = self._packing(p, seed, value[keep], member[keep], klass[keep], limit, integer=True)
        start = np.isin(keep, best_sel).astype(float)
        status, info, values = self._run(h, trace, time_limit, start, p)
        if status is None:
            bound = max(min(lp_bound, float(instance.reward.sum())), trace.best_value)
            return trace.result(optimal=False, bound=bound, info={"status": ABANDONED, "nodes": 0, **extra})
        routes = None if values is None else plan(keep[np.flatnonzero(values > 0.5)])
        if routes is not None:
            trace.offer(routes)
        # removed columns only appear in plans worse than lb, so the bound is over kept ones
        bound = float(info.mip_dual_bound)
        bound = min(lp_bound, max(bound, lb)) if math.isfinite(bound) else lp_bound
        bound = max(min(bound, float(instance.reward.sum())), trace.best_value)
        return trace.result(optimal=status == highspy.HighsModelStatus.kOptimal, bound=bound, info={
            "status": h.modelStatusToString(status), "mip_gap": float(info.mip_gap),
            "nodes": int(info.mip_node_count), **extra})

    @staticmethod
    def _as_columns(routes, classes, masks, klass) -> list[int] | None:
        """The column of each non-empty route (same task set, same robot class), or None
        when one of them is not a column (e.g. a subset dropped as dominated)."""
        of_robot = {i: q for q, cls in enumerate(classes) for i in cls}
        sel = []
        for i, r in enumerate(routes):
            if not r:
                continue
            mk = sum(1 << int(j) for j in r)
            hit = np.flatnonzero((masks == mk) & (klass == of_robot[i]))
            if len(hit) == 0:
                return None
            sel.append(int(hit[0]))
        return sel

    @staticmethod
    def _greedy(order, masks, klass, value, limit) -> tuple[list[int], float]:
        used, left, sel, total = 0, limit.copy(), [], 0.0
        for k in order:
            if value[k] <= 0:
                continue
            mk = int(masks[k])
            if mk & used or left[klass[k]] < 1:
                continue
            used |= mk
            left[klass[k]] -= 1
            sel.append(int(k))
            total += float(value[k])
        return sel, total

    def _packing(self, p, seed, value, member, klass, limit, *, integer: bool) -> highspy.Highs:
        """Set packing: each task in at most one column, at most |class| columns per class."""
        n = member.shape[1]
        h = self._highs(p, seed)
        # HiGHS presolve and MIP heuristics crawl on tens of thousands of set-packing columns,
        # while the model has only n + classes rows: neither is needed
        h.setOptionValue("presolve", "off")
        nrow = n + len(limit)
        empty_i, empty_f = np.array([], dtype=np.int32), np.array([], dtype=float)
        h.addRows(nrow, np.full(nrow, -highspy.kHighsInf), np.concatenate([np.ones(n), limit]), 0,
                  np.zeros(nrow, dtype=np.int32), empty_i, empty_f)
        cols, tasks = np.nonzero(member)
        c_all = np.concatenate([cols, np.arange(len(value))])
        r_all = np.concatenate([tasks, n + klass])
        order = np.argsort(c_all, kind="stable")
        c_all, r_all = c_all[order], r_all[order]
        starts = np.searchsorted(c_all, np.arange(len(value))).astype(np.int32)
        upper = np.ones(len(value)) if integer else np.full(len(value), highspy.kHighsInf)
        h.addCols(len(value), value.astype(float), np.zeros(len(value)), upper, len(r_all), starts,
                  r_all.astype(np.int32), np.ones(len(r_all)))
        if integer:
            idx = np.arange(len(value), dtype=np.int32)
            h.changeColsIntegrality(len(idx), idx, np.array([highspy.HighsVarType.kInteger] * len(idx)))
        h.changeObjectiveSense(highspy.ObjSense.kMaximize)
        return h

    def _solve_arcs(self, instance, p, trace, time_limit, seed, initial) -> SolveResult:
        n, m = instance.n, instance.m
        dc = instance.distance_cost
        rt, tt = instance.robot_task_dist, instance.task_task_dist
        serve = can_serve(instance)
        pairs = pair_fits(instance)
        qmax = max_tasks_per_robot(instance)
        mod = _Model()
        y: dict[tuple[int, int], int] = {}
        u: list[int] = []
        x: dict[tuple[int, int, int], int] = {}   # -1 = start (as tail) / sink (as head)
        f: dict[tuple[int, int, int], int] = {}
        for i in range(m):
            u.append(mod.col(-instance.activation_cost[i]))
            tasks = [j for j in range(n) if serve[i, j]]
            q = max(1, int(qmax[i]))
            for j in tasks:
                y[i, j] = mod.col(instance.reward[j])
                x[i, -1, j] = mod.col(-dc * rt[i, j])
                x[i, j, -1] = mod.col(-dc * rt[i, j] if instance.return_to_start else 0.0)
                f[i, -1, j] = mod.col(0.0, upper=q, integer=False)
            for a in tasks:
                for b in tasks:
                    if a != b and pairs[i, a, b] and q > 1:
                        x[i, a, b] = mod.col(-dc * tt[a, b])
                        f[i, a, b] = mod.col(0.0, upper=q - 1, integer=False)
            mod.row([(x[i, -1, j], 1) for j in tasks] + [(u[i], -1)], 0, 0)
            for j in tasks:
                ins = [(x[i, a, j], 1) for a in [-1, *tasks] if (i, a, j) in x]
                outs = [(x[i, j, b], 1) for b in [*tasks, -1] if (i, j, b) in x]
                mod.row(ins + [(y[i, j], -1)], 0, 0)
                mod.row(outs + [(y[i, j], -1)], 0, 0)
                mod.row([(y[i, j], 1), (u[i], -1)], -math.inf, 0)
                fin = [(f[i, a, j], 1) for a in [-1, *tasks] if (i, a, j) in f]
                fout = [(f[i, j, b], -1) for b in tasks if (i, j, b) in f]
                mod.row(fin + fout + [(y[i, j], -1)], 0, 0)
            for (ii, a, b), fc in f.items():
                if ii != i:
                    continue
                cap = q if a == -1 else q - 1
                mod.row([(fc, 1), (x[i, a, b], -cap)], -math.inf, 0)
                mod.row([(fc, 1), (x[i, a, b], -1)], 0, math.inf)
                if p.two_cycle_cuts and a != -1 and a < b and (i, b, a) in x:
                    mod.row([(x[i, a, b], 1), (x[i, b, a], 1), (y[i, a], -1)], -math.inf, 0)
                    mod.row([(x[i, a, b], 1), (x[i, b, a], 1), (y[i, b], -1)], -math.inf, 0)
            for kk in range(instance.k):
                d = instance.demand[tasks, kk]
                if d.sum() > instance.capacity[i, kk]:
                    mod.row([(y[i, j], instance.demand[j, kk]) for j in tasks if instance.demand[j, kk] > 0]
                            + [(u[i], -instance.capacity[i, kk])], -math.inf, 0)
        for j in range(n):
            cols = [(y[i, j], 1) for i in range(m) if (i, j) in y]
            if len(cols) > 1:
                mod.row(cols, -math.inf, 1)
        if p.symmetry_breaking:
            for cls in robot_classes(instance):
                for prev, cur in zip(cls, cls[1:]):
                    mod.row([(u[cur], 1), (u[prev], -1)], -math.inf, 0)
                    for j in range(n):
                        if (cur, j) in y:
                            earlier = [(y[prev, q], -1) for q in range(j) if (prev, q) in y]
                            mod.row([(y[cur, j], 1)] + earlier, -math.inf, 0)

        extra = {"formulation": "arcs", "columns": len(mod.cost), "rows": len(mod.row_lo)}
        if trace.elapsed() >= time_limit:  # building the model used up the budget
            return self._finish(None, trace, None, None, None, extra)
        h = self._highs(p, seed)
        mod.to_highs(h)
        start = None
        if any(trace.best_routes):  # the incumbent from solve(): greedy or initial
            init = trace.best_routes
            if p.symmetry_breaking:
                init = canonical_order(instance, init)
            start = self._start(instance, init, len(mod.cost), y, u, x, f)
        status, info, values = self._run(h, trace, time_limit, start, p)
        routes = None if values is None else self._routes(instance, values, y, x)
        return self._finish(h, trace, status, info, routes, extra)

    @staticmethod
    def _routes(instance: Instance, val: np.ndarray, y, x) -> list[list[int]]:
        routes = []
        for i in range(instance.m):
            route, cur = [], -1
            while True:
                nxt = next((b for b in range(instance.n)
                            if (i, cur, b) in x and val[x[i, cur, b]] > 0.5 and b not in route), None)
                if nxt is None:
                    break
                route.append(nxt)
                cur = nxt
            routes.append(route)
        return routes

    @staticmethod
    def _start(instance, routes, ncol, y, u, x, f) -> np.ndarray | None:
        val = np.zeros(ncol)
        for i, r in enumerate(routes):
            if not r:
                continue
            val[u[i]] = 1
            seq = [-1, *r, -1]
            for pos, (a, b) in enumerate(zip(seq, seq[1:])):
                if (i, a, b) not in x:
                    return None  # the initial plan uses an arc this model excludes
                val[x[i, a, b]] = 1
                if b != -1:
                    val[y[i, b]] = 1
                    val[f[i, a, b]] = len(r) - pos
        return val
