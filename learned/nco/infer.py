"""Inference: the encoder once in torch (one thread), then the decoder without torch, in
float64, for A rollouts of one instance at a time (A = augmentations × starts × samples).

The decoder is the torch one (:mod:`learned.nco.model`, the state and terms of
:mod:`learned.nco.construct`): the per-instance projections are computed once, and every step
recomputes each robot's query, since the fleet state in it changes with every move. Two
engines take the same decisions (greedy decisions match the torch decoder's;
tests/learned/test_nco.py checks both): ``"numba"`` (the default), the compiled step loop of
:mod:`learned.nco.decode_jit`, one rollout and one robot at a time, and ``"numpy"``, the
reference, whole ``[A, m, n]`` arrays per step (:class:`NumpyStep`, :func:`decode_numpy`). Moves
whose logits are equal in exact arithmetic (interchangeable robots; two robots whose one open
task is the same) go to the lowest index in the compiled loop, where the reference's BLAS
rounding (~1e-15) picks one.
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
from learned.nco.construct import FIT_TOL
from learned.nco.model import CLIP, NcoModel


#: The compiled kernels' weight arguments, in their order (:mod:`learned.nco.decode_jit`).
KERNEL_WEIGHTS = (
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


def kernel_weights(c: dict) -> tuple:
    """``c``'s arrays named by :data:`KERNEL_WEIGHTS`, in that order."""
    return tuple(c[k] for k in KERNEL_WEIGHTS)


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
    w_state: np.ndarray  # [d, STATE_DIM]
    b_state: np.ndarray  # [d]
    w_out: np.ndarray  # [d, d]
    k_end: np.ndarray  # [d]
    b_end: float
    terms: np.ndarray  # [4]
    heads: int

    @classmethod
    def of(cls, model: NcoModel) -> DecoderWeights:
        dec = model.decoder
        f = lambda t: t.detach().double().numpy().copy()  # noqa: E731
        return cls(
            f(dec.q_state.weight),
            f(dec.q_state.bias),
            f(dec.out.weight),
            f(dec.k_end),
            float(dec.b_end.detach()),
            f(dec.terms),
            dec.heads,
        )


def encode_many(
    model: NcoModel, instance: Instance, transforms: Sequence[int], deployed: np.ndarray | None = None
) -> tuple[Encoded, dict[str, np.ndarray]]:
    """Features (transform 0) and the decoder's per-instance projections for each transform, ``[A, ...]``."""
    encs = [encode(instance, deployed=deployed, transform=t) for t in transforms]
    with torch.no_grad(), torch_threads(1):
        task = torch.from_numpy(np.stack([e.task for e in encs]))
        robot = torch.from_numpy(np.stack([e.robot for e in encs]))
        h_t, h_r = model.encoder(task, robot)
        pre = model.decoder.precompute(h_t, h_r)
    return encs[0], {k: v.double().numpy() for k, v in pre.items()}


def fleet_state(rem: np.ndarray, used: np.ndarray, ended: np.ndarray) -> np.ndarray:
    """numpy twin of :func:`learned.nco.construct.fleet_state` (no padding: every robot is real).
    The largest of the others is the second largest for the largest robot, else the largest
    (tie-safe: with two equal maxima both values are the same)."""
    m = rem.shape[1]
    live = (~ended)[..., None]
    livef = live.astype(np.float64)
    count = livef.sum(1, keepdims=True) - livef
    lr = rem * livef
    mean = (lr.sum(1, keepdims=True) - lr) / np.maximum(count, 1.0)
    if m > 1:
        big = np.where(live, rem, -1.0)
        top = np.sort(big, axis=1)
        top1, top2 = top[:, -1:], top[:, -2:-1]
        other = np.maximum(np.where(big == top1, top2, top1), 0.0)
    else:
        other = np.zeros_like(rem)
    return np.concatenate([rem, used[..., None], mean, other, count / max(m - 1.0, 1.0)], axis=-1)


def fleet_terms(length: np.ndarray, fit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """numpy twin of the last two terms of :func:`learned.nco.construct.move_terms`: the share
    of the other live robots that could take each task, and how much closer the nearest of
    them stands (clip((alt − own) / S, ±1); 1 when none could)."""
    m = fit.shape[1]
    fitf = fit.astype(np.float64)
    others_fit = (fitf.sum(1, keepdims=True) - fitf) / max(m - 1.0, 1.0)
    if m > 1:
        far = np.where(fit, length, np.inf)
        part = np.partition(far, 1, axis=1)
        lo1, lo2 = part[:, :1], part[:, 1:2]
        alt = np.where(far == lo1, lo2, lo1)
        with np.errstate(invalid="ignore"):
            closer = np.where(np.isfinite(alt), alt - length, 1.0)
        closer = np.clip(closer, -1.0, 1.0)
    else:
        closer = np.ones_like(length)
    return others_fit, closer


class NumpyStep:
    """The decoder's logits for A rollouts of one instance (numpy twin of
    :meth:`learned.nco.construct.Construction.logits`)."""

    def __init__(self, enc: Encoded, pre: dict[str, np.ndarray], w: DecoderWeights, which: np.ndarray):
        A = len(which)
        n, m = enc.task.shape[0], enc.robot.shape[0]
        d = pre["q_robot"].shape[-1]
        H = w.heads
        self.n, self.m, self.d, self.H, self.dh, self.w = n, m, d, H, d // H, w
        self.qR, self.qN = pre["q_robot"][which], pre["q_node"][which]
        self.Kg_t = pre["k_glimpse"][which].reshape(A, n, H, d // H).transpose(0, 2, 3, 1)  # [A, H, dh, n]
        self.Vg = pre["v_glimpse"][which].reshape(A, n, H, d // H).transpose(0, 2, 1, 3)  # [A, H, n, dh]
        self.Kl_t = np.ascontiguousarray(pre["k_logit"][which].transpose(0, 2, 1))  # [A, d, n]
        self.reward = enc.reward.astype(np.float64)
        self.act0 = enc.activation.astype(np.float64)
        self.legs = np.concatenate([enc.leg_tt, enc.leg_rt], axis=0).astype(np.float64)  # [n+m, n]
        self.lens = np.concatenate([enc.len_tt, enc.len_rt], axis=0).astype(np.float64)
        self.leg_rt = enc.leg_rt.astype(np.float64)
        self.closed = float(enc.closed)
        self.w_out_t = np.ascontiguousarray(w.w_out.T)
        self.robots = np.arange(m)[None, :]
        self.scale = 1.0 / math.sqrt(d)
        # the terms that do not change while a rollout runs: reward, and the closed routes' return leg
        self.base = w.terms[0] * self.reward[None, :] + w.terms[3] * self.closed * self.leg_rt  # [m, n]

    def logits(
        self, cur: np.ndarray, rem: np.ndarray, used: np.ndarray, ended: np.ndarray, fit: np.ndarray, clip: bool = True
    ) -> np.ndarray:
        """``[A, m, n + 1]`` logits, -inf where illegal (last column: end); clipped C·tanh(·/C)
        unless ``clip`` is False (argmax needs no clipping: tanh is monotone)."""
        n, m, d, H, dh, w = self.n, self.m, self.d, self.H, self.dh, self.w
        A = cur.shape[0]
        aa = np.arange(A)[:, None]
        state = fleet_state(rem, used.astype(np.float64), ended)
        q = self.qR + self.qN[aa, cur] + state @ w.w_state.T + w.b_state  # [A, m, d]
        sc = (q.reshape(A, m, H, dh).transpose(0, 2, 1, 3) @ self.Kg_t) / math.sqrt(dh)  # [A, H, m, n]
        gmask = (fit | ~fit.any(-1, keepdims=True))[:, None]
        sc = np.where(gmask, sc, -np.inf)
        att = np.exp(sc - sc.max(-1, keepdims=True))
        att /= att.sum(-1, keepdims=True)
        glimpse = (att @ self.Vg).transpose(0, 2, 1, 3).reshape(A, m, d) @ self.w_out_t  # [A, m, d]
        leg, length = self.legs[cur], self.lens[cur]  # [A, m, n]
        tw = w.terms
        ret_cur = np.where(cur < n, self.leg_rt[self.robots, np.minimum(cur, n - 1)], 0.0)
        others_fit, closer = fleet_terms(length, fit)
        u = (
            np.matmul(glimpse, self.Kl_t) * self.scale
            + self.base
            + tw[1] * leg
            + tw[4] * length
            + tw[5] * others_fit
            + tw[6] * closer
        )
        u += (tw[2] * self.act0[None, :] * ~used - tw[3] * self.closed * ret_cur)[..., None]
        u_end = glimpse @ w.k_end / math.sqrt(d) + w.b_end
        uu = np.concatenate([u, u_end[..., None]], axis=-1)
        if clip:
            uu = CLIP * np.tanh(uu / CLIP)
        mask = np.concatenate([fit, ~ended[..., None]], axis=-1)
        return np.where(mask, uu, -np.inf)


ENGINES = ("numba", "numpy")
#: a deadline is checked between runs of the compiled step loop; a run's step count doubles
#: while one run takes less than this many seconds
CHUNK_S = 1e-3


def decode(
    enc: Encoded,
    pre: dict[str, np.ndarray],
    w: DecoderWeights,
    *,
    which: np.ndarray,
    sample: np.ndarray,
    first: np.ndarray | None = None,
    rng: np.random.Generator | None = None,
    deadline: float | None = None,
    engine: str = "numba",
) -> list[list[list[int]]]:
    """Decode ``len(which)`` rollouts; rollout a uses projection row ``which[a]``, samples its
    moves when ``sample[a]`` (else argmax), and takes the first move ``first[a]`` (a flat index
    into robots × (tasks ∪ {end})) when given and >= 0. Returns index routes per rollout.

    Past ``deadline`` (a ``time.perf_counter()`` value, checked before each step when sampling,
    else between runs of steps of at most ~:data:`CHUNK_S` seconds) the rollouts stop where they
    are: their routes so far are feasible (capacity and each task once hold after every step)
    but unfinished. ``engine``: ``"numba"`` (the compiled loop of :mod:`learned.nco.decode_jit`)
    or ``"numpy"`` (the reference, :func:`decode_numpy`); both take the same decisions."""
    if engine == "numpy":
        return decode_numpy(enc, pre, w, which=which, sample=sample, first=first, rng=rng, deadline=deadline)
    if engine != "numba":
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    from learned.nco import decode_jit

    A = len(which)
    n, m = enc.task.shape[0], enc.robot.shape[0]
    c = jit_consts(enc, pre, w)
    demand = c["demand"]
    served = np.zeros((A, n), bool)
    rem = np.broadcast_to(enc.capacity.astype(np.float64), (A, m, enc.capacity.shape[1])).copy()
    cur = np.broadcast_to(np.arange(m, dtype=np.int64) + n, (A, m)).copy()
    used = np.zeros((A, m), bool)
    ended = np.zeros((A, m), bool)
    fit = np.zeros((A, m, n), bool)
    route = np.zeros((A, m, n), np.int64)
    route_len = np.zeros((A, m), np.int64)
    any_sample = bool(np.any(sample)) and rng is not None
    which = np.ascontiguousarray(which, dtype=np.int64)
    sample = np.ascontiguousarray(sample, dtype=np.bool_)
    first = np.full(A, -1, np.int64) if first is None else np.ascontiguousarray(first, dtype=np.int64)
    no_noise = np.zeros((0, m * (n + 1)))
    consts = (
        demand,
        any_sample,
        *kernel_weights(c),
    )
    state = (served, rem, cur, used, ended, fit, route, route_len)
    step = 0
    if any_sample:
        while deadline is None or time.perf_counter() < deadline:
            if decode_jit.update(served, rem, ended, fit, demand) == 0:
                break
            noise = rng.gumbel(size=(A, m * (n + 1)))
            decode_jit.run(1, step, noise, sample, first, which, *state, *consts)
            step += 1
    elif deadline is None:
        _, done = decode_jit.run(n + m + 1, 0, no_noise, sample, first, which, *state, *consts)
        assert done
    else:
        chunk = 1
        while time.perf_counter() < deadline:
            t0 = time.perf_counter()
            steps, done = decode_jit.run(chunk, step, no_noise, sample, first, which, *state, *consts)
            step += steps
            if done:
                break
            if time.perf_counter() - t0 < CHUNK_S:
                chunk *= 2
    return [[route[a, r, : route_len[a, r]].tolist() for r in range(m)] for a in range(A)]


def jit_consts(enc: Encoded, pre: dict[str, np.ndarray], w: DecoderWeights) -> dict:
    """The compiled decoder's per-encoding arrays (float64, C order; the reference's
    :class:`NumpyStep` terms, with the glimpse's output projection folded into the logit keys:
    ``wk = w_outᵀ · k_logitᵀ [T, d, n]`` and ``e_end = w_outᵀ · k_end``)."""
    from learned.nco import decode_jit

    T, n, d = pre["k_glimpse"].shape
    H = w.heads
    f = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    w_out_t = f(w.w_out.T)
    leg_rt = f(enc.leg_rt)
    closed = float(enc.closed)
    return {
        "demand": f(enc.demand),
        "q_robot": f(pre["q_robot"]),
        "q_node": f(pre["q_node"]),
        "w_state_t": f(w.w_state.T),
        "b_state": f(w.b_state),
        "kg_t": f(pre["k_glimpse"].reshape(T, n, H, d // H).transpose(0, 2, 3, 1)),
        "vg": f(pre["v_glimpse"].reshape(T, n, H, d // H).transpose(0, 2, 1, 3)),
        "wk": decode_jit.fold_out(f(pre["k_logit"]), f(w.w_out)),
        "e_end": f(w_out_t @ w.k_end),
        "b_end": float(w.b_end),
        "base": f(w.terms[0] * enc.reward.astype(np.float64)[None, :] + w.terms[3] * closed * leg_rt),
        "legs": f(np.concatenate([enc.leg_tt, enc.leg_rt], axis=0)),
        "lens": f(np.concatenate([enc.len_tt, enc.len_rt], axis=0)),
        "leg_rt": leg_rt,
        "act0": f(enc.activation),
        "tw": f(w.terms),
        "closed": closed,
        "heads": int(H),
    }


def first_logits(enc: Encoded, pre: dict[str, np.ndarray], w: DecoderWeights, engine: str = "numba") -> np.ndarray:
    """Step-0 logits ``[A, m·(n+1)]`` of every projection row (masked moves are -inf)."""
    if engine == "numpy":
        return first_logits_numpy(enc, pre, w)
    if engine != "numba":
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    from learned.nco import decode_jit

    A = pre["q_robot"].shape[0]
    n, m = enc.task.shape[0], enc.robot.shape[0]
    c = jit_consts(enc, pre, w)
    out = np.empty((A, m * (n + 1)))
    rem = np.broadcast_to(enc.capacity.astype(np.float64), (A, m, enc.capacity.shape[1])).copy()
    cur = np.broadcast_to(np.arange(m, dtype=np.int64) + n, (A, m)).copy()
    decode_jit.first_logits(
        out,
        np.arange(A, dtype=np.int64),
        np.zeros((A, n), bool),
        rem,
        cur,
        np.zeros((A, m), bool),
        np.zeros((A, m), bool),
        np.zeros((A, m, n), bool),
        c["demand"],
        *kernel_weights(c),
    )
    return out


def decode_numpy(
    enc: Encoded,
    pre: dict[str, np.ndarray],
    w: DecoderWeights,
    *,
    which: np.ndarray,
    sample: np.ndarray,
    first: np.ndarray | None = None,
    rng: np.random.Generator | None = None,
    deadline: float | None = None,
) -> list[list[list[int]]]:
    """The numpy reference of :func:`decode` (whole ``[A, m, n]`` arrays per step; the deadline
    is checked before each step)."""
    A = len(which)
    n, m = enc.task.shape[0], enc.robot.shape[0]
    demand = enc.demand.astype(np.float64)
    step_logits = NumpyStep(enc, pre, w, which)
    aa = np.arange(A)
    served = np.zeros((A, n), bool)
    rem = np.broadcast_to(enc.capacity.astype(np.float64), (A, m, enc.capacity.shape[1])).copy()
    cur = np.broadcast_to(np.arange(m) + n, (A, m)).copy()
    used = np.zeros((A, m), bool)
    ended = np.zeros((A, m), bool)
    routes: list[list[list[int]]] = [[[] for _ in range(m)] for _ in range(A)]
    any_sample = bool(sample.any()) and rng is not None
    step = 0
    while True:
        if deadline is not None and time.perf_counter() >= deadline:
            break
        fit = (demand[None, None, :, :] <= rem[:, :, None, :] + FIT_TOL).all(-1)
        fit &= ~served[:, None, :] & ~ended[..., None]
        ended |= ~fit.any(-1)
        live = ~ended.all(-1)
        if not live.any():
            break
        u = step_logits.logits(cur, rem, used, ended, fit, clip=any_sample).reshape(A, m * (n + 1))
        if any_sample:
            u = u + rng.gumbel(size=u.shape) * sample[:, None]
        a = u.argmax(-1)
        if step == 0 and first is not None:
            a = np.where(first >= 0, first, a)
        step += 1
        r, j = a // (n + 1), a % (n + 1)
        ia, r, j = aa[live], r[live], j[live]
        is_end = j == n
        ended[ia[is_end], r[is_end]] = True
        t = ~is_end
        for x, y, z in zip(ia[t].tolist(), r[t].tolist(), j[t].tolist()):
            routes[x][y].append(z)
        a_t, r_t, j_t = ia[t], r[t], j[t]
        served[a_t, j_t] = True
        rem[a_t, r_t] -= demand[j_t]
        used[a_t, r_t] = True
        cur[a_t, r_t] = j_t
    return routes


def first_logits_numpy(enc: Encoded, pre: dict[str, np.ndarray], w: DecoderWeights) -> np.ndarray:
    """The numpy reference of :func:`first_logits`."""
    A = pre["q_robot"].shape[0]
    n, m = enc.task.shape[0], enc.robot.shape[0]
    demand, cap = enc.demand.astype(np.float64), enc.capacity.astype(np.float64)
    fit = np.broadcast_to((demand[None, :, :] <= cap[:, None, :] + FIT_TOL).all(-1), (A, m, n)).copy()
    ended = ~fit.any(-1)
    fit &= ~ended[..., None]
    cur = np.broadcast_to(np.arange(m) + n, (A, m)).copy()
    rem = np.broadcast_to(cap, (A,) + cap.shape).copy()
    u = NumpyStep(enc, pre, w, np.arange(A)).logits(cur, rem, np.zeros((A, m), bool), ended, fit)
    return u.reshape(A, -1)
