"""``drop``: unserve a task whose reward is below the distance it costs, or a whole route whose
value is negative."""

from __future__ import annotations

from mrta_opt.routes.search.state import SearchState
from mrta_opt.tolerances import EPS


def drop(s: SearchState) -> bool:
    changed = False
    for i in range(s.kit.m):
        r = s.routes[i]
        if r and s.vals[i] < -EPS:
            changed |= s.commit({i: []}, polish=False)
            continue
        pos = 0
        while pos < len(s.routes[i]):
            r = s.routes[i]
            if s.removal_delta(i, r, pos) > EPS:
                if s.commit({i: r[:pos] + r[pos + 1 :]}, polish=False):
                    changed = True
                    continue
            pos += 1
    return changed
