"""Inference: the encoder once in torch (one thread), then the decoder in numpy with cached
projections, for A rollouts of one instance at a time (A = augmentations × starts × samples).

The decoder is the torch one (:mod:`learned.nco.model`) computed incrementally: each robot's
glimpse scores change only when that robot moves, so they are cached as exponentials with the
running sums of the glimpse; a served task is subtracted from every robot's sums, and only the
moving robot's row is recomputed. float64 throughout (greedy decisions match the torch
decoder's; tests/learned/test_nco.py checks it).
"""

from __future__ import annotations

import math
import time
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import torch

from mrta_opt.instance import Instance
from learned.nco.features import Encoded, encode
from learned.nco.model import CLIP, NcoModel
from learned.nco.rollout import FIT_TOL


@contextmanager
def torch_threads(n: int):
    old = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(old)


@dataclass(frozen=True)
class DecoderWeights:
    w_state: np.ndarray  # [d, K+1]
    b_state: np.ndarray  # [d]
    w_out: np.ndarray    # [d, d]
    k_end: np.ndarray    # [d]
    b_end: float
    terms: np.ndarray    # [4]
    heads: int

    @classmethod
    def of(cls, model: NcoModel) -> DecoderWeights:
        dec = model.decoder
        f = lambda t: t.detach().double().numpy().copy()  # noqa: E731
        return cls(f(dec.q_state.weight), f(dec.q_state.bias), f(dec.out.weight), f(dec.k_end),
                   float(dec.b_end.detach()), f(dec.terms), dec.heads)


def encode_many(model: NcoModel, instance: Instance, transforms: Sequence[int],
                deployed: np.ndarray | None = None) -> tuple[Encoded, dict[str, np.ndarray]]:
    """Features (transform 0) and the decoder's per-instance projections for each transform, ``[A, ...]``."""
    encs = [encode(instance, deployed=deployed, transform=t) for t in transforms]
    with torch.no_grad(), torch_threads(1):
        task = torch.from_numpy(np.stack([e.task for e in encs]))
        robot = torch.from_numpy(np.stack([e.robot for e in encs]))
        h_t, h_r = model.encoder(task, robot)
        pre = model.decoder.precompute(h_t, h_r)
    return encs[0], {k: v.double().numpy() for k, v in pre.items()}


def decode(enc: Encoded, pre: dict[str, np.ndarray], w: DecoderWeights, *, which: np.ndarray,
           sample: np.ndarray, first: np.ndarray | None = None,
           rng: np.random.Generator | None = None, deadline: float | None = None) -> list[list[list[int]]]:
    """Decode ``len(which)`` rollouts; rollout a uses projection row ``which[a]``, samples its
    moves when ``sample[a]`` (else argmax), and takes the first move ``first[a]`` (a flat index
    into robots × (tasks ∪ {end})) when given and >= 0. Returns index routes per rollout.

    Past ``deadline`` (a ``time.perf_counter()`` value, checked before each step; a step of a
    1 000-task instance took 50 ms) the rollouts stop where they are: their routes so far are
    feasible (capacity and each task once hold after every step) but unfinished."""
    A = len(which)
    n, m = enc.task.shape[0], enc.robot.shape[0]
    d = pre["q_robot"].shape[-1]
    H = w.heads
    dh = d // H
    qR, qN = pre["q_robot"][which], pre["q_node"][which]
    Kg = pre["k_glimpse"][which].reshape(A, n, H, dh).transpose(0, 2, 1, 3)     # [A, H, n, dh]
    Vg = pre["v_glimpse"][which].reshape(A, n, H, dh).transpose(0, 2, 1, 3)
    Kl = pre["k_logit"][which]                                                    # [A, n, d]
    demand = enc.demand.astype(np.float64)
    reward = enc.reward.astype(np.float64)
    act0 = enc.activation.astype(np.float64)
    legs = np.concatenate([enc.leg_tt, enc.leg_rt], axis=0).astype(np.float64)   # [n+m, n]
    leg_rt = enc.leg_rt.astype(np.float64)
    closed = float(enc.closed)
    tw = w.terms
    aa = np.arange(A)

    served = np.zeros((A, n), bool)
    rem = np.broadcast_to(enc.capacity.astype(np.float64), (A, m, enc.capacity.shape[1])).copy()
    cur = np.broadcast_to(np.arange(m) + n, (A, m)).copy()
    used = np.zeros((A, m), bool)
    ended = np.zeros((A, m), bool)
    fit = np.broadcast_to((demand[None, :, :] <= rem[0][:, None, :] + FIT_TOL).all(-1), (A, m, n)).copy()
    E = np.empty((A, m, H, n))
    U = np.empty((A, m, H, dh))
    S = np.empty((A, m, H))
    routes = [[[] for _ in range(m)] for _ in range(A)]

    def refresh(a: np.ndarray, r: np.ndarray) -> None:
        """Recompute the cached glimpse of robots ``r`` of rollouts ``a`` (after they moved)."""
        state = np.concatenate([rem[a, r], used[a, r, None].astype(np.float64)], axis=-1)
        q = qR[a, r] + qN[a, cur[a, r]] + state @ w.w_state.T + w.b_state            # [P, d]
        sc = np.einsum("phc,phnc->phn", q.reshape(-1, H, dh), Kg[a]) / math.sqrt(dh)
        e = np.exp(sc - sc.max(-1, keepdims=True))
        E[a, r] = e
        ef = e * fit[a, r][:, None, :]
        U[a, r] = np.einsum("phn,phnc->phc", ef, Vg[a])
        S[a, r] = ef.sum(-1)

    base = tw[0] * reward[None, :] + tw[3] * closed * leg_rt                        # [m, n] fixed part
    T = np.empty((A, m, n))                                                      # move terms per robot

    def terms(a: np.ndarray, r: np.ndarray) -> None:
        c = cur[a, r]
        ret = np.where(c < n, leg_rt[r, np.minimum(c, n - 1)], 0.0)
        T[a, r] = base[r] + tw[1] * legs[c] + (tw[2] * act0[r] * ~used[a, r] - tw[3] * closed * ret)[:, None]

    pa, pr = np.repeat(aa, m), np.tile(np.arange(m), A)
    refresh(pa, pr)
    terms(pa, pr)
    scale = 1.0 / math.sqrt(d)
    w_out_t = np.ascontiguousarray(w.w_out.T)
    Kl_t = np.ascontiguousarray(Kl.transpose(0, 2, 1))                            # [A, d, n]
    any_sample = bool(sample.any())
    step = 0
    while True:
        if deadline is not None and time.perf_counter() >= deadline:
            break
        ended |= ~fit.any(-1)
        live = ~ended.all(-1)
        if not live.any():
            break
        glimpse = (U / np.where(S > 0, S, 1.0)[..., None]).reshape(A, m, d) @ w_out_t
        u = np.matmul(glimpse, Kl_t) * scale + T                                    # [A, m, n]
        u_end = glimpse @ w.k_end * scale + w.b_end                                  # [A, m]
        if any_sample:  # the clipped logits; argmax alone needs no clipping (tanh is monotone)
            u = CLIP * np.tanh(u / CLIP)
            u_end = CLIP * np.tanh(u_end / CLIP)
        u = np.where(fit, u, -np.inf).reshape(A, m * n)
        u_end = np.where(ended, -np.inf, u_end)
        if any_sample and rng is not None:
            u = u + rng.gumbel(size=u.shape) * sample[:, None]
            u_end = u_end + rng.gumbel(size=u_end.shape) * sample[:, None]
        bt, be = u.argmax(-1), u_end.argmax(-1)
        take_end = u_end[aa, be] > u[aa, bt]
        r = np.where(take_end, be, bt // n)
        j = np.where(take_end, n, bt % n)
        if step == 0 and first is not None:
            r = np.where(first >= 0, first // (n + 1), r)
            j = np.where(first >= 0, first % (n + 1), j)
        step += 1
        ia = aa[live]
        r, j = r[live], j[live]
        is_end = j == n
        if is_end.any():
            ended[ia[is_end], r[is_end]] = True
            fit[ia[is_end], r[is_end]] = False
        t = ~is_end
        if t.any():
            a, rr, jj = ia[t], r[t], j[t]
            for x, y, z in zip(a.tolist(), rr.tolist(), jj.tolist()):
                routes[x][y].append(z)
            served[a, jj] = True
            rem[a, rr] -= demand[jj]
            used[a, rr] = True
            cur[a, rr] = jj
            # every robot that could take the served task drops it from its glimpse sums
            f = fit[a, :, jj]                                                        # [P, m]
            e = E[a, :, :, jj] * f[:, :, None]                                       # [P, m, H]
            U[a] -= e[..., None] * Vg[a, :, jj][:, None, :, :]
            S[a] -= e
            fit[a, :, jj] = False
            fit[a, rr] &= (demand[None, :, :] <= rem[a, rr][:, None, :] + FIT_TOL).all(-1)
            refresh(a, rr)
            terms(a, rr)
    return routes


def first_logits(enc: Encoded, pre: dict[str, np.ndarray], w: DecoderWeights) -> np.ndarray:
    """Step-0 logits ``[A, m·(n+1)]`` of every projection row (masked moves are -inf)."""
    A = pre["q_robot"].shape[0]
    n, m = enc.task.shape[0], enc.robot.shape[0]
    d, H = pre["q_robot"].shape[-1], w.heads
    dh = d // H
    demand, cap = enc.demand.astype(np.float64), enc.capacity.astype(np.float64)
    fit = (demand[None, :, :] <= cap[:, None, :] + FIT_TOL).all(-1)                 # [m, n]
    state = np.concatenate([cap, np.zeros((m, 1))], axis=-1)
    q = pre["q_robot"] + pre["q_node"][:, n:] + state @ w.w_state.T + w.b_state       # [A, m, d]
    Kg = pre["k_glimpse"].reshape(A, n, H, dh)
    Vg = pre["v_glimpse"].reshape(A, n, H, dh)
    sc = np.einsum("amhc,anhc->amhn", q.reshape(A, m, H, dh), Kg) / math.sqrt(dh)
    sc = np.where((fit | ~fit.any(-1, keepdims=True))[None, :, None, :], sc, -np.inf)
    att = np.exp(sc - sc.max(-1, keepdims=True))
    att /= att.sum(-1, keepdims=True)
    glimpse = np.einsum("amhn,anhc->amhc", att, Vg).reshape(A, m, d) @ w.w_out.T
    legs = enc.leg_rt.astype(np.float64)
    u = np.einsum("amd,and->amn", glimpse, pre["k_logit"]) / math.sqrt(d)
    u += w.terms[0] * enc.reward + w.terms[1] * legs + w.terms[2] * enc.activation[:, None] \
        + w.terms[3] * float(enc.closed) * legs
    u_end = glimpse @ w.k_end / math.sqrt(d) + w.b_end
    logits = CLIP * np.tanh(np.concatenate([u, u_end[..., None]], axis=-1) / CLIP)
    ended = ~fit.any(-1)
    mask = np.concatenate([fit & ~ended[:, None], ~ended[:, None]], axis=-1)
    return np.where(mask[None], logits, -np.inf).reshape(A, -1)
