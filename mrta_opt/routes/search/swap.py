"""``swap``: exchange two tasks of different routes, or a served task with an unserved one,
each re-inserted at its best place."""

from __future__ import annotations

from mrta_opt.routes.search.state import SearchState
from mrta_opt.tolerances import EPS


def _fits_swap(s: SearchState, robot: int, out: int, into: int) -> bool:
    kit = s.kit
    load, cap, dout, din = s.loads[robot], kit.cap[robot], kit.demand[out], kit.demand[into]
    return all(load[k] - dout[k] + din[k] <= cap[k] for k in range(kit.k))


def _exchanged(s: SearchState, robot: int, out: int, into: int) -> list[int]:
    """``robot``'s route without ``out``, with ``into`` at its cheapest place."""
    rest = [x for x in s.routes[robot] if x != out]
    _, pos = s.kit.best_insertion(robot, rest, into)
    return rest[:pos] + [into] + rest[pos:]


def swap(s: SearchState) -> bool:
    kit = s.kit
    changed = False
    for j in range(kit.n):
        a = s.owner[j]
        if a < 0:
            continue
        if s.late():
            break
        for u in range(kit.n):
            if s.owner[j] != a:
                break  # j has moved by an earlier swap
            if not u % 256 and s.late():
                return changed
            if u == j:
                continue
            b = s.owner[u]
            if b == a or (b >= 0 and u < j):
                continue  # same route, or a served pair already tried as (u, j)
            if not _fits_swap(s, a, j, u):
                continue
            changes = {a: _exchanged(s, a, j, u)}
            if b >= 0:
                if not _fits_swap(s, b, u, j):
                    continue
                changes[b] = _exchanged(s, b, u, j)
            if s.gain(changes) > EPS:
                changed |= s.commit(changes, polish=False)
    return changed
