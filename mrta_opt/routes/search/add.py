"""``add``: insert an unserved task at its most valuable place (an idle robot pays activation)."""

from __future__ import annotations

from mrta_opt.routes.search.state import SearchState


def add(s: SearchState) -> bool:
    changed = False
    for j in range(s.kit.n):
        if s.owner[j] >= 0:
            continue
        if s.late():
            break
        choice = s.best_insertion(j)
        if choice is not None:
            i, pos = choice
            r = s.routes[i]
            changed |= s.commit({i: r[:pos] + [j] + r[pos:]}, polish=False)
    return changed
