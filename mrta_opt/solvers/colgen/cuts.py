"""Limited-memory subset-row cuts (Jepsen, Petersen, Spoorendonk & Pisinger 2008; limited
memory: Pecin, Pessoa, Poggi & Uchoa 2017) for the set-packing master.

**Validity.** The master's task rows say Σ_r a_jr x_r ≤ 1 for every task j (a_jr = visits of
j by route r; a task is served at most once). For three tasks S, add the three rows with
multiplier 1/2: Σ_r (Σ_{j∈S} a_jr / 2) x_r ≤ 3/2. Every x_r ≥ 0, so rounding each coefficient
down keeps the inequality; every integer solution has an integer left side, so the right
side rounds down too (Chvátal–Gomory, rank 1): **Σ_r ⌊Σ_{j∈S} a_jr / 2⌋ x_r ≤ 1** holds for
every plan (for every integer point of the task rows — static plans and, as they pack the
same rows, the time-aware model's too). It cuts fractional points such as three routes
each covering two of S at x = 1/2 (left side 3/2).

**Limited memory.** The coefficient is what a route pays when a state bit per cut flips on
each visit of a task of S and pays 1 each time it flips back (every second visit of S).
With a memory set M ⊇ S the bit is also reset when the route visits a task outside M: the
route then pays at most ⌊Σ_{j∈S} a_jr / 2⌋ (each payment still needs two visits of S, and
resetting only loses payments), so the limited-memory cut is a weakening of a valid
inequality (x ≥ 0): valid. Separation takes M just large enough that every route of the
LP solution keeps its full coefficient (the tasks each such route visits between its first
and last visit of S), so the violation found is the violation of the cut added; the
labelling carries fewer distinct states.

**Pricing.** Cut c's dual σ_c ≥ 0 costs σ_c at every payment, so a label carries the state
bits (one uint64: at most :data:`MAX_CUTS` cuts) and a label dominates another only if its
profit minus the duals of the cuts whose bit it has set and the other not is still ≥ the
other's (those are the payments it may owe and the other not). The completion bounds ignore
the cuts: their penalties only lower a completion's profit, so the bounds stay bounds.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Sequence

import numpy as np

#: Cuts a label's state can carry (bits of one uint64).
MAX_CUTS = 64


@dataclass(frozen=True)
class SubsetRow:
    """The cut Σ_r α_r x_r ≤ 1 of the three tasks ``tasks`` with memory ``memory`` (⊇ tasks)."""

    tasks: tuple[int, int, int]
    memory: frozenset[int]

    def coefficient(self, route: Sequence[int]) -> int:
        """α of a route (its task sequence): the limited-memory payment count."""
        s, state, paid = set(self.tasks), 0, 0
        for j in route:
            if j not in self.memory:
                state = 0
            if j in s:
                if state:
                    paid += 1
                state ^= 1
        return paid


@dataclass(frozen=True)
class CutTables:
    """The pricing's view of the cuts: per task the bits of the cuts containing it (``hit``) and
    of those whose memory holds it (``keep``), and the duals (``sigma``, ≥ 0)."""

    hit: np.ndarray  # [n] uint64
    keep: np.ndarray  # [n] uint64
    sigma: np.ndarray  # [C] float

    @classmethod
    def of(cls, cuts: Sequence[SubsetRow], sigma: np.ndarray, n: int) -> CutTables:
        if len(cuts) > MAX_CUTS:
            raise ValueError(f"at most {MAX_CUTS} subset-row cuts")
        hit = np.zeros(n, dtype=np.uint64)
        keep = np.zeros(n, dtype=np.uint64)
        for c, cut in enumerate(cuts):
            bit = np.uint64(1) << np.uint64(c)
            for j in cut.tasks:
                hit[j] |= bit
            for j in cut.memory:
                keep[j] |= bit
        return cls(hit, keep, np.ascontiguousarray(sigma, dtype=float))

    @classmethod
    def empty(cls, n: int) -> CutTables:
        return cls(np.zeros(n, dtype=np.uint64), np.zeros(n, dtype=np.uint64), np.zeros(0))


def penalty(bits: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Σ_c σ_c over the set bits of each entry, summed in cut order (as the compiled kernels do)."""
    out = np.zeros(bits.shape)
    for c in range(len(sigma)):
        out = out + ((bits >> np.uint64(c)) & np.uint64(1)).astype(float) * sigma[c]
    return out


def separate(
    routes: Sequence[Sequence[int]],
    x: np.ndarray,
    n: int,
    *,
    max_cuts: int = 20,
    per_task: int = 3,
    known: Sequence[SubsetRow] = (),
    eps: float = 1e-6,
    chunk: int = 20_000,
) -> list[SubsetRow]:
    """Violated 3-row subset-row cuts of the LP solution ``x`` over ``routes``: the most violated
    first (at most ``max_cuts``, each task in at most ``per_task`` of them, none of ``known``)."""
    support = [(r, float(v)) for r, v in zip(routes, x) if v > 1e-9 and len(r) >= 2]
    if not support:
        return []
    visits = np.zeros((len(support), n), dtype=np.int16)
    for q, (r, _) in enumerate(support):
        for j in r:
            visits[q, j] += 1
    xs = np.array([v for _, v in support])
    tasks = np.flatnonzero(visits.sum(0) > 0)
    if len(tasks) < 3:
        return []
    sub = visits[:, tasks]
    found: list[tuple[float, tuple[int, int, int]]] = []
    triples = itertools.combinations(range(len(tasks)), 3)
    while True:
        block = np.array(list(itertools.islice(triples, chunk)), dtype=np.int64).reshape(-1, 3)
        if len(block) == 0:
            break
        cnt = sub[:, block[:, 0]] + sub[:, block[:, 1]] + sub[:, block[:, 2]]
        lhs = xs @ (cnt // 2)
        for t in np.flatnonzero(lhs > 1.0 + eps):
            a, b, c = (int(tasks[i]) for i in block[t])
            found.append((float(lhs[t]), (a, b, c)))
    known_sets = {c.tasks for c in known}
    found.sort(key=lambda f: (-f[0], f[1]))
    used: dict[int, int] = {}
    out: list[SubsetRow] = []
    for _viol, s in found:
        if len(out) >= max_cuts:
            break
        if s in known_sets or any(used.get(j, 0) >= per_task for j in s):
            continue
        cut = SubsetRow(s, frozenset(_memory(s, [r for r, _ in support])))
        if sum(v * cut.coefficient(r) for r, v in support) <= 1.0 + eps:
            continue  # (cannot happen: the memory keeps every support route's coefficient)
        out.append(cut)
        for j in s:
            used[j] = used.get(j, 0) + 1
    return out


def _memory(s: tuple[int, int, int], routes: Sequence[Sequence[int]]) -> set[int]:
    """S plus, for every route visiting S at least twice, the tasks between its first and last
    visit of S."""
    mem = set(s)
    for r in routes:
        at = [q for q, j in enumerate(r) if j in s]
        if len(at) >= 2:
            mem.update(r[at[0] : at[-1] + 1])
    return mem
