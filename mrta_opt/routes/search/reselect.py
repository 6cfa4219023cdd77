"""``reselect``: re-choose an active route's tasks from its own and the unserved ones, the way
the decoder repairs capacity: insert every unserved task that would gain on its own, then drop
what breaks capacity (worst value per overloaded resource first) and what loses money; keep the
result if the route is worth more. Dropped tasks become unserved (others may pick them up)."""

from __future__ import annotations

from mrta_opt.routes.insertion import DeadlineReached
from mrta_opt.routes.search.state import SearchState
from mrta_opt.tolerances import EPS


def reselect(s: SearchState) -> bool:
    kit = s.kit
    changed = False
    for b in range(kit.m):
        rb = s.routes[b]
        if not rb or s.late():
            continue
        extra, empty = [], [0.0] * kit.k
        for u in range(kit.n):
            if not u % 256 and s.late():
                return changed
            if (
                s.owner[u] < 0
                and kit.fits_with(b, empty, u)
                and kit.reward[u] - kit.dc * kit.best_insertion(b, rb, u)[0] > 0.0
            ):
                extra.append(u)
        if not extra:
            continue
        try:
            ordered = kit.cheapest_insertion(b, rb + extra, deadline=s.deadline)
        except DeadlineReached:
            return changed
        new = kit.drop_to_fit(b, ordered)
        new = kit.prune(b, kit.polish(b, new, s.deadline))
        if kit.value(b, new) > s.vals[b] + EPS:
            changed |= s.commit({b: new})
    return changed
