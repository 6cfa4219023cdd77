"""Enumerate every capacity-feasible task subset of a robot with its shortest visiting order.

Level-wise Held–Karp in numpy: a state is (subset, last task) with the shortest path from the
robot's start through the subset ending there; level L+1 extends level L by one task that
still fits. Used by the set-packing formulation of :mod:`mrta_opt.solvers.milp`,
where each surviving subset is one column. The work is the number of states, so callers cap
it (``max_states``) and fall back to the arc formulation beyond.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from mrta_opt.evaluator import CAPACITY_TOL
from mrta_opt.instance import Instance


class TooManyStates(Exception):
    """Enumeration would exceed its state budget."""


@dataclass(frozen=True)
class Columns:
    """All non-dominated subsets of one robot: ``masks [c]`` (bit j = task j), ``value [c]``."""

    masks: np.ndarray
    value: np.ndarray
    levels: tuple  # per level: (keys sorted, cost, prev_end) for reconstructing orders
    closing: np.ndarray  # [c] last task of the best order
    states: int = 0  # enumeration work done

    def order(self, col: int, n: int) -> list[int]:
        mask, end = int(self.masks[col]), int(self.closing[col])
        seq = []
        level = bin(mask).count("1")
        while mask:
            seq.append(end)
            keys, _, prev = self.levels[level - 1]
            pos = int(np.searchsorted(keys, mask * n + end))
            end_prev = int(prev[pos])
            mask ^= 1 << end
            end = end_prev
            level -= 1
        return seq[::-1]


def enumerate_columns(instance: Instance, robot: int, max_states: int, deadline: float | None = None) -> Columns:
    """Every capacity-feasible subset of ``robot`` with a positive, non-dominated value.

    Raises :class:`TooManyStates` beyond ``max_states`` states or past ``deadline``
    (a ``time.perf_counter()`` value; checked per level and per task of the domination pass)."""
    n = instance.n
    cap = instance.capacity[robot] + CAPACITY_TOL
    dem = instance.demand
    start = instance.robot_task_dist[robot]
    dist = instance.task_task_dist
    ok = np.all(dem <= cap, axis=1)
    ends = np.flatnonzero(ok)
    masks = np.int64(1) << ends.astype(np.int64)
    cost = start[ends].astype(float)
    load = dem[ends]
    prev = np.full(len(ends), -1, dtype=np.int64)
    levels = []
    total = len(ends)
    rate = 0.0
    all_masks, all_len, all_end = [], [], []
    while len(masks):
        key = masks * n + ends
        order = np.argsort(key, kind="stable")
        key, masks, ends, cost, load, prev = (
            key[order],
            masks[order],
            ends[order],
            cost[order],
            load[order],
            prev[order],
        )
        levels.append((key, cost, prev))
        closed = cost + (start[ends] if instance.return_to_start else 0.0)
        # best ending per subset
        o = np.lexsort((closed, masks))
        first = np.ones(len(o), dtype=bool)
        first[1:] = masks[o][1:] != masks[o][:-1]
        sel = o[first]
        all_masks.append(masks[sel])
        all_len.append(closed[sel])
        all_end.append(ends[sel])
        now = time.perf_counter()
        # predict this level's cost from the last one (seconds per candidate pair)
        if deadline is not None and now + rate * len(masks) * n > deadline:
            raise TooManyStates(f"robot {robot}: enumeration would overrun its time share")
        level_start, pairs = now, len(masks) * n
        # extend every state by every task not yet in it that still fits
        if len(masks) * n > 8 * max_states:  # the candidate arrays alone would be too large
            raise TooManyStates(f"robot {robot}: {len(masks)} states x {n} tasks to extend")
        s_idx, k_idx = np.nonzero(((masks[:, None] >> np.arange(n)) & 1) == 0)
        if len(s_idx) == 0:
            break
        new_load = load[s_idx] + dem[k_idx]
        fit = np.all(new_load <= cap, axis=1)
        s_idx, k_idx, new_load = s_idx[fit], k_idx[fit], new_load[fit]
        if len(s_idx) == 0:
            break
        new_mask = masks[s_idx] | (np.int64(1) << k_idx.astype(np.int64))
        new_cost = cost[s_idx] + dist[ends[s_idx], k_idx]
        new_key = new_mask * n + k_idx
        o = np.lexsort((new_cost, new_key))
        keep = np.ones(len(o), dtype=bool)
        keep[1:] = new_key[o][1:] != new_key[o][:-1]
        o = o[keep]
        total += len(o)
        if total > max_states:
            raise TooManyStates(f"robot {robot}: more than {max_states} (subset, last task) states")
        prev = ends[s_idx[o]]
        rate = max(rate, (time.perf_counter() - level_start) / max(pairs, 1))
        masks, ends, cost, load = new_mask[o], k_idx[o].astype(np.int64), new_cost[o], new_load[o]
    if not all_masks:
        empty = np.zeros(0, dtype=np.int64)
        return Columns(empty, np.zeros(0), tuple(levels), empty, total)
    masks = np.concatenate(all_masks)
    length = np.concatenate(all_len)
    closing = np.concatenate(all_end)
    member = ((masks[:, None] >> np.arange(n)) & 1).astype(bool)
    value = (member * instance.reward).sum(1) - instance.activation_cost[robot] - instance.distance_cost * length
    # a subset is dominated when dropping one of its tasks is at least as good (the dropped task
    # just stays unserved), and a non-positive subset is dominated by leaving the robot idle
    keep = value > 1e-12
    sorted_idx = np.argsort(masks)
    sorted_masks = masks[sorted_idx]
    for j in range(n):
        if deadline is not None and time.perf_counter() > deadline:
            raise TooManyStates(f"robot {robot}: the domination pass overran its time share")
        has = member[:, j] & keep
        sub = masks[has] ^ (np.int64(1) << j)
        pos = np.searchsorted(sorted_masks, sub)
        pos = np.minimum(pos, len(sorted_masks) - 1)
        found = sorted_masks[pos] == sub
        sub_val = np.where(found, value[sorted_idx[pos]], np.where(sub == 0, 0.0, -np.inf))
        dominated = sub_val >= value[has] - 1e-12
        idx = np.flatnonzero(has)
        keep[idx[dominated]] = False
    return Columns(masks[keep], value[keep], tuple(levels), closing[keep], total)
