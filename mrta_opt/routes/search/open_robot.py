"""``open``: give an idle robot several tasks at once. Its route is grown by greedy insertion of
unserved tasks and tasks taken from other routes (best prefix of the growth, see
:func:`~mrta_opt.routes.grow.grow_route`) and kept if the total improves. Activation costs
trap one-task-at-a-time search (opening a robot for one task rarely pays, for several it may),
which is why this move exists."""

from __future__ import annotations

from functools import partial

from mrta_opt.routes.grow import grow_route
from mrta_opt.routes.search.state import SearchState
from mrta_opt.tolerances import EPS


def _steal_gain(s: SearchState, touched: dict[int, list[int]], c: int) -> float | None:
    """What taking task ``c`` from its route (as ``touched`` has left it) adds; 0 if unserved."""
    src = s.owner[c]
    if src < 0:
        return 0.0
    rs = touched.get(src, s.routes[src])
    return s.removal_delta(src, rs, rs.index(c))


def _steal(s: SearchState, touched: dict[int, list[int]], c: int) -> None:
    src = s.owner[c]
    if src >= 0:
        touched[src] = [x for x in touched.get(src, s.routes[src]) if x != c]


def open_robot(s: SearchState) -> bool:
    kit = s.kit
    changed = False
    for i in range(kit.m):
        if s.routes[i] or s.late():
            continue
        touched: dict[int, list[int]] = {}
        new, gain, picked = grow_route(
            kit,
            i,
            [],
            range(kit.n),
            extra_gain=partial(_steal_gain, s, touched),
            on_pick=partial(_steal, s, touched),
            lookahead=s.params.lookahead,
            deadline=s.deadline,
        )
        if new and gain - kit.act[i] > EPS:
            taken = set(picked)
            changes = {
                src: [x for x in s.routes[src] if x not in taken] for src in {s.owner[c] for c in picked} if src >= 0
            }
            changes[i] = new
            changed |= s.commit(changes)
    return changed
