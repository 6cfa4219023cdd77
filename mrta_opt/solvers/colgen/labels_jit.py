"""Compiled (numba) kernels of the labelling's hot loops: dominance, extension and the
completion bound. Each computes exactly what the numpy code of :mod:`.labels` and
:mod:`.completion` computes (same labels, same order, same floating-point operations), one
label at a time instead of one level at a time, so dominance stops at the first dominator.

numba is imported when this module is (on the first ``pricing = "numba"`` search, never by
``import mrta_opt``), and the kernels are compiled on their first call, cached on disk
(``cache=True``) for later processes. They do not read the clock (nopython mode has none):
the callers in :mod:`.labels` hand them bounded slices and check the deadline in between.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mrta_opt.evaluator import CAPACITY_TOL

_TOL = float(CAPACITY_TOL)


@njit(cache=True, nogil=True)
def _penalty(bits, sigma):  # pragma: no cover
    """Σ σ_c over the set bits of ``bits``, in cut order (:func:`.cuts.penalty`)."""
    out = 0.0
    for c in range(len(sigma)):
        if (bits >> np.uint64(c)) & np.uint64(1):
            out += sigma[c]
    return out


@njit(cache=True, nogil=True)
def _dominates(p_d, load_d, mem_d, tm_d, st_d, p, load_i, ma, tm_i, st_i, timed, sigma):  # pragma: no cover
    """Whether the label (``*_d``) dominates label i (profit ``p``, load row, ``ma`` = ~memory,
    time, cut state), its profit already known to be ≥ (stored labels) or sorted before."""
    if (mem_d & ma) != 0:
        return False
    if timed and not tm_d <= tm_i:
        return False
    if len(sigma) > 0 and not p_d - _penalty(st_d & ~st_i, sigma) >= p:
        return False
    for r in range(len(load_i)):
        if not load_d[r] <= load_i[r] + _TOL:
            return False
    return True


@njit(cache=True, nogil=True)
def dominated_rows(
    out, r0, r1, a0, s0, s1, prof, load, mem, s_prof, s_load, s_mem, timed, tm, s_tm, st, s_st, sigma
):  # pragma: no cover
    """For new labels ``r0 <= i < r1`` of one task (its labels start at ``a0``, sorted by profit
    down; its stored labels are ``s0:s1``, also profit down): ``out[i]`` = some stored label with
    profit ≥ that of i, or a new label before i, has load ≤ in every resource and memory ⊆
    (and, when ``timed``, time T ≤; with cuts (``sigma`` not empty), profit minus the duals of
    the cuts open in the dominator only still ≥)."""
    for i in range(r0, r1):
        p = prof[i]
        ma = ~mem[i]
        hit = False
        for s in range(s0, s1):
            if s_prof[s] < p:
                break
            if _dominates(s_prof[s], s_load[s], s_mem[s], s_tm[s], s_st[s], p, load[i], ma, tm[i], st[i], timed, sigma):
                hit = True
                break
        if not hit:
            for t in range(a0, i):
                if _dominates(prof[t], load[t], mem[t], tm[t], st[t], p, load[i], ma, tm[i], st[i], timed, sigma):
                    hit = True
                    break
        out[i] = hit


@njit(cache=True, nogil=True)
def _arrival(li, a, j, load, demand, capt, timed, tm, t_rel, t_leg, t_svc, hz):  # pragma: no cover
    """The time T' of extending label ``li`` (at node ``a``) by task ``j`` (0 when not
    ``timed``), or -1 when the capacity or the horizon forbids it."""
    for r in range(demand.shape[1]):
        if not load[li, r] + demand[j, r] <= capt[r]:
            return -1.0
    if not timed:
        return 0.0
    t0 = tm[li] if tm[li] >= t_rel[j] else t_rel[j]
    t_new = t0 + t_leg[a, j] + t_svc[j]
    return t_new if t_new <= hz else -1.0


@njit(cache=True, nogil=True)
def extend(
    c0,
    c1,
    node,
    prof,
    load,
    mem,
    arc_ok,
    fin_arc,
    pos,
    trans,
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
):  # pragma: no cover
    """Every feasible (label, next task) of labels ``c0:c1``, in label order then task order
    (numpy's ``nonzero`` order): next task, profit, load, memory, parent and time T (when
    ``timed``: ``T' = max(T, t_rel[j]) + t_leg[a, j] + t_svc[j]`` must be ≤ ``hz``; else 0) and
    the cuts' state (with cuts: forgotten outside their memory, toggled on their tasks, the
    duals of the completed ones paid)."""
    nc = len(c_sig)
    n, kk = demand.shape
    cnt = 0
    for li in range(c0, c1):
        a = node[li]
        mm = mem[li]
        for j in range(n):
            if not arc_ok[a, j]:
                continue
            pj = pos[a, j]
            if pj >= 0 and ((mm >> pj) & 1) == 1:
                continue
            if _arrival(li, a, j, load, demand, capt, timed, tm, t_rel, t_leg, t_svc, hz) >= 0.0:
                cnt += 1
    o_node = np.empty(cnt, dtype=np.int64)
    o_prof = np.empty(cnt)
    o_load = np.empty((cnt, kk))
    o_mem = np.empty(cnt, dtype=np.uint8)
    o_par = np.empty(cnt, dtype=np.int64)
    o_tm = np.zeros(cnt)
    o_st = np.zeros(cnt, dtype=np.uint64)
    q = 0
    for li in range(c0, c1):
        a = node[li]
        mm = mem[li]
        for j in range(n):
            if not arc_ok[a, j]:
                continue
            pj = pos[a, j]
            if pj >= 0 and ((mm >> pj) & 1) == 1:
                continue
            t_new = _arrival(li, a, j, load, demand, capt, timed, tm, t_rel, t_leg, t_svc, hz)
            if t_new < 0.0:
                continue
            o_node[q] = j
            o_tm[q] = t_new
            if nc > 0:
                s_new = st[li] & c_keep[j]
                o_prof[q] = (prof[li] + fin_arc[a, j]) - _penalty(s_new & c_hit[j], c_sig)
                o_st[q] = s_new ^ c_hit[j]
            else:
                o_prof[q] = prof[li] + fin_arc[a, j]
            for r in range(kk):
                o_load[q, r] = load[li, r] + demand[j, r]
            o_mem[q] = trans[a, j, mm]
            o_par[q] = li
            q += 1
    return o_node, o_prof, o_load, o_mem, o_par, o_tm, o_st


@njit(cache=True, nogil=True)
def completion_bound(
    node, load, count, res_of, scale, cs_q, units, g, kcap, cw, cv, ratio, lens, kend
):  # pragma: no cover
    """:meth:`.completion.Completion.bound` label by label (``res_of[r]``: the resource of walk
    programme r, -1 for the count alone; the knapsack tables padded to ``lens``)."""
    nl = len(node)
    nr = g.shape[0]
    nk = load.shape[1]
    out = np.empty(nl)
    for i in range(nl):
        best = np.inf
        for r in range(nr):
            kr = res_of[r]
            if kr >= 0:
                used = load[i, kr] * scale[r] + count * cs_q[r]
            else:
                used = 0.0 + count * cs_q[r]
            rem_f = np.floor(units * (1.0 - used) + 1e-7)
            rem = np.int64(rem_f)
            if rem > units:
                rem = units
            if rem < 0:
                v = -np.inf
            else:
                v = g[r, rem, node[i]]
            if v < best:
                best = v
        kn = np.inf
        for r in range(nk + 1):
            left = kcap[r] - load[i, r] if r < nk else kcap[r] - count
            c = max(left, 0.0) + 1e-9
            ln = lens[r]
            lo = 0  # searchsorted(cw[:ln + 1], c, "right"): entries <= c
            hi = ln + 1
            while lo < hi:
                mid = (lo + hi) // 2
                if cw[r, mid] <= c:
                    lo = mid + 1
                else:
                    hi = mid
            ix = lo
            whole = cv[r, ix - 1]
            part = 0.0
            if ln > 0 and ix < ln + 1:
                part = (c - cw[r, ix - 1]) * ratio[r, min(ix - 1, ln - 1)]
                if not np.isfinite(part):
                    part = 0.0
            val = whole + max(part, 0.0)
            if val < kn:
                kn = val
        kn = kn + kend
        out[i] = best if best < kn else kn
    return out


WARM = False


@njit(cache=True, nogil=True)
def dp_unit(g, u, sub, nxt, wn, end):  # pragma: no cover
    """Unit ``u`` of :func:`.completion._dp`: ``g[r, u, a] = max(end[a], max_b sub[a, b] +
    g[r, u − wn[r, b], nxt[b]])`` over the allowed next tasks b with ``wn[r, b] <= u``."""
    nr, _, n = g.shape
    nb = len(nxt)
    prev = np.empty(nb)
    for r in range(nr):
        for b in range(nb):
            w = wn[r, b]
            prev[b] = g[r, u - w, nxt[b]] if w <= u else -np.inf
        for a in range(n):
            best = -np.inf
            for b in range(nb):
                v = sub[a, b] + prev[b]
                if v > best:
                    best = v
            e = end[a]
            g[r, u, a] = e if e >= best else best
