"""Branch-and-price nodes and branching decisions.

All decisions are *robust*: they add rows to the master or forbid tasks / arcs in pricing,
so the pricing problem keeps its structure. In order of preference, on the LP solution:

1. the number of routes of a class (Σ λ over the class) is fractional → ``≤ ⌊s⌋`` / ``≥ ⌈s⌉``;
2. the share of task j served by class c is fractional → "c never visits j" / "c visits j"
   (a row Σ ≥ 1 and j forbidden to the other classes);
3. the flow of class c on an arc a → b (source and sink arcs included) is fractional →
   "c never uses a → b" / "c uses a → b" (a row Σ ≥ 1; the other arcs out of a task a and
   into a task b forbidden to c, a and b forbidden to the other classes).

Integral class counts, assignments and arc flows over elementary routes determine the routes,
so a node without a fractional quantity has an integral LP solution. The most fractional
candidate (closest to 1/2) of the first non-empty kind is taken.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field, replace

import numpy as np

from mrta_opt.solvers.colgen.master import RowSpec
from mrta_opt.solvers.colgen.problem import Route

FRAC_TOL = 1e-6


@dataclass(frozen=True)
class Node:
    class_lo: tuple[int, ...]
    class_hi: tuple[int, ...]
    forbid_task: frozenset = field(default_factory=frozenset)  # (class, task)
    forbid_arc: frozenset = field(default_factory=frozenset)  # (class, a, b)
    rows: tuple[RowSpec, ...] = ()
    bound: float = float("inf")
    depth: int = 0
    label: str = "root"

    def allows(self, route: Route, n: int) -> bool:
        c = route.klass
        if self.forbid_task and any((c, j) in self.forbid_task for j in route.tasks):
            return False
        if self.forbid_arc and any((c, a, b) in self.forbid_arc for a, b in route.arcs(n)):
            return False
        return True


def root(counts: list[int]) -> Node:
    return Node(tuple(0 for _ in counts), tuple(int(c) for c in counts))


def _most_fractional(values: dict) -> tuple | None:
    best, key = FRAC_TOL, None
    for k, v in values.items():
        f = abs(v - np.round(v))
        if f > best + 1e-12 or (key is not None and abs(f - best) <= 1e-12 and k < key):
            best, key = f, k
    return key


def children(node: Node, routes: list[Route], x: np.ndarray, n: int, bound: float) -> list[Node] | None:
    """The two children of ``node`` from LP values ``x`` of ``routes``; None if nothing is fractional."""
    nc = len(node.class_hi)
    count = defaultdict(float)
    assign = defaultdict(float)
    flow = defaultdict(float)
    for r, v in zip(routes, x):
        if v <= 1e-9:
            continue
        count[r.klass] += v
        for j in r.tasks:
            assign[r.klass, j] += v
        for a, b in r.arcs(n):
            flow[r.klass, a, b] += v
    kw = dict(bound=bound, depth=node.depth + 1)
    c = _most_fractional(count)
    if c is not None:
        s = count[c]
        hi = list(node.class_hi)
        lo = list(node.class_lo)
        hi[c] = int(np.floor(s))
        lo[c] = int(np.ceil(s))
        return [replace(node, class_hi=tuple(hi), label=f"class {c} <= {hi[c]}", **kw),
                replace(node, class_lo=tuple(lo), label=f"class {c} >= {lo[c]}", **kw)]
    key = _most_fractional(assign)
    if key is not None:
        c, j = key
        others = {(cc, j) for cc in range(nc) if cc != c}
        return [replace(node, forbid_task=node.forbid_task | {(c, j)}, label=f"class {c} not task {j}", **kw),
                replace(node, forbid_task=node.forbid_task | others,
                        rows=node.rows + (RowSpec("task", c, j),), label=f"class {c} serves task {j}", **kw)]
    key = _most_fractional(flow)
    if key is not None:
        c, a, b = key
        src, snk = n, n + 1
        forbid = set()
        if a < n:
            forbid |= {(c, a, z) for z in [*range(n), snk] if z != b and z != a}
        elif node.class_hi[c] == 1:
            forbid |= {(c, src, z) for z in range(n) if z != b}
        if b < n:
            forbid |= {(c, z, b) for z in [*range(n), src] if z != a and z != b}
        elif node.class_hi[c] == 1:
            forbid |= {(c, z, snk) for z in range(n) if z != a}
        tasks = {(cc, t) for t in (a, b) if t < n for cc in range(nc) if cc != c}
        return [replace(node, forbid_arc=node.forbid_arc | {(c, a, b)}, label=f"class {c} not arc {a}-{b}", **kw),
                replace(node, forbid_arc=node.forbid_arc | forbid, forbid_task=node.forbid_task | tasks,
                        rows=node.rows + (RowSpec("arc", c, a, b),), label=f"class {c} uses arc {a}-{b}", **kw)]
    return None
