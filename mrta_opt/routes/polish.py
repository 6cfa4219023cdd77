"""Polish one route's order: exact for short routes, else 2-opt and or-opt to a fixed point."""

from __future__ import annotations

import math
from typing import Sequence

from mrta_opt.routes.exact_order import exact_order, path_length
from mrta_opt.routes.or_opt import or_opt
from mrta_opt.routes.two_opt import two_opt
from mrta_opt.tolerances import EPS

#: Routes up to this many tasks are ordered exactly, by trying every permutation.
EXACT_ORDER = 4


def polish(d: list[list[float]], start: int, end: int, route: Sequence[int], deadline: float = math.inf) -> list[int]:
    """Exact order for routes of up to ``EXACT_ORDER`` tasks, else 2-opt and or-opt
    alternately until neither shortens the path; past ``deadline`` (a ``time.perf_counter()``
    value) :class:`~mrta_opt.routes.insertion.DeadlineReached` (one or-opt pass of a 100-task
    route took a second)."""
    r = list(route)
    if len(r) <= EXACT_ORDER:
        return exact_order(d, start, end, r) if len(r) >= 2 else r
    while True:
        before = path_length(d, start, end, r)
        r = or_opt(d, start, end, two_opt(d, start, end, r, deadline), deadline=deadline)
        if path_length(d, start, end, r) > before - EPS:
            return r
