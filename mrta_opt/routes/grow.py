"""Grow a route by repeated cheapest insertion, keeping the best prefix of the growth."""

from __future__ import annotations

import math
import time
from typing import Callable, Iterable, Sequence

from mrta_opt.routes.kit import RouteKit
from mrta_opt.tolerances import EPS

#: Candidates scanned between two deadline checks.
CHECK_EVERY = 256


def grow_route(
    kit: RouteKit,
    robot: int,
    route: Sequence[int],
    candidates: Iterable[int],
    *,
    load: Sequence[float] | None = None,
    extra_gain: Callable[[int], float | None] | None = None,
    on_pick: Callable[[int], None] | None = None,
    lookahead: int = 3,
    deadline: float = math.inf,
) -> tuple[list[int], float, list[int]]:
    """Grow ``route`` by repeatedly inserting the candidate of best marginal value
    (``reward - distance_cost * added length`` plus ``extra_gain(c)``; None rules c out),
    negative values included, so that chains of tasks that only pay together are found; it
    stops at capacity or ``lookahead`` insertions past the best prefix so far.

    Returns (route at the best prefix, its summed gain, tasks picked in that prefix, in
    order); the empty prefix (gain 0) when nothing helps. ``on_pick(c)`` is told each pick.
    Past ``deadline`` (a ``time.perf_counter()`` value) it stops growing and returns the best
    prefix so far (checked every :data:`CHECK_EVERY` candidates).
    """
    route = list(route)
    load = list(load) if load is not None else kit.load(route)
    pool = sorted(set(candidates) - set(route))
    picked: list[int] = []
    total, best_total = 0.0, 0.0
    best: tuple[list[int], list[int]] = (list(route), [])
    since = 0
    while pool:
        bg, pick = -math.inf, None
        for x, c in enumerate(pool):
            if not x % CHECK_EVERY and time.perf_counter() >= deadline:
                return best[0], best_total, best[1]
            if not kit.fits_with(robot, load, c):
                continue
            extra = 0.0
            if extra_gain is not None:
                e = extra_gain(c)
                if e is None:
                    continue
                extra = e
            ins, pos = kit.best_insertion(robot, route, c)
            g = kit.reward[c] - kit.dc * ins + extra
            if g > bg:
                bg, pick = g, (c, pos)
        if pick is None:
            break
        c, pos = pick
        route.insert(pos, c)
        pool.remove(c)
        picked.append(c)
        load = [x + y for x, y in zip(load, kit.demand[c])]
        if on_pick is not None:
            on_pick(c)
        total += bg
        if total > best_total + EPS:
            best_total, best, since = total, (list(route), list(picked)), 0
        else:
            since += 1
            if since > lookahead:
                break
    return best[0], best_total, best[1]
