"""``relocate``: move one task to its best place in another route."""

from __future__ import annotations

from mrta_opt.routes.search.state import SearchState


def relocate(s: SearchState) -> bool:
    changed = False
    for j in range(s.kit.n):
        a = s.owner[j]
        if a < 0:
            continue
        if s.late():
            break
        ra = s.routes[a]
        pa = ra.index(j)
        choice = s.best_insertion(j, gain=s.removal_delta(a, ra, pa), skip=a)
        if choice is not None:
            b, pos = choice
            rb = s.routes[b]
            changed |= s.commit({a: ra[:pa] + ra[pa + 1 :], b: rb[:pos] + [j] + rb[pos:]}, polish=False)
    return changed
