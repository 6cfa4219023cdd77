"""A fast, valid upper bound on the static optimum (eq. 4): an LP relaxation solved by HiGHS via cvxpy.

Not a solver (nothing to register): reports and benchmarks use it as the reference of last
resort when no certified optimum is known.

Variables per robot i and task j it can carry: ``y_ij`` (serves), ``f_ij`` (j is i's first
task), ``l_ij`` (j is its last), ``u_i`` (used), all relaxed to [0, 1]. Constraints:
Σ_i y_ij ≤ 1, y_ij ≤ u_i, K knapsack rows Σ_j t_jk y_ij ≤ a_ik u_i, f ≤ y, l ≤ y,
Σ_j f_ij = Σ_j l_ij = u_i. Path length of robot i is bounded below by a variable L_i with

* L_i ≥ Σ_j [d(s_i, j) f_ij + p_ij (y_ij − f_ij)] (+ Σ_j d(j, s_i) l_ij if closed) — every
  served task is entered exactly once, the first from the start, the others from another
  task, which costs at least p_ij = min over tasks j' that fit i together with j of d(j', j);
* L_i ≥ Σ_j p_ij (y_ij − l_ij) + (closed: Σ_j d(j, s_i) l_ij) + Σ_j d(s_i, j) f_ij·[closed]
  — the same counted on leaving arcs (every task but the last is left towards another).

Every integer plan satisfies all rows with L_i its true length, so the LP optimum is ≥ the
optimum; a tiny relative slack covers LP solver tolerances.
"""

from __future__ import annotations

import contextlib
import os
import sys

import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from mrta_opt.instance import Instance
from mrta_opt.solvers.symmetry import can_serve, pair_fits

#: Relative slack added to the LP value against solver tolerances.
SAFETY = 1e-7


@dataclass(frozen=True)
class RelaxationBound:
    value: float
    #: ``[m, n]`` fractional assignment and ``[m]`` robot use of the LP optimum.
    y: np.ndarray
    u: np.ndarray
    status: str
    seconds: float


def lp_relaxation(instance: Instance) -> RelaxationBound:
    """Solve the relaxation; ``value`` is a valid upper bound on the optimum of eq. 4."""
    t0 = time.perf_counter()
    m, n = instance.m, instance.n
    if m == 0 or n == 0:
        return RelaxationBound(0.0, np.zeros((m, n)), np.zeros(m), "trivial", 0.0)
    serve = can_serve(instance).astype(float)
    pairs = pair_fits(instance)
    idx = np.arange(n)
    pairs[:, idx, idx] = False
    # p[i, j]: shortest leg into j from another task j' that i can carry together with j
    into = np.where(pairs, instance.task_task_dist[None, :, :], np.inf).min(axis=1)
    alone = ~np.isfinite(into)  # j can only be i's single task
    into = np.where(alone, 0.0, into)
    start = instance.robot_task_dist
    dc = instance.distance_cost
    closed = instance.return_to_start

    y = cp.Variable((m, n), nonneg=True)
    f = cp.Variable((m, n), nonneg=True)
    last = cp.Variable((m, n), nonneg=True)
    u = cp.Variable(m, nonneg=True)
    length = cp.Variable(m, nonneg=True)
    u_col = cp.reshape(u, (m, 1), order="C")
    cons = [
        u <= 1,
        y <= serve,
        cp.sum(y, axis=0) <= 1,
        y <= u_col @ np.ones((1, n)),
        y @ instance.demand <= cp.multiply(instance.capacity, u_col @ np.ones((1, instance.k))),
        f <= y,
        last <= y,
        cp.sum(f, axis=1) == u,
        cp.sum(last, axis=1) == u,
    ]
    if alone.any():
        # a task with no possible neighbour is first and last of its route whenever served
        cons += [cp.multiply(alone.astype(float), y - f) <= 0, cp.multiply(alone.astype(float), y - last) <= 0]
    back = cp.sum(cp.multiply(start, last), axis=1) if closed else 0
    lead = cp.sum(cp.multiply(start, f), axis=1)
    cons += [
        length >= lead + cp.sum(cp.multiply(into, y - f), axis=1) + back,
        length >= cp.sum(cp.multiply(into, y - last), axis=1) + back + (lead if closed else 0),
    ]
    obj = cp.sum(y @ instance.reward) - instance.activation_cost @ u - dc * cp.sum(length)
    prob = cp.Problem(cp.Maximize(obj), cons)
    with _stdout_silenced():
        prob.solve(solver=cp.HIGHS, output_flag=False)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or prob.value is None:
        # the empty plan is always feasible, so the LP is feasible and bounded; anything else
        # is a solver failure, and the only safe bound left is the total reward
        value = float(instance.reward.sum())
    else:
        value = float(prob.value)
        value += SAFETY * max(1.0, abs(value))
    value = max(value, 0.0)
    return RelaxationBound(
        value,
        np.asarray(y.value if y.value is not None else np.zeros((m, n))),
        np.asarray(u.value if u.value is not None else np.zeros(m)),
        str(prob.status),
        time.perf_counter() - t0,
    )


def upper_bound(instance: Instance) -> float:
    """A valid upper bound on the static optimum of ``instance`` (eq. 4)."""
    return lp_relaxation(instance).value


@contextlib.contextmanager
def _stdout_silenced():
    """cvxpy's HiGHS interface prints HiGHS's banner to file descriptor 1 once per process even
    with ``output_flag=False``; solvers never print, so point fd 1 at /dev/null meanwhile."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
