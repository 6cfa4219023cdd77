"""ng-route relaxation (Baldacci, Mingozzi & Roberti 2011): each task j has a neighbourhood
N(j) of its ``size`` nearest tasks (j first). A partial route remembers the visited tasks that
are still in the neighbourhood of every task visited since, and may not revisit those; routes
may revisit a task only after leaving its neighbourhood. Elementary routes are ng-routes, so
pricing over ng-routes gives a valid (weaker) bound with far fewer labels than elementarity.

The memory of a label at task j is a subset of N(j), stored as a ``size``-bit mask over N(j)'s
positions (bit 0 = j itself); the tables below give, for every arc i -> j, whether j is in the
memory at i and the memory at j after the move.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrta_opt.budget.interrupt import check

MAX_SIZE = 8  # masks are uint8
#: Transition-table cells computed per step (bounds the temporary memory).
CHUNK_CELLS = 4_000_000


@dataclass(frozen=True)
class NgTables:
    size: int
    neighbours: np.ndarray  # [n, size] task indices, row j starts with j
    pos: np.ndarray  # [n, n] int8: position of task b in N(a), -1 if absent
    trans: np.ndarray  # [n, n, 2**size] uint8: memory at b after a -> b, from memory at a


def table_bytes(n: int, size: int) -> int:
    """Bytes :func:`ng_tables` holds for ``n`` tasks: the ``[n, n, 2**size]`` uint8 transitions,
    the ``[n, n, size]`` int8 and uint8 arrays they are built from and the ``[n, n]`` positions."""
    size = max(1, min(int(size), max(n, 1), MAX_SIZE))
    return n * n * (2**size + 2 * size + 1)


def ng_tables(dist: np.ndarray, size: int, deadline: float = float("inf")) -> NgTables:
    """The tables for ``size``-neighbourhoods; :class:`~mrta_opt.budget.interrupt.Interrupted` past ``deadline``."""
    check(deadline)
    n = len(dist)
    size = max(1, min(int(size), n, MAX_SIZE))
    d = np.asarray(dist, dtype=float).copy()
    np.fill_diagonal(d, -1.0)  # j first
    neighbours = np.argsort(d, axis=1, kind="stable")[:, :size]
    pos = np.full((n, n), -1, dtype=np.int8)
    rows = np.repeat(np.arange(n), size)
    pos[rows, neighbours.ravel()] = np.tile(np.arange(size, dtype=np.int8), n)
    # q[a, b, s] = position in N(b) of the s-th neighbour of a (or -1)
    q = pos[:, neighbours].transpose(1, 0, 2)  # pos[b, N[a, s]] -> [a, b, s]
    check(deadline)
    # the s-th neighbour of a, as a bit of b's memory; for every memory mask of a, the OR of its
    # bits' images, built mask by mask (mask = a smaller mask plus its lowest bit)
    contrib = np.where(q >= 0, np.left_shift(1, np.maximum(q, 0)), 0).astype(np.uint8)  # [a, b, s]
    masks = 2**size
    trans = np.empty((n, n, masks), dtype=np.uint8)
    rows_per = max(1, CHUNK_CELLS // max(1, n * masks))
    for a0 in range(0, n, rows_per):
        check(deadline)
        a1 = min(n, a0 + rows_per)
        part = np.empty((masks, a1 - a0, n), dtype=np.uint8)
        part[0] = 1  # the task itself is always remembered
        for mk in range(1, masks):
            low = (mk & -mk).bit_length() - 1
            np.bitwise_or(part[mk & (mk - 1)], contrib[a0:a1, :, low], out=part[mk])
        trans[a0:a1] = part.transpose(1, 2, 0)
    return NgTables(size, neighbours, pos, trans)
