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
so a node without a fractional quantity has an integral LP solution. Candidates are the most
fractional quantities (closest to 1/2) of the first two kinds that have any; the solver picks
one by strong branching on the restricted master (:func:`mrta_opt.solvers.colgen.bnp`).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field, replace
from typing import Any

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


def _fractional(values: dict, limit: int) -> list:
    """Keys of the ``limit`` most fractional values (closest to 1/2; ties: smallest key)."""
    keys = [k for k, v in values.items() if abs(v - np.round(v)) > FRAC_TOL]
    keys.sort(key=lambda k: (-abs(values[k] - np.round(values[k])), k))
    return keys[:limit]


def candidates(
    node: Node, routes: list[Route], x: np.ndarray, n: int, bound: float, per_kind: int = 1
) -> list[list[Node]]:
    """Pairs of children of ``node`` from LP values ``x`` of ``routes``: the ``per_kind`` most
    fractional quantities of the first kind (1, 2, 3 of the module docstring) that has one,
    and of the next; [] if nothing is fractional."""
    nc = len(node.class_hi)
    count: defaultdict[int, float] = defaultdict(float)
    assign: defaultdict[tuple[int, int], float] = defaultdict(float)
    flow: defaultdict[tuple[int, int, int], float] = defaultdict(float)
    for r, v in zip(routes, x):
        if v <= 1e-9:
            continue
        count[r.klass] += v
        for j in r.tasks:
            assign[r.klass, j] += v
        for a, b in r.arcs(n):
            flow[r.klass, a, b] += v

    def child(**changes: Any) -> Node:
        return replace(node, bound=bound, depth=node.depth + 1, **changes)

    out: list[list[Node]] = []
    kinds = 0
    for c in _fractional(count, per_kind):
        s = count[c]
        hi = list(node.class_hi)
        lo = list(node.class_lo)
        hi[c] = int(np.floor(s))
        lo[c] = int(np.ceil(s))
        out.append(
            [
                child(class_hi=tuple(hi), label=f"class {c} <= {hi[c]}"),
                child(class_lo=tuple(lo), label=f"class {c} >= {lo[c]}"),
            ]
        )
    kinds += bool(out)
    before = len(out)
    for c, j in _fractional(assign, per_kind if kinds < 2 else 0):
        others = {(cc, j) for cc in range(nc) if cc != c}
        out.append(
            [
                child(forbid_task=node.forbid_task | {(c, j)}, label=f"class {c} not task {j}"),
                child(
                    forbid_task=node.forbid_task | others,
                    rows=node.rows + (RowSpec("task", c, j),),
                    label=f"class {c} serves task {j}",
                ),
            ]
        )
    kinds += len(out) > before
    for c, a, b in _fractional(flow, per_kind if kinds < 2 else 0):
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
        out.append(
            [
                child(forbid_arc=node.forbid_arc | {(c, a, b)}, label=f"class {c} not arc {a}-{b}"),
                child(
                    forbid_arc=node.forbid_arc | forbid,
                    forbid_task=node.forbid_task | tasks,
                    rows=node.rows + (RowSpec("arc", c, a, b),),
                    label=f"class {c} uses arc {a}-{b}",
                ),
            ]
        )
    return out
