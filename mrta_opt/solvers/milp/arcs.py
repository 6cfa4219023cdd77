"""The MILP's per-robot arc-flow model (``formulation="arcs"``, and ``"auto"`` beyond the route
enumeration's budget).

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
"""

from __future__ import annotations

import math

import numpy as np

from mrta_opt.routes.arcs import follow_arcs
from mrta_opt.budget import MaxRuntime
from mrta_opt.solvers.milp import highs as hi
from mrta_opt.solvers.base import SolveResult
from mrta_opt.solvers.symmetry import can_serve, canonical_order, max_tasks_per_robot, pair_fits, robot_classes


def solve_arcs(instance, p, trace, budget: MaxRuntime, seed) -> SolveResult:
    n, m = instance.n, instance.m
    dc = instance.distance_cost
    rt, tt = instance.robot_task_dist, instance.task_task_dist
    serve = can_serve(instance)
    pairs = pair_fits(instance)
    qmax = max_tasks_per_robot(instance)
    mod = hi.Model()
    y: dict[tuple[int, int], int] = {}
    u: list[int] = []
    x: dict[tuple[int, int, int], int] = {}  # -1 = start (as tail) / sink (as head)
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
                mod.row(
                    [(y[i, j], instance.demand[j, kk]) for j in tasks if instance.demand[j, kk] > 0]
                    + [(u[i], -instance.capacity[i, kk])],
                    -math.inf,
                    0,
                )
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
    if budget.expired():  # building the model used up the budget
        return hi.finish(None, trace, None, None, None, extra)
    h = hi.highs(p, seed)
    mod.to_highs(h)
    start = None
    if any(trace.best_routes):  # the incumbent from solve(): greedy or initial
        init = trace.best_routes
        if p.symmetry_breaking:
            init = canonical_order(instance, init)
        start = _start(instance, init, len(mod.cost), y, u, x, f)
    status, info, values = hi.run(h, budget, start, p)
    routes = None if values is None else follow_arcs(m, n, x, lambda c: values[c] > 0.5)
    return hi.finish(h, trace, status, info, routes, extra)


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
