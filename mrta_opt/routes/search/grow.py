"""``grow``: extend active routes by chains of unserved tasks (each may lose alone, the chain
must win)."""

from __future__ import annotations

from mrta_opt.routes.grow import grow_route
from mrta_opt.routes.search.state import SearchState
from mrta_opt.tolerances import EPS


def grow(s: SearchState) -> bool:
    kit = s.kit
    changed = False
    for i in range(kit.m):
        if not s.routes[i] or s.late():
            continue
        free = [j for j in range(kit.n) if s.owner[j] < 0]
        if not free:
            break
        new, gain, _ = grow_route(
            kit, i, s.routes[i], free, load=s.loads[i], lookahead=s.params.lookahead, deadline=s.deadline
        )
        if gain > EPS:
            changed |= s.commit({i: new})
    return changed
