"""Completion bounds: how much a partial route can still gain; labels that cannot beat the
pricing threshold are dropped. Two bounds, a label takes the smaller:

* **walk DP.** For a weight vector over resources, every route of a class satisfies
  ``Σ_j a_j ≤ 1`` with ``a_j = θ d_jk / Q_k + (1 − θ) / q_max`` (resource k's share of the
  capacity mixed with the task-count share; any route fits both). Rounding ``B a_j`` down to
  integer units keeps that true for ``B`` units, and every weight is ≥ 1 since
  ``B ≥ q_max / (1 − θ)``. Over walks (revisits allowed) with at most ``u`` units left,
  ``g[u, j]`` = the best gain after standing at j: the arc profits (prize of the next task
  minus its leg) plus the end term. It bounds every ng-route completion (those are walks).
  One programme per resource and one for the count alone.
* **knapsack.** An elementary completion visits each task at most once and enters it by one
  arc, so it gains at most ``Σ_{j∈S} v_j + max_j end_j`` with ``v_j`` the best arc profit into
  j, over sets S that fit what is left of each resource (and of the task count): the
  fractional knapsack of each resource alone bounds that.

The second holds for elementary completions only, so the pricing maximises over the ng-routes
that pass it; every elementary route does, so the result still bounds the elementary optimum
(which is what the master's bound needs).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mrta_opt.budget.interrupt import check

THETA = 0.75
UNITS_PER_TASK = 4  # B = UNITS_PER_TASK * q_max / (1 - THETA)


class Completion:
    def __init__(
        self,
        arc: np.ndarray,
        end: np.ndarray,
        allowed: np.ndarray,
        demand: np.ndarray,
        cap: np.ndarray,
        qmax: int,
        deadline: float = float("inf"),
        backend: str = "numpy",
    ):
        """``arc [n, n]`` profit of moving a -> b (prize of b included; -inf if not allowed),
        ``end [n]`` profit of ending at a. Raises :class:`~mrta_opt.budget.interrupt.Interrupted` past ``deadline``."""
        n, k = demand.shape
        self.qmax = max(1, int(qmax))
        self.units = units_of(self.qmax)
        scales = [np.zeros(k)]  # count only
        for kk in range(k):
            if cap[kk] > 0 and np.any(demand[allowed, kk] > 0):
                s = np.zeros(k)
                s[kk] = THETA / cap[kk]
                scales.append(s)
        self.scale = np.array(scales)  # [R, K]
        count_share = np.where(self.scale.sum(1) > 0, 1 - THETA, 1.0)  # [R]
        self.count_share = count_share
        a = demand @ self.scale.T + count_share[None, :] / self.qmax  # [n, R]
        w = np.floor(self.units * a + 1e-9).astype(np.int64)  # >= UNITS_PER_TASK
        jit: Any = None
        if backend == "numba":
            from mrta_opt.solvers.colgen import labels_jit as jit
        self.g = _dp(arc, end, allowed, w, self.units, deadline, jit)  # [R, units + 1, n]
        self.knap = _Knapsack(arc, end, allowed, demand, cap, self.qmax)
        self._jit: tuple | None = None

    def jit_tables(self) -> tuple:
        """The tables of :func:`.labels_jit.completion_bound` (built once)."""
        if self._jit is None:
            nr, k = self.scale.shape
            res_of = np.array([int(np.flatnonzero(s)[0]) if np.any(s) else -1 for s in self.scale], dtype=np.int64)
            scale = np.array([self.scale[r, res_of[r]] if res_of[r] >= 0 else 0.0 for r in range(nr)])
            cs_q = self.count_share / self.qmax
            kn = self.knap
            lens = np.array([len(t[2]) for t in kn.tables], dtype=np.int64)
            width = int(lens.max()) + 1 if len(lens) else 1
            cw = np.zeros((len(kn.tables), width))
            cv = np.zeros((len(kn.tables), width))
            ratio = np.zeros((len(kn.tables), width))
            for r, (w, v, q) in enumerate(kn.tables):
                cw[r, : len(w)], cv[r, : len(v)], ratio[r, : len(q)] = w, v, q
            self._jit = (
                res_of,
                scale,
                cs_q,
                self.units,
                np.ascontiguousarray(self.g),
                kn.cap,
                cw,
                cv,
                ratio,
                lens,
                kn.end,
            )
        return self._jit

    def remaining(self, load: np.ndarray, count) -> np.ndarray:
        """``[L, R]`` units left for labels with ``load [L, K]`` and ``count`` tasks (scalar or [L])."""
        count = np.broadcast_to(np.asarray(count, dtype=float), (len(load),))
        used = load @ self.scale.T + count[:, None] * (self.count_share[None, :] / self.qmax)
        rem = np.floor(self.units * (1.0 - used) + 1e-7).astype(np.int64)
        return np.clip(rem, -1, self.units)

    def bound(self, node: np.ndarray, load: np.ndarray, count) -> np.ndarray:
        """``[L]`` best gain still possible from labels at ``node`` (-inf if over capacity)."""
        rem = self.remaining(load, count)
        r_idx = np.arange(self.g.shape[0])[None, :]
        vals = self.g[r_idx, np.maximum(rem, 0), node[:, None]]  # [L, R]
        vals = np.where(rem >= 0, vals, -np.inf)
        return np.minimum(vals.min(1), self.knap.bound(load, count))


class _Knapsack:
    """Fractional knapsack per resource (and for the task count) over ``v_j`` = best arc profit
    into j, for the capacity a label has left."""

    def __init__(self, arc, end, allowed, demand, cap, qmax):
        v = np.where(allowed, arc.max(0), -np.inf)
        keep = np.flatnonzero(v > 0)
        self.end = float(max(0.0, np.max(end[allowed]) if allowed.any() else 0.0))
        self.cap = np.concatenate([cap, [float(qmax)]]).astype(float)
        weights = np.hstack([demand, np.ones((len(demand), 1))])[keep]  # [n', K + 1]
        self.tables = []
        for r in range(len(self.cap)):
            w = weights[:, r]
            ratio = np.where(w > 0, v[keep] / np.maximum(w, 1e-300), np.inf)
            order = np.argsort(-ratio, kind="stable")
            cw = np.concatenate([[0.0], np.cumsum(w[order])])
            cv = np.concatenate([[0.0], np.cumsum(v[keep][order])])
            self.tables.append((cw, cv, ratio[order]))

    def bound(self, load: np.ndarray, count) -> np.ndarray:
        count = np.broadcast_to(np.asarray(count, dtype=float), (len(load),))
        left = np.hstack([self.cap[None, :-1] - load, (self.cap[-1] - count)[:, None]])
        out = np.full(len(load), np.inf)
        for r, (cw, cv, ratio) in enumerate(self.tables):
            c = np.maximum(left[:, r], 0.0) + 1e-9
            i = np.searchsorted(cw, c, side="right")  # items 0..i-2 fit whole
            whole = cv[i - 1]
            part = (
                np.where(i < len(cw), (c - cw[i - 1]) * ratio[np.minimum(i - 1, len(ratio) - 1)], 0.0)
                if len(ratio)
                else np.zeros(len(c))
            )
            part = np.where(np.isfinite(part), part, 0.0)
            out = np.minimum(out, whole + np.maximum(part, 0.0))
        return out + self.end


def units_of(qmax: int) -> int:
    """Capacity units ``B`` of the walk DP of a class whose routes hold at most ``qmax`` tasks."""
    return int(np.ceil(UNITS_PER_TASK * max(1, int(qmax)) / (1 - THETA)))


def table_bytes(n: int, k: int, qmax: int) -> int:
    """Bytes the walk DP holds for ``n`` tasks, ``k`` resources and ``qmax``: its table ``g``
    ``[R, units + 1, n]`` and one step's ``[R, n, n]`` temporary (R <= k + 1 programmes)."""
    return 8 * (k + 1) * (units_of(qmax) + 1 + n) * n


def _dp(
    arc: np.ndarray,
    end: np.ndarray,
    allowed: np.ndarray,
    w: np.ndarray,
    units: int,
    deadline: float = float("inf"),
    jit: Any = None,
) -> np.ndarray:
    """``g [R, units + 1, n]`` for integer weights ``w [n, R] >= 1`` (all R programmes at once);
    :class:`~mrta_opt.budget.interrupt.Interrupted` past ``deadline`` (checked at every unit). ``jit``: the
    :mod:`.labels_jit` module, to run each unit compiled (same table)."""
    n, nr = w.shape
    g = np.empty((nr, units + 1, n))
    nxt = np.flatnonzero(allowed)
    wn = w[nxt].T  # [R, n']
    sub = arc[:, nxt]  # [n, n']
    rr = np.arange(nr)[:, None]
    if len(nxt) == 0:
        g[:] = end[None, None, :]
        return g
    if jit is not None:
        sub, nxt, wn = np.ascontiguousarray(sub, dtype=float), nxt.astype(np.int64), np.ascontiguousarray(wn)
        end = np.ascontiguousarray(end, dtype=float)
        for u in range(units + 1):
            check(deadline)
            jit.dp_unit(g, u, sub, nxt, wn, end)
        return g
    for u in range(units + 1):
        check(deadline)
        ok = wn <= u  # [R, n']
        prev = np.where(ok, g[rr, np.maximum(u - wn, 0), nxt[None, :]], -np.inf)  # [R, n']
        g[:, u] = np.maximum(end[None, :], (sub[None, :, :] + prev[:, None, :]).max(2))
    return g
