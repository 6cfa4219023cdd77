"""Labelling algorithm for the most profitable ng-route of one robot class (the pricing problem).

A label is a partial route from the class's start: its last task, profit so far (prizes minus
legs, the route's constant included), load in each of the K resources, ng-memory
(:mod:`.ng`) and number of tasks. Labels are extended level by level (level L = L tasks; at
most ``q_max`` levels), all labels of a level at once in numpy. A new label is dropped when

* its completion bound (:mod:`.completion`) shows no route through it beats the threshold
  (the larger of ``floor`` and the ``max_columns``-th best route found so far), or
* another label at the same task with no more tasks dominates it: profit ≥, load ≤ in every
  resource, memory ⊆ (so every extension of it is also an extension of the other, at least
  as profitable). Skipping a dominance check only keeps more labels, never loses a route.

With ``timing`` (:class:`.timing.ClassTiming`, the time-aware episode bound) a label also
carries T, the earliest completion time of its last task: ``T' = max(T, r_j) + leg/v + σ_j``
on an extension, which must stay ≤ the horizon; dominance then also asks T ≤ (the extension
is non-decreasing in T, so the dominator's extensions stay feasible and no later).

With ``cuts`` (:class:`.cuts.CutTables`, subset-row cuts at the root of ``bnp``) a label also
carries the cuts' state bits; an extension pays the duals of the cuts it completes, and a
label dominates only with its profit minus the duals of the cuts it has open and the other
not (:mod:`.cuts`).

With ``beam`` set (heuristic pricing) only the ``beam`` most promising labels per task and
level survive. Every label also ends a route (the end term adds the return leg of closed
routes). The exact search (no beam, not stopped) proves ``upper``: no route of the class is
worth more than ``max(best found, floor)``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mrta_opt.evaluator import CAPACITY_TOL
from mrta_opt.solvers.colgen.completion import Completion
from mrta_opt.solvers.colgen.cuts import CutTables, penalty
from mrta_opt.solvers.colgen.ng import NgTables
from mrta_opt.solvers.colgen.timing import ClassTiming

#: Candidate (label, task) pairs handled per numpy step.
CHUNK_PAIRS = 1_500_000
PRUNE_AT_BEST = True


@dataclass(frozen=True)
class SearchResult:
    best: float  # best route profit found (-inf: none)
    upper: float | None  # proven bound on every route's profit; None if incomplete or heuristic
    routes: list[tuple[tuple[int, ...], float]] = field(default_factory=list)  # best first
    labels: int = 0
    stopped: str = ""  # "", "deadline" or "labels"


class _Top:
    """The best ``k`` completed routes (profit, level, index)."""

    def __init__(self, k: int):
        self.k = max(1, k)
        self.prof = np.zeros(0)
        self.lvl = np.zeros(0, dtype=np.int64)
        self.idx = np.zeros(0, dtype=np.int64)

    def offer(self, prof: np.ndarray, lvl: int, above: float) -> None:
        ok = np.flatnonzero(prof > above)
        if len(ok) == 0:
            return
        self.prof = np.concatenate([self.prof, prof[ok]])
        self.lvl = np.concatenate([self.lvl, np.full(len(ok), lvl, dtype=np.int64)])
        self.idx = np.concatenate([self.idx, ok])
        if len(self.prof) > self.k:
            keep = np.argpartition(-self.prof, self.k - 1)[: self.k]
            self.prof, self.lvl, self.idx = self.prof[keep], self.lvl[keep], self.idx[keep]

    def kth(self) -> float:
        return float(self.prof.min()) if len(self.prof) >= self.k else -np.inf


class _Packer:
    """Loads and memory in one int64 per label when demands are integers: fields of
    ``bits(Q_k)`` bits per resource and 1 bit per memory position, each with a guard bit
    above it, so "every field of b ≤ that of a" is ``((a | H) − b) & H == H``."""

    def __init__(self, demand: np.ndarray, cap: np.ndarray, size: int):
        self.ok = bool(np.all(demand == np.round(demand)) and np.all(cap >= 0))
        widths = [int(np.floor(cap[kk] + CAPACITY_TOL)).bit_length() for kk in range(len(cap))]
        self.shift = []
        off = 0
        guards = 0
        for wdt in widths:
            self.shift.append(off)
            guards |= 1 << (off + wdt)
            off += wdt + 1
        self.mem_shift = off
        for b in range(size):
            guards |= 1 << (off + 2 * b + 1)
        off += 2 * size
        self.bits = off
        self.ok = self.ok and off <= 62
        self.h = np.int64(guards) if self.ok else np.int64(0)
        self.size = size

    def pack(self, load: np.ndarray, mem: np.ndarray) -> np.ndarray:
        out = np.zeros(len(load), dtype=np.int64)
        for kk, sh in enumerate(self.shift):
            out |= np.round(load[:, kk]).astype(np.int64) << sh
        m = mem.astype(np.int64)
        for b in range(self.size):
            out |= ((m >> b) & 1) << (self.mem_shift + 2 * b)
        return out


#: Elements of one dominance comparison block (labels x dominators).
BLOCK = 2_000_000


def _le(pk_b, pk_a, h, load_b, load_a, mem_b, mem_a):
    """[A, B] "label b has no more load and memory than label a" (packed or field by field)."""
    if pk_a is not None:
        return (((pk_a[:, None] | h) - pk_b[None, :]) & h) == h
    ok = (mem_b[None, :] & ~mem_a[:, None]) == 0
    for kk in range(load_a.shape[1]):
        ok &= load_b[None, :, kk] <= load_a[:, None, kk] + CAPACITY_TOL
    return ok


def _task_runs(node: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop of each run of equal tasks in ``node`` (labels sorted by task; not empty)."""
    bounds = np.flatnonzero(np.diff(node)) + 1
    return np.concatenate([[0], bounds]), np.concatenate([bounds, [len(node)]])


def _dominated(
    node,
    prof,
    load,
    mem,
    pk,
    s_node,
    s_prof,
    s_load,
    s_mem,
    s_pk,
    h,
    deadline,
    tm=None,
    s_tm=None,
    st=None,
    s_st=None,
    sigma=None,
):
    """Which new labels (sorted by task, then profit down) are dominated by a stored label or
    by a new label before them at the same task (with ``tm``: also no later in time; with
    ``st``: profit minus the duals of the cuts open in the dominator only still ≥)."""
    out = np.zeros(len(node), dtype=bool)
    if len(node) == 0:
        return out
    starts, stops = _task_runs(node)
    packed = pk is not None
    for a0, a1 in zip(starts.tolist(), stops.tolist()):
        j = node[a0]
        s0, s1 = np.searchsorted(s_node, [j, j + 1])
        rows = max(1, BLOCK // max(1, (s1 - s0) + (a1 - a0)))
        for r0 in range(a0, a1, rows):
            r1 = min(a1, r0 + rows)
            pa = pk[r0:r1] if packed else None
            la, ma = load[r0:r1], mem[r0:r1]
            # stored labels with at least the smallest profit of the block
            top = s0 + int(np.searchsorted(-s_prof[s0:s1], -prof[r1 - 1], side="right"))
            if top > s0:
                le = _le(s_pk[s0:top] if packed else None, pa, h, s_load[s0:top], la, s_mem[s0:top], ma)
                le &= s_prof[None, s0:top] >= prof[r0:r1, None]
                if tm is not None:
                    le &= s_tm[None, s0:top] <= tm[r0:r1, None]
                if st is not None:
                    pen = penalty(s_st[None, s0:top] & ~st[r0:r1, None], sigma)
                    le &= s_prof[None, s0:top] - pen >= prof[r0:r1, None]
                out[r0:r1] |= le.any(1)
            if r1 - 1 > a0:  # new labels before each row (profit >= by the order)
                le = _le(pk[a0 : r1 - 1] if packed else None, pa, h, load[a0 : r1 - 1], la, mem[a0 : r1 - 1], ma)
                le &= np.arange(a0, r1 - 1)[None, :] < np.arange(r0, r1)[:, None]
                if tm is not None:
                    le &= tm[None, a0 : r1 - 1] <= tm[r0:r1, None]
                if st is not None:
                    pen = penalty(st[None, a0 : r1 - 1] & ~st[r0:r1, None], sigma)
                    le &= prof[None, a0 : r1 - 1] - pen >= prof[r0:r1, None]
                out[r0:r1] |= le.any(1)
            if time.perf_counter() > deadline:  # unchecked labels stay: more labels, none lost
                return out
    return out


def _dominated_ranked(node, prof, pk, s_node, s_prof, s_pk, packer: _Packer, deadline):
    """:func:`_dominated` with the profit order folded into the packed integer as one more
    field (rank among the labels at the task, 1 = most profitable; a candidate carries its rank
    − 1, so only strictly earlier labels can dominate it): one test per pair. None when the
    fields do not fit in 62 bits."""
    out = np.zeros(len(node), dtype=bool)
    if len(node) == 0:
        return out
    rbits = (len(node) + len(s_node) + 1).bit_length()
    shift = packer.bits
    if shift + rbits + 1 > 62:
        return None
    h = np.int64(int(packer.h) | (1 << (shift + rbits)))
    bounds = np.flatnonzero(np.diff(node)) + 1
    for a0, a1 in zip(np.concatenate([[0], bounds]).tolist(), np.concatenate([bounds, [len(node)]]).tolist()):
        j = node[a0]
        s0, s1 = np.searchsorted(s_node, [j, j + 1])
        uprof = np.concatenate([s_prof[s0:s1], prof[a0:a1]])
        order = np.argsort(-uprof, kind="stable")  # stored labels first among equal profits
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(1, len(order) + 1)
        dom = np.concatenate([s_pk[s0:s1], pk[a0:a1]])[order] | (np.arange(1, len(order) + 1, dtype=np.int64) << shift)
        crank = rank[s1 - s0 :]
        cand = pk[a0:a1] | ((crank - 1) << shift)
        corder = np.argsort(crank, kind="stable")
        rows = max(1, BLOCK // max(1, len(order)))
        for r0 in range(0, len(corder), rows):
            rr = corder[r0 : r0 + rows]
            cols = dom[: int(crank[rr[-1]]) - 1]
            if len(cols):
                out[a0 + rr] = ((((cand[rr][:, None] | h) - cols[None, :]) & h) == h).any(1)
            if time.perf_counter() > deadline:  # unchecked labels stay: more labels, none lost
                return out
    return out


BACKENDS = ("numpy", "numba")
#: Candidate x dominator pairs one compiled dominance call may test (between deadline checks).
JIT_PAIRS = 20_000_000


#: Without the compiled kernels loaded in this process, "numba" runs only where the deadline
#: leaves this many seconds (a cold compile takes seconds; then it runs on numpy: same labels).
JIT_MIN_S = 30.0


def usable_backend(backend: str, deadline: float) -> str:
    """``backend``, or "numpy" when it is "numba" and compiling / loading the kernels now
    could eat a short time limit (otherwise they are loaded here, before the search)."""
    if backend != "numba":
        return backend
    import sys

    jit = sys.modules.get("mrta_opt.solvers.colgen.labels_jit")
    if jit is not None and jit.WARM:
        return backend
    if deadline - time.perf_counter() < JIT_MIN_S:
        return "numpy"
    from mrta_opt.solvers.colgen import labels_jit

    if not labels_jit.WARM:
        warm_jit()
        labels_jit.WARM = True
    return backend


def warm_jit() -> None:
    """Price a three-task problem with the compiled kernels, so that every kernel is compiled (or
    loaded from numba's cache) for the argument types the labelling passes (``labels_jit.WARM``
    records it; the kernels module imports nothing of the labelling)."""
    from mrta_opt.solvers.colgen.ng import ng_tables

    pos = np.array([0.0, 1.0, 3.0])
    dist = np.abs(pos[:, None] - pos[None, :])
    arc = 5.0 - dist
    np.fill_diagonal(arc, -np.inf)
    start, end, allowed = 5.0 - pos, np.zeros(3), np.ones(3, dtype=bool)
    demand, cap = np.array([[1.0], [1.0], [2.0]]), np.array([3.0])
    comp = Completion(arc, end, allowed, demand, cap, 3, backend="numba")
    from mrta_opt.solvers.colgen.cuts import SubsetRow

    cuts = CutTables.of([SubsetRow((0, 1, 2), frozenset((0, 1, 2)))], np.array([0.5]), 3)
    for timing in (None, ClassTiming(pos.copy(), dist, np.zeros(3), np.zeros(3), 10.0)):
        for cut in (None, cuts):
            search(
                start,
                arc,
                end,
                allowed,
                demand,
                cap,
                3,
                ng_tables(dist, 2),
                comp,
                floor=0.0,
                collect_above=0.0,
                max_columns=2,
                backend="numba",
                timing=timing,
                cuts=cut,
            )


def _dominated_jit(
    jit, node, prof, load, mem, s_node, s_prof, s_load, s_mem, deadline, tm, s_tm, timed, st, s_st, sigma
):
    """:func:`_dominated` by the compiled kernel, one task (or a slice of its labels) per call."""
    out = np.zeros(len(node), dtype=bool)
    if len(node) == 0:
        return out
    starts, stops = _task_runs(node)
    lo = np.searchsorted(s_node, node[starts], side="left")
    hi = np.searchsorted(s_node, node[starts], side="right")
    load = np.ascontiguousarray(load, dtype=float)
    s_load = np.ascontiguousarray(s_load, dtype=float)
    for a0, a1, s0, s1 in zip(starts.tolist(), stops.tolist(), lo.tolist(), hi.tolist()):
        rows = max(1, JIT_PAIRS // max(1, (s1 - s0) + (a1 - a0)))
        for r0 in range(a0, a1, rows):
            jit.dominated_rows(
                out,
                r0,
                min(a1, r0 + rows),
                a0,
                s0,
                s1,
                prof,
                load,
                mem,
                s_prof,
                s_load,
                s_mem,
                timed,
                tm,
                s_tm,
                st,
                s_st,
                sigma,
            )
            if time.perf_counter() > deadline:  # unchecked labels stay: more labels, none lost
                return out
    return out


def _jit_bound(jit, completion: Completion, node, load, level) -> np.ndarray:
    """``completion.bound(node, load, level)`` by the compiled kernel (same values)."""
    t = completion.jit_tables()
    return jit.completion_bound(node, np.ascontiguousarray(load, dtype=float), float(level), *t)


def search(
    start: np.ndarray,
    arc: np.ndarray,
    end: np.ndarray,
    allowed: np.ndarray,
    demand: np.ndarray,
    cap: np.ndarray,
    qmax: int,
    ng: NgTables,
    completion: Completion | None,
    *,
    floor: float,
    collect_above: float,
    max_columns: int,
    beam: int | None = None,
    deadline: float = float("inf"),
    max_labels: int = 3_000_000,
    backend: str = "numpy",
    timing: ClassTiming | None = None,
    cuts: CutTables | None = None,
) -> SearchResult:
    """The best routes of one class.

    ``start [n]``: profit of the first move to task j (route constant, leg, prize of j);
    ``arc [n, n]``: profit of a -> b (prize of b minus the leg); ``end [n]``: profit of ending
    at a; -inf marks a forbidden move. Routes worth more than ``collect_above`` are returned
    (the best ``max_columns``). ``backend`` "numba" runs the hot loops compiled
    (:mod:`.labels_jit`): the same labels and routes as "numpy", the reference. ``timing``: the
    time resource, ``cuts``: the subset-row cuts' state and duals (module docstring)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}")
    jit: Any = None
    if backend == "numba":
        from mrta_opt.solvers.colgen import labels_jit as jit  # numba is imported on first use only

        demand, start, end = (np.ascontiguousarray(a, dtype=float) for a in (demand, start, end))
        arc = np.ascontiguousarray(arc, dtype=float)
    n, k = demand.shape
    capt = cap + CAPACITY_TOL
    timed = timing is not None
    if timing is not None:
        t_first, t_rel, t_svc = (
            np.ascontiguousarray(a, dtype=float) for a in (timing.first, timing.release, timing.service)
        )
        t_leg, hz = np.ascontiguousarray(timing.leg, dtype=float), float(timing.horizon)
        first = np.flatnonzero(allowed & np.isfinite(start) & np.all(demand <= capt, axis=1) & (t_first <= hz))
        tm = t_first[first]
    else:  # (the kernels take the time arrays all the same; they are not read)
        t_rel, t_svc, t_leg, hz = np.zeros(n), np.zeros(n), np.zeros((1, 1)), np.inf
        first = np.flatnonzero(allowed & np.isfinite(start) & np.all(demand <= capt, axis=1))
        tm = np.zeros(len(first))
    if cuts is not None and len(cuts.sigma) == 0:
        cuts = None
    ct = cuts if cuts is not None else CutTables.empty(n)
    c_hit, c_keep, c_sig = ct.hit, ct.keep, ct.sigma
    st = c_hit[first].copy()  # (the first visit opens the cuts of its task)
    node = first.astype(np.int64)
    prof = start[first].astype(float)
    load = demand[first].astype(float)
    mem = np.ones(len(first), dtype=np.uint8)
    parent = np.full(len(first), -1, dtype=np.int64)
    levels: list[tuple[np.ndarray, np.ndarray]] = []
    top = _Top(max_columns)
    best = -np.inf
    s_node = np.zeros(0, dtype=np.int64)
    s_prof = np.zeros(0)
    s_load = np.zeros((0, k))
    s_mem = np.zeros(0, dtype=np.uint8)
    s_tm = np.zeros(0)
    s_st = np.zeros(0, dtype=np.uint64)
    packer = _Packer(demand, cap, ng.size)
    # (the compiled dominance compares fields directly; time and cut duals are floats, never packed)
    packed = packer.ok and jit is None and not timed and cuts is None
    s_pk = np.zeros(0, dtype=np.int64) if packed else None
    pk = None
    created = 0
    stopped = ""
    arc_ok = np.isfinite(arc) & allowed[None, :]
    fin_arc = np.where(arc_ok, arc, 0.0)
    level = 1
    while len(node):
        pk = None
        created += len(node)
        if time.perf_counter() > deadline:
            stopped = "deadline"
            break
        # 1. completion bound against the threshold
        thresh = max(floor, best if PRUNE_AT_BEST else top.kth())
        promise = None
        if completion is not None:
            promise = prof + (
                completion.bound(node, load, level) if jit is None else _jit_bound(jit, completion, node, load, level)
            )
            keep = promise >= thresh - 1e-9 * (1.0 + abs(thresh))
            node, prof, load, mem, parent, promise, tm, st = (
                node[keep],
                prof[keep],
                load[keep],
                mem[keep],
                parent[keep],
                promise[keep],
                tm[keep],
                st[keep],
            )
        if time.perf_counter() > deadline:  # (nothing of this level is collected yet: a clean stop)
            stopped = "deadline"
            break
        # 2. dominance: by stored labels of earlier levels and by labels of this level
        if len(node):
            order = np.lexsort((-prof, node))
            node, prof, load, mem, parent = node[order], prof[order], load[order], mem[order], parent[order]
            tm, st = tm[order], st[order]
            promise = promise[order] if promise is not None else None
            pk = packer.pack(load, mem) if packed else None
            dom = (
                _dominated_jit(
                    jit,
                    node,
                    prof,
                    load,
                    mem,
                    s_node,
                    s_prof,
                    s_load,
                    s_mem,
                    deadline,
                    tm,
                    s_tm,
                    timed,
                    st,
                    s_st,
                    c_sig,
                )
                if jit is not None
                else None
            )
            if dom is None:
                dom = (
                    _dominated_ranked(node, prof, pk, s_node, s_prof, s_pk, packer, deadline)
                    if pk is not None
                    else None
                )
            if dom is None:
                dom = _dominated(
                    node,
                    prof,
                    load,
                    mem,
                    pk,
                    s_node,
                    s_prof,
                    s_load,
                    s_mem,
                    s_pk,
                    packer.h,
                    deadline,
                    tm if timed else None,
                    s_tm if timed else None,
                    st if cuts is not None else None,
                    s_st if cuts is not None else None,
                    c_sig,
                )
            keep = ~dom
            node, prof, load, mem, parent = node[keep], prof[keep], load[keep], mem[keep], parent[keep]
            tm, st = tm[keep], st[keep]
            pk = pk[keep] if pk is not None else None
            promise = promise[keep] if promise is not None else None
        if time.perf_counter() > deadline:
            stopped = "deadline"
            break
        # 3. routes ending here
        if len(node):
            routes = prof + end[node]
            if len(routes):
                best = max(best, float(routes.max()))
            top.offer(routes, len(levels), collect_above)
        # 4. heuristic: the most promising labels per task
        if beam is not None and len(node):
            key = promise if promise is not None else prof
            order = np.lexsort((-key, node))
            seg = np.searchsorted(node[order], node[order], side="left")
            keep = order[np.arange(len(order)) - seg < beam]
            keep.sort()
            node, prof, load, mem, parent = node[keep], prof[keep], load[keep], mem[keep], parent[keep]
            tm, st = tm[keep], st[keep]
            pk = pk[keep] if pk is not None else None
            # the collected routes index the level before the beam: re-map them
            remap = np.full(len(order), -1, dtype=np.int64)
            remap[keep] = np.arange(len(keep))
            here = top.lvl == len(levels)
            top.idx[here] = remap[top.idx[here]]
            gone = here & (top.idx < 0)
            if gone.any():
                top.prof, top.lvl, top.idx = top.prof[~gone], top.lvl[~gone], top.idx[~gone]
        levels.append((node, parent))
        if len(s_node) + len(node) > max_labels and beam is None:
            stopped = "labels"
            break
        if time.perf_counter() > deadline:  # the levels so far are whole: routes can be read back
            stopped = "deadline"
            break
        # store (sorted by node, profit down) for dominance of later levels
        s_node = np.concatenate([s_node, node])
        s_prof = np.concatenate([s_prof, prof])
        s_load = np.concatenate([s_load, load])
        s_mem = np.concatenate([s_mem, mem])
        s_tm = np.concatenate([s_tm, tm])
        s_st = np.concatenate([s_st, st])
        order = np.lexsort((-s_prof, s_node))
        if s_pk is not None:
            s_pk = np.concatenate([s_pk, pk if pk is not None else packer.pack(load, mem)])[order]
        s_node, s_prof, s_load, s_mem, s_tm = s_node[order], s_prof[order], s_load[order], s_mem[order], s_tm[order]
        s_st = s_st[order]
        if level >= qmax:
            break
        # 5. extend every label by every task it may visit next
        nxt_node, nxt_prof, nxt_load, nxt_mem, nxt_par, nxt_tm, nxt_st = [], [], [], [], [], [], []
        per = max(1, CHUNK_PAIRS // max(1, n * k))
        for c0 in range(0, len(node), per):
            if jit is not None:
                nn, pp, ll, mmm, par, tt, ss = jit.extend(
                    c0,
                    min(len(node), c0 + per),
                    node,
                    prof,
                    load,
                    mem,
                    arc_ok,
                    fin_arc,
                    ng.pos,
                    ng.trans,
                    demand,
                    capt,
                    timed,
                    tm,
                    t_rel,
                    t_leg,
                    t_svc,
                    hz,
                    st,
                    c_hit,
                    c_keep,
                    c_sig,
                )
                nxt_node.append(nn)
                nxt_tm.append(tt)
                nxt_st.append(ss)
                nxt_prof.append(pp)
                nxt_load.append(ll)
                nxt_mem.append(mmm)
                nxt_par.append(par)
                if time.perf_counter() > deadline:
                    break
                continue
            c = slice(c0, c0 + per)
            nd, mm = node[c], mem[c]
            ok = arc_ok[nd]
            pos = ng.pos[nd]
            seen = (pos >= 0) & (((mm[:, None] >> np.maximum(pos, 0).astype(np.uint8)) & 1) == 1)
            ok &= ~seen
            ok &= np.all(load[c][:, None, :] + demand[None, :, :] <= capt, axis=2)
            if timed:
                t_new = np.maximum(tm[c][:, None], t_rel[None, :]) + t_leg[nd] + t_svc[None, :]
                ok &= t_new <= hz
            li, j = np.nonzero(ok)
            nxt_tm.append(t_new[li, j] if timed else np.zeros(len(li)))
            nxt_node.append(j.astype(np.int64))
            if cuts is not None:
                s_new = st[c][li] & c_keep[j]  # (memory left: the bit is forgotten)
                hits = s_new & c_hit[j]
                nxt_prof.append((prof[c][li] + fin_arc[nd[li], j]) - penalty(hits, c_sig))
                nxt_st.append(s_new ^ c_hit[j])
            else:
                nxt_prof.append(prof[c][li] + fin_arc[nd[li], j])
                nxt_st.append(np.zeros(len(li), dtype=np.uint64))
            nxt_load.append(load[c][li] + demand[j])
            nxt_mem.append(ng.trans[nd[li], j, mm[li]])
            nxt_par.append(li + c0)
            if time.perf_counter() > deadline:
                break
        if not nxt_node:
            break
        node = np.concatenate(nxt_node)
        prof = np.concatenate(nxt_prof)
        load = np.concatenate(nxt_load)
        mem = np.concatenate(nxt_mem)
        parent = np.concatenate(nxt_par)
        tm = np.concatenate(nxt_tm)
        st = np.concatenate(nxt_st)
        level += 1
    routes = []
    for p, lv, ix in sorted(zip(top.prof.tolist(), top.lvl.tolist(), top.idx.tolist()), reverse=True):
        seq = []
        while lv >= 0 and ix >= 0:
            nd, par = levels[lv]
            seq.append(int(nd[ix]))
            ix = int(par[ix])
            lv -= 1
        routes.append((tuple(seq[::-1]), float(p)))
    complete = beam is None and not stopped
    upper = max(best, floor) if complete else None
    return SearchResult(best, upper, routes, created, stopped)
