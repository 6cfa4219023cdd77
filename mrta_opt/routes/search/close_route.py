"""``close``: empty one route into the other active routes (tasks that fit nowhere profitably
become unserved) and save its activation cost: the reverse of ``open``'s trap."""

from __future__ import annotations

from mrta_opt.routes.search.state import SearchState
from mrta_opt.tolerances import EPS


def close_route(s: SearchState) -> bool:
    kit = s.kit
    changed = False
    for a in range(kit.m):
        if not s.routes[a] or s.late():
            continue
        others = {b: list(s.routes[b]) for b in range(kit.m) if b != a and s.routes[b]}
        if not others:
            continue
        loads = {b: list(s.loads[b]) for b in others}
        total = -s.vals[a]
        for j in s.routes[a]:
            best, pick = s.best_rehome(others, loads, j, skip=a)
            if pick is not None:
                b, pos = pick
                others[b].insert(pos, j)
                loads[b] = [x + y for x, y in zip(loads[b], kit.demand[j])]
                total += best
        if total > EPS:
            changes = {b: r for b, r in others.items() if r != s.routes[b]}
            changes[a] = []
            changed |= s.commit(changes)
    return changed
