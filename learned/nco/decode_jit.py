"""Compiled (numba) kernels of the ``nco`` decoder's step loop: the same logits, masks and moves
as the numpy reference of :mod:`learned.nco.infer` (``engine="numpy"``), one rollout and one
robot at a time instead of whole ``[A, m, n]`` arrays, so a step costs no temporaries and no
Python. Two sums are taken in another order: the glimpse's output projection is folded into the
logit keys once per encoding (``w_out`` · ``k_logit``, :func:`learned.nco.infer.jit_consts`),
and the attention's softmax sums run left to right, so logits agree with the reference's to
float64 rounding (~1e-14) and decisions are the same (tests/learned/test_nco.py and
benchmarks/nco_plans.py check it), except between moves whose logits are equal in exact
arithmetic: every robot's row is computed alike here, so such moves tie bit for bit and the
lowest index wins (as np.argmax), where the reference's BLAS rounds rows apart and picks one.

Robots that have ended (all their moves masked in the reference) are skipped. The kernels
are compiled on their first call and cached on disk (``cache=True``); they do not read the
clock: :func:`learned.nco.infer.decode` runs them a few steps at a time and checks the deadline
in between.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from learned.nco.construct import FIT_TOL
from learned.nco.model import CLIP

_TOL = float(FIT_TOL)
_CLIP = float(CLIP)


@njit(cache=True, nogil=True)
def update(served, rem, ended, fit, demand):  # pragma: no cover
    """Open moves ``fit [A, m, n]`` (demand fits in every resource, task unserved, robot not
    ended); robots with none end. Returns how many rollouts still have a live robot."""
    A, m, n = fit.shape
    K = demand.shape[1]
    live = 0
    for a in range(A):
        any_live = False
        for r in range(m):
            has = False
            if not ended[a, r]:
                for j in range(n):
                    ok = not served[a, j]
                    if ok:
                        for k in range(K):
                            if not demand[j, k] <= rem[a, r, k] + _TOL:
                                ok = False
                                break
                    fit[a, r, j] = ok
                    has |= ok
            else:
                for j in range(n):
                    fit[a, r, j] = False
            if not has:
                ended[a, r] = True
            else:
                any_live = True
        if any_live:
            live += 1
    return live


@njit(cache=True, nogil=True)
def rollout_logits(
    a,
    row,
    out,
    clip,
    rem,
    used,
    ended,
    fit,
    cur,
    qR,
    qN,
    w_state_t,
    b_state,
    kg_t,
    vg,
    wk,
    e_end,
    b_end,
    base,
    legs,
    lens,
    leg_rt,
    act0,
    tw,
    closed,
    heads,
):  # pragma: no cover
    """``out [m·(n+1)]``: the logits of rollout ``a`` (projection row ``row``), -inf where
    illegal, ``C·tanh(·/C)`` when ``clip``; the reference's ``NumpyStep.logits`` for one rollout."""
    m, n = fit.shape[1], fit.shape[2]
    K = rem.shape[2]
    d = qR.shape[2]
    S = w_state_t.shape[0]
    dh = d // heads
    scale = 1.0 / math.sqrt(d)
    sqrt_d, sqrt_dh = math.sqrt(d), math.sqrt(dh)
    share_div = max(m - 1.0, 1.0)
    for i in range(out.shape[0]):
        out[i] = -np.inf
    # the fleet: live robots' remaining capacity summed, the share of robots that fit each task,
    # the two shortest legs to each task among the robots it fits
    livef = np.empty(m)
    tot = np.zeros(K)
    count_all = 0.0
    for r in range(m):
        livef[r] = 0.0 if ended[a, r] else 1.0
        count_all += livef[r]
    for r in range(m):
        for k in range(K):
            tot[k] += rem[a, r, k] * livef[r]
    nfit = np.zeros(n)
    lo1 = np.full(n, np.inf)
    lo2 = np.full(n, np.inf)
    arg1 = np.full(n, -1)
    for r in range(m):
        c = cur[a, r]
        for j in range(n):
            if fit[a, r, j]:
                nfit[j] += 1.0
                x = lens[c, j]
                if x < lo1[j]:
                    lo2[j] = lo1[j]
                    lo1[j] = x
                    arg1[j] = r
                elif x < lo2[j]:
                    lo2[j] = x
    state = np.empty(S)
    q = np.empty(d)
    sc = np.empty(n)
    g = np.empty(d)
    ut = np.empty(n)
    for r in range(m):
        if ended[a, r]:
            continue
        c = cur[a, r]
        # fleet state: own capacity and deployed flag, the other live robots' mean and largest
        # capacity, their share of the fleet
        count = count_all - livef[r]
        for k in range(K):
            state[k] = rem[a, r, k]
            state[K + 1 + k] = (tot[k] - rem[a, r, k] * livef[r]) / max(count, 1.0)
            big = -1.0
            if m > 1:
                for o in range(m):
                    if o != r and livef[o] > 0.0 and rem[a, o, k] > big:
                        big = rem[a, o, k]
            state[2 * K + 1 + k] = max(big, 0.0)
        state[K] = 1.0 if used[a, r] else 0.0
        state[3 * K + 1] = count / share_div
        for x in range(d):
            q[x] = 0.0
        for s in range(S):
            v = state[s]
            for x in range(d):
                q[x] += v * w_state_t[s, x]
        for x in range(d):
            q[x] = qR[row, r, x] + qN[row, c, x] + q[x] + b_state[x]
        # glimpse: per head, softmax over the open tasks
        for h in range(heads):
            for j in range(n):
                sc[j] = 0.0
            for k in range(dh):
                v = q[h * dh + k]
                for j in range(n):
                    sc[j] += v * kg_t[row, h, k, j]
            top = -np.inf
            for j in range(n):
                if fit[a, r, j]:
                    sc[j] = sc[j] / sqrt_dh
                    if sc[j] > top:
                        top = sc[j]
            tot_e = 0.0
            for j in range(n):
                if fit[a, r, j]:
                    sc[j] = math.exp(sc[j] - top)
                    tot_e += sc[j]
            for k in range(dh):
                g[h * dh + k] = 0.0
            for j in range(n):
                if fit[a, r, j]:
                    w = sc[j] / tot_e
                    for k in range(dh):
                        g[h * dh + k] += w * vg[row, h, j, k]
        # compatibilities (output projection folded into wk) and the move terms
        for j in range(n):
            ut[j] = 0.0
        u_end = 0.0
        for x in range(d):
            v = g[x]
            u_end += v * e_end[x]
            for j in range(n):
                ut[j] += v * wk[row, x, j]
        ret_cur = leg_rt[r, c] if c < n else 0.0
        rowterm = tw[2] * act0[r] * (0.0 if used[a, r] else 1.0) - tw[3] * closed * ret_cur
        o0 = r * (n + 1)
        for j in range(n):
            if not fit[a, r, j]:
                continue
            others_fit = (nfit[j] - 1.0) / share_div
            alt = lo2[j] if arg1[j] == r else lo1[j]
            length = lens[c, j]
            closer = alt - length if np.isfinite(alt) else 1.0
            closer = min(max(closer, -1.0), 1.0)
            u = ut[j] * scale + base[r, j] + tw[1] * legs[c, j] + tw[4] * length + tw[5] * others_fit + tw[6] * closer
            u += rowterm
            out[o0 + j] = _CLIP * math.tanh(u / _CLIP) if clip else u
        ue = u_end / sqrt_d + b_end
        out[o0 + n] = _CLIP * math.tanh(ue / _CLIP) if clip else ue


@njit(cache=True, nogil=True)
def run(
    max_steps,
    step0,
    noise,
    sample,
    first,
    which,
    served,
    rem,
    cur,
    used,
    ended,
    fit,
    route,
    route_len,
    demand,
    clip,
    qR,
    qN,
    w_state_t,
    b_state,
    kg_t,
    vg,
    wk,
    e_end,
    b_end,
    base,
    legs,
    lens,
    leg_rt,
    act0,
    tw,
    closed,
    heads,
):  # pragma: no cover
    """Up to ``max_steps`` steps of every rollout (the reference's ``decode`` loop body; step
    numbers start at ``step0``: the first move ``first[a] >= 0`` replaces step 0's argmax),
    moves appended to ``route [A, m, n]`` / ``route_len [A, m]``; ``noise [A, m·(n+1)]``
    (Gumbel, added where ``sample``) when it has rows (then ``max_steps`` is 1). Returns the
    steps taken and whether every rollout is done."""
    A, m, n = fit.shape
    K = rem.shape[2]
    M = m * (n + 1)
    u = np.empty(M)
    livea = np.empty(A, np.bool_)
    noisy = noise.shape[0] > 0
    for s in range(max_steps + 1):
        if update(served, rem, ended, fit, demand) == 0:
            return s, True
        if s == max_steps:
            return s, False
        for a in range(A):
            live = False
            for r in range(m):
                if not ended[a, r]:
                    live = True
            livea[a] = live
        for a in range(A):
            if not livea[a]:
                continue
            rollout_logits(
                a,
                which[a],
                u,
                clip,
                rem,
                used,
                ended,
                fit,
                cur,
                qR,
                qN,
                w_state_t,
                b_state,
                kg_t,
                vg,
                wk,
                e_end,
                b_end,
                base,
                legs,
                lens,
                leg_rt,
                act0,
                tw,
                closed,
                heads,
            )
            if noisy:
                f = 1.0 if sample[a] else 0.0
                for i in range(M):
                    u[i] = u[i] + noise[a, i] * f
            best = 0
            for i in range(1, M):
                if u[i] > u[best]:
                    best = i
            if step0 + s == 0 and first[a] >= 0:
                best = first[a]
            r, j = best // (n + 1), best % (n + 1)
            if j == n:
                ended[a, r] = True
            else:
                route[a, r, route_len[a, r]] = j
                route_len[a, r] += 1
                served[a, j] = True
                for k in range(K):
                    rem[a, r, k] -= demand[j, k]
                used[a, r] = True
                cur[a, r] = j
    return max_steps, False


@njit(cache=True, nogil=True)
def first_logits(
    out,
    which,
    served,
    rem,
    cur,
    used,
    ended,
    fit,
    demand,
    qR,
    qN,
    w_state_t,
    b_state,
    kg_t,
    vg,
    wk,
    e_end,
    b_end,
    base,
    legs,
    lens,
    leg_rt,
    act0,
    tw,
    closed,
    heads,
):  # pragma: no cover
    """``out [A, m·(n+1)]``: the clipped logits of the state given (step 0 of each row)."""
    update(served, rem, ended, fit, demand)
    for a in range(out.shape[0]):
        rollout_logits(
            a,
            which[a],
            out[a],
            True,
            rem,
            used,
            ended,
            fit,
            cur,
            qR,
            qN,
            w_state_t,
            b_state,
            kg_t,
            vg,
            wk,
            e_end,
            b_end,
            base,
            legs,
            lens,
            leg_rt,
            act0,
            tw,
            closed,
            heads,
        )


@njit(cache=True, nogil=True)
def fold_out(k_logit, w_out):  # pragma: no cover
    """``wk [T, d, n]`` with ``wk[t, x, j] = Σ_c k_logit[t, j, c] · w_out[c, x]``: the glimpse's
    output projection folded into the logit keys (a loop, not BLAS: a multi-threaded BLAS waits
    for its second thread on a loaded machine, milliseconds for this product)."""
    T, n, d = k_logit.shape
    out = np.empty((T, d, n))
    acc = np.empty(d)
    for t in range(T):
        for j in range(n):
            for x in range(d):
                acc[x] = 0.0
            for c in range(d):
                v = k_logit[t, j, c]
                for x in range(d):
                    acc[x] += v * w_out[c, x]
            for x in range(d):
                out[t, x, j] = acc[x]
    return out
