"""Routes read off an exact model's per-robot arc solution (MILP arc model, CP-SAT circuits)."""

from __future__ import annotations

from typing import Any, Callable, Mapping


def follow_arcs(
    m: int, n: int, arcs: Mapping[tuple[int, int, int], Any], used: Callable[[Any], bool]
) -> list[list[int]]:
    """Robot i's route follows its used arcs ``arcs[i, a, b]`` (``a = -1``: its start) from the
    start until no used arc leads to a task not yet on the route."""
    routes = []
    for i in range(m):
        route: list[int] = []
        cur = -1
        while True:
            nxt = next((b for b in range(n) if (i, cur, b) in arcs and used(arcs[i, cur, b]) and b not in route), None)
            if nxt is None:
                break
            route.append(nxt)
            cur = nxt
        routes.append(route)
    return routes
