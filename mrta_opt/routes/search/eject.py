"""``eject``: relocate with ejection. Put task j into a full route b, drop from b what no
longer fits (worst value per unit of overloaded resource first, see
:meth:`RouteKit.drop_to_fit`), re-home the dropped tasks in other active routes where they
gain, leave the rest unserved. Escapes the capacity traps a greedy start leaves (a robot full
in one resource with the wrong tasks)."""

from __future__ import annotations

from mrta_opt.routes.search.state import SearchState
from mrta_opt.tolerances import EPS


def eject(s: SearchState) -> bool:
    kit = s.kit
    changed = False
    for j in range(kit.n):
        if s.late():
            break
        dj = kit.demand[j]
        a = s.owner[j]
        targets = []
        for b in range(kit.m):
            rb = s.routes[b]
            if b == a or not rb or kit.fits_with(b, s.loads[b], j):
                continue  # idle targets are `open`'s, roomy ones `relocate`'s and `add`'s
            if any(x > c for x, c in zip(dj, kit.cap[b])):
                continue  # j alone is too big for b
            targets.append((*kit.best_insertion(b, rb, j), b))
        # only the routes where j is cheapest to insert: the move's cost is in the re-homing
        for _, pos, b in sorted(targets)[: s.params.eject_targets]:
            if s.owner[j] != a:
                break  # j has moved
            rb = s.routes[b]
            new_b = kit.drop_to_fit(b, rb[:pos] + [j] + rb[pos:], keep=j)
            kept = set(new_b)
            changes = {b: new_b}
            if a >= 0:
                changes[a] = [x for x in s.routes[a] if x != j]
            loads: dict[int, list[float]] = {}
            for e in sorted((x for x in rb if x not in kept), key=lambda x: (-kit.reward[x], x)):
                _, pick = s.best_rehome(changes, loads, e, skip=b)
                if pick is not None:
                    c, p = pick
                    rc = changes.get(c, s.routes[c])
                    lc = loads.get(c) or (kit.load(rc) if c in changes else s.loads[c])
                    changes[c] = rc[:p] + [e] + rc[p:]
                    loads[c] = [x + y for x, y in zip(lc, kit.demand[e])]
            if s.gain(changes) > EPS:
                changed |= s.commit(changes, polish=False)
    return changed
