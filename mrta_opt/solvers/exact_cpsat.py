"""Certified exact solver with OR-Tools CP-SAT: one circuit per robot.

Robot i's graph has node 0 (its start, the depot) and one node per task it can carry. The
circuit literal of arc 0→j is "j is i's first task", j→0 is "j is its last" (free for open
paths, the return leg when ``return_to_start``), a task's self-loop is "i does not serve it"
and the depot self-loop is "i is unused" (so the activation cost sits on its negation).
Tasks are served at most once, capacity is a K-row knapsack per robot, and identical robots
are ordered (see :mod:`mrta_opt.solvers.symmetry`).

CP-SAT needs integer coefficients: the instance goes through the toolkit's one integer scaling
(:func:`mrta_opt.solvers.scaling.scale_instance`, as for OR-Tools and PyVRP). When rewards,
activation costs and distance_cost × legs are integers (VRPLIB ``nint`` data) the model is
exact; otherwise they are scaled by ``params.scale`` and rounded. The reported bound then adds
the worst-case rounding error (over the model's terms, :func:`_model_slack`), so it stays an
upper bound on the true float optimum, and CP-SAT's OPTIMAL is reported optimal only when that
bound meets the plan within the proof tolerance (:func:`mrta_opt.tolerances.proven`; not so
for an objective near 0 on float data, whose slack is then above 1e-6); a
:class:`~mrta_opt.solvers.scaling.ScalingWarning` is raised when that error exceeds
``precision_tol`` (relative to the total reward). Fractional demands round up and capacities
down, so every plan the model allows fits in floats too.

Budget: the search is hinted with the greedy solver's plan (or ``initial``, when better),
which is also the first incumbent, so the result is never worse than greedy; CP-SAT gets what
is left of the time limit after the model is built, and a timer calls ``StopSearch`` at the
hard stop (:data:`mrta_opt.budget.HARD_STOP`) should it overrun.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from ortools.sat.python import cp_model

from mrta_opt.budget import HARD_STOP, MaxRuntime
from mrta_opt.evaluator import IndexRoutes
from mrta_opt.instance import Instance
from mrta_opt.routes.arcs import follow_arcs
from mrta_opt.solvers import backend_log
from mrta_opt.solvers.base import SolveResult, Trace, exact_size_refusal, make_params
from mrta_opt.solvers.incumbent import open_exact
from mrta_opt.solvers.scaling import scale_instance
from mrta_opt.solvers.symmetry import can_serve, canonical_order, pair_fits, robot_classes
from mrta_opt.tolerances import proven


@dataclass(frozen=True)
class CpSatParams:
    #: Parallel search workers (None: CP-SAT's own default, one per core).
    num_workers: int | None = None
    #: Integer scale for float costs (ignored when the data are already integral).
    scale: float = 1e6
    #: Warn when the worst-case rounding error exceeds this fraction of the total reward.
    precision_tol: float = 1e-6
    #: Order identical robots (used ones first, by smallest task served).
    symmetry_breaking: bool = True
    #: CP-SAT linearization level (2 adds the circuit's LP relaxation with cuts).
    linearization_level: int = 2
    #: supports() refuses instances above these sizes (the model has m·n² arc literals).
    max_tasks: int = 60
    max_arcs: int = 40_000
    #: Reproducible mode: a budget in CP-SAT's deterministic time units with its portfolio
    #: interleaved deterministically (``interleave_search``); the wall-clock time limit stays
    #: as a cap (if the cap binds first, the run is no longer reproducible). None = wall clock.
    deterministic_time: float | None = None
    #: Hint (and start from) the greedy solver's plan: never return less than greedy.
    greedy_start: bool = True
    #: CP-SAT's own search log (``log_search_progress``) on stderr.
    log: bool = False

    def __post_init__(self) -> None:
        if self.deterministic_time is not None and not self.deterministic_time > 0:
            raise ValueError("deterministic_time must be > 0 or null")
        if self.num_workers is not None and not 1 <= self.num_workers <= 1024:
            raise ValueError("num_workers must lie in [1, 1024]")
        if not (self.scale >= 1):
            raise ValueError("scale must be >= 1")


class _Incumbents(cp_model.CpSolverSolutionCallback):
    """Feeds every improving CP-SAT solution to the anytime trace."""

    def __init__(self, extract, trace: Trace):
        super().__init__()
        self._extract = extract
        self._trace = trace

    def on_solution_callback(self) -> None:
        self._trace.offer(self._extract(self.BooleanValue))


class CpSatSolver:
    name: ClassVar[str] = "cpsat"
    description: ClassVar[str] = "certified exact: OR-Tools CP-SAT, one circuit per robot"
    params_type: ClassVar[type[CpSatParams]] = CpSatParams
    warm_start: ClassVar[bool] = True
    #: CP-SAT's parallel portfolio under a wall-clock limit is not reproducible (which
    #: incumbent, even which of several optima, depends on thread timing); set
    #: ``params.deterministic_time`` for reproducible runs.
    deterministic: ClassVar[bool] = False

    def supports(self, instance: Instance, params: CpSatParams | None = None) -> str | None:
        p = params or CpSatParams()
        return exact_size_refusal("cpsat", instance, p.max_tasks, p.max_arcs)

    def solve(
        self,
        instance: Instance,
        *,
        time_limit: float,
        seed: int,
        params: CpSatParams | None = None,
        initial: IndexRoutes | None = None,
    ) -> SolveResult:
        budget = MaxRuntime(time_limit)
        p = make_params(CpSatParams, params)
        trace = Trace(instance, start=budget.start)
        done = open_exact(trace, initial, p.greedy_start, budget)
        if done is not None:
            return done
        n, m = instance.n, instance.m

        sc = scale_instance(instance, p.scale, p.precision_tol)
        scale, exact, rounding = sc.scale, sc.money_error == 0.0, sc.money_error * sc.scale
        reward, act, rt_i, tt_i = sc.reward, sc.activation, sc.start_task, sc.task_task
        back_i = rt_i if instance.return_to_start else np.zeros_like(rt_i)
        demand, capacity = sc.demand, sc.capacity  # demands rounded up, capacities down
        serve = can_serve(instance)
        pairs = pair_fits(instance)
        rounding = min(rounding, _model_slack(instance, sc, serve, pairs))

        model = cp_model.CpModel()
        v = {}  # (i, j) -> serves
        u = []  # robot used
        arcs = {}  # (i, a, b) -> literal, a/b = -1 for the depot
        obj = []
        for i in range(m):
            ui = model.NewBoolVar(f"u{i}")
            u.append(ui)
            tasks = [j for j in range(n) if serve[i, j]]
            node = {j: q + 1 for q, j in enumerate(tasks)}
            circuit = [(0, 0, ui.Not())]
            for j in tasks:
                vij = model.NewBoolVar(f"v{i}_{j}")
                v[i, j] = vij
                model.AddImplication(vij, ui)
                circuit.append((node[j], node[j], vij.Not()))
                first = model.NewBoolVar(f"s{i}_{j}")
                last = model.NewBoolVar(f"e{i}_{j}")
                arcs[i, -1, j], arcs[i, j, -1] = first, last
                circuit += [(0, node[j], first), (node[j], 0, last)]
                obj += [reward[j] * vij, -rt_i[i, j] * first, -back_i[i, j] * last]
                for b in tasks:
                    if b != j and pairs[i, j, b]:
                        lit = model.NewBoolVar(f"x{i}_{j}_{b}")
                        arcs[i, j, b] = lit
                        circuit.append((node[j], node[b], lit))
                        obj.append(-tt_i[j, b] * lit)
            model.AddCircuit(circuit)
            obj.append(-act[i] * ui)
            for kk in range(instance.k):
                terms = [(int(demand[j, kk]), v[i, j]) for j in tasks if demand[j, kk] > 0]
                if sum(c for c, _ in terms) > capacity[i, kk]:
                    model.Add(sum(c * x for c, x in terms) <= int(capacity[i, kk]))
        for j in range(n):
            lits = [v[i, j] for i in range(m) if (i, j) in v]
            if len(lits) > 1:
                model.AddAtMostOne(lits)
        if p.symmetry_breaking:
            for cls in robot_classes(instance):
                for prev, cur in zip(cls, cls[1:]):
                    model.AddImplication(u[cur], u[prev])
                    for j in range(n):
                        if (cur, j) in v:
                            earlier = [v[prev, q] for q in range(j) if (prev, q) in v]
                            model.AddBoolOr(earlier + [v[cur, j].Not()])
        model.Maximize(sum(obj))

        if any(trace.best_routes):  # greedy or initial, whichever is better
            start = trace.best_routes
            if p.symmetry_breaking:
                start = canonical_order(instance, start)
            self._hint(model, instance, start, v, u, arcs)

        def extract(value) -> list[list[int]]:
            return follow_arcs(m, n, arcs, value)

        solver = cp_model.CpSolver()
        solver.parameters.max_time_in_seconds = max(0.01, budget.remaining())
        if p.num_workers is not None:
            solver.parameters.num_workers = p.num_workers
        solver.parameters.random_seed = int(seed) % (2**31)
        solver.parameters.linearization_level = p.linearization_level
        if p.deterministic_time is not None:
            solver.parameters.interleave_search = True
            solver.parameters.max_deterministic_time = float(p.deterministic_time)
        solver.parameters.log_search_progress = bool(p.log)
        solver.parameters.log_to_stdout = False  # the log (if any) goes to the callback: stderr
        if p.log:
            solver.log_callback = backend_log.stderr_line
        watchdog = threading.Timer(budget.hard_stop(HARD_STOP).remaining(), solver.StopSearch)
        watchdog.daemon = True
        watchdog.start()
        try:
            status = solver.Solve(model, _Incumbents(extract, trace))
        finally:
            watchdog.cancel()
        found = status in (cp_model.OPTIMAL, cp_model.FEASIBLE)
        if found:
            trace.offer(extract(solver.BooleanValue))
        bound_int = solver.BestObjectiveBound()
        # without any solution CP-SAT's bound field may be unset (0): fall back to the trivial
        # bound, total reward (every cost is >= 0)
        bound = float(instance.reward.sum())
        if found and math.isfinite(bound_int):
            # integer objective: floor the bound before adding the rounding slack back
            bound = min(bound, (math.floor(bound_int + 1e-9) + rounding) / scale)
        bound = max(bound, trace.best_value)
        # OPTIMAL is CP-SAT's proof for the scaled model; the float optimum is proven only when
        # the bound (rounding slack included) meets the incumbent (tolerances.proven)
        optimal = proven(bound, trace.best_value)
        said = solver.StatusName(status)
        if status == cp_model.OPTIMAL and not optimal:
            said = "OPTIMAL for the scaled model; the rounding slack leaves a gap"
        info = {
            "status": said,
            "scale": scale,
            "exact_scaling": exact,
            "rounding_error_bound": rounding / scale,
            "wall_time": solver.WallTime(),
            "branches": solver.NumBranches(),
        }
        return trace.result(optimal=optimal, bound=bound, info=info)

    @staticmethod
    def _hint(model, instance, routes, v, u, arcs) -> None:
        used = {(i, j) for i, r in enumerate(routes) for j in r}
        arc_on = set()
        for i, r in enumerate(routes):
            seq = [-1, *r, -1] if r else []
            arc_on |= {(i, a, b) for a, b in zip(seq, seq[1:])}
        if not all(a in arcs for a in arc_on) or not used <= set(v):
            return  # the initial plan uses arcs this model excludes (e.g. capacity): no hint
        for key, lit in v.items():
            model.AddHint(lit, key in used)
        for i, ui in enumerate(u):
            model.AddHint(ui, bool(routes[i]))
        for key, lit in arcs.items():
            model.AddHint(lit, key in arc_on)


def _model_slack(instance: Instance, sc, serve: np.ndarray, pairs: np.ndarray) -> float:
    """How much more than its scaled objective / scale a plan of this model can truly be worth
    (scaled units): the scaler's worst case (:attr:`~mrta_opt.solvers.scaling.ScaledInstance.money_error`)
    counted one way only (rewards rounded down, costs rounded up) and over the terms present
    (tasks some robot can serve, robots that can serve one, legs between them); a model with
    nothing to serve has no slack at all."""
    if not serve.any():
        return 0.0
    dc, scale = instance.distance_cost, sc.scale
    tasks, robots = serve.any(0), serve.any(1)
    up_st = (sc.start_task - scale * dc * instance.robot_task_dist)[serve]  # leg cost rounded up
    up_tt = (sc.task_task - scale * dc * instance.task_task_dist)[pairs.any(0)]
    up_leg = max(0.0, float(up_st.max(initial=0.0)), float(up_tt.max(initial=0.0)))
    down_rew = np.maximum(0.0, scale * instance.reward - sc.reward)[tasks].sum()  # reward rounded down
    up_act = np.maximum(0.0, sc.activation - scale * instance.activation_cost)[robots].sum()
    return float((tasks.sum() + robots.sum()) * up_leg + down_rew + up_act)
