"""Where the compiled ``nco`` decoder and the numpy reference disagree, and by how much: along
the reference's own trajectory (×8 isometries × 8 starts, greedy) every step's argmax of both
engines on the same state, on the committed sets of benchmarks/nco_plans.py. A disagreement
whose compiled margin is 0 is an exact tie there (the lowest index wins) that the reference's
BLAS rounding broke.

    .venv/bin/python benchmarks/nco_tie_audit.py [--sets cvrplib tiny]
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np
import torch

from learned.nco import decode_jit, infer, plugin
from learned.nco.construct import FIT_TOL

from nco_plans import SETS, instances


def audit(inst, model, w, T: int = 8, starts: int = 8):
    enc, pre = infer.encode_many(model, inst, list(range(T)))
    logits0 = infer.first_logits(enc, pre, w, engine="numpy")  # plugin's first moves, from the reference
    order = np.argsort(-logits0, axis=-1, kind="stable")[:, :starts]
    first_moves = np.where(np.isfinite(np.take_along_axis(logits0, order, -1)), order, -1)
    which = np.concatenate([np.arange(T), np.repeat(np.arange(T), starts - 1)])
    first = np.concatenate([np.full(T, -1), first_moves[:, 1:].reshape(-1)])
    A, n, m = len(which), enc.task.shape[0], enc.robot.shape[0]
    c = infer.jit_consts(enc, pre, w)
    consts = [
        c[k]
        for k in (
            "q_robot",
            "q_node",
            "w_state_t",
            "b_state",
            "kg_t",
            "vg",
            "wk",
            "e_end",
            "b_end",
            "base",
            "legs",
            "lens",
            "leg_rt",
            "act0",
            "tw",
            "closed",
            "heads",
        )
    ]
    demand = enc.demand.astype(np.float64)
    ref = infer.NumpyStep(enc, pre, w, which)
    served = np.zeros((A, n), bool)
    rem = np.broadcast_to(enc.capacity.astype(np.float64), (A, m, demand.shape[1])).copy()
    cur = np.broadcast_to(np.arange(m, dtype=np.int64) + n, (A, m)).copy()
    used, ended = np.zeros((A, m), bool), np.zeros((A, m), bool)
    decisions, worst, out = 0, 0.0, []
    v = np.empty(m * (n + 1))
    for step in range(n + m + 1):
        fit = (demand[None, None] <= rem[:, :, None] + FIT_TOL).all(-1) & ~served[:, None] & ~ended[..., None]
        ended |= ~fit.any(-1)
        live = ~ended.all(-1)
        if not live.any():
            break
        u = ref.logits(cur, rem, used, ended, fit, clip=False).reshape(A, -1)
        a = u.argmax(-1)
        for x in np.flatnonzero(live):
            decode_jit.rollout_logits(x, which[x], v, False, rem, used, ended, fit, cur, *consts)
            ok = np.isfinite(u[x])
            worst = max(worst, float(np.abs(u[x][ok] - v[ok]).max()))
            if step == 0 and first[x] >= 0:
                continue
            decisions += 1
            b = int(v.argmax())
            if b != a[x]:
                out.append((float(u[x][a[x]] - u[x][b]), float(v[b] - v[a[x]])))
        if step == 0:
            a = np.where(first >= 0, first, a)
        r, j = a // (n + 1), a % (n + 1)
        ia, r, j = np.arange(A)[live], r[live], j[live]
        end = j == n
        ended[ia[end], r[end]] = True
        t = ~end
        served[ia[t], j[t]] = True
        rem[ia[t], r[t]] -= demand[j[t]]
        used[ia[t], r[t]] = True
        cur[ia[t], r[t]] = j[t]
    return decisions, worst, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", nargs="*", default=list(SETS))
    args = ap.parse_args()
    torch.set_num_threads(1)
    model, w = plugin.load("")
    total, worst, dis, where = 0, 0.0, [], Counter()
    insts = instances(args.sets)
    for inst in insts:
        d, wd, out = audit(inst, model, w)
        total, worst = total + d, max(worst, wd)
        dis += out
        where[inst.name] += len(out)
    print(f"{len(insts)} instances, {total} argmax decisions; largest |logit difference| {worst:.2e}")
    print(
        f"{len(dis)} disagree; reference's margin between the two moves at most "
        f"{max((x for x, _ in dis), default=0.0):.2e}, compiled margin at most {max((y for _, y in dis), default=0.0):.2e}"
    )
    print({k: c for k, c in where.items() if c})


if __name__ == "__main__":
    main()
