"""Polish one route's order: exact for short routes, else 2-opt and or-opt to a fixed point."""

from __future__ import annotations

from typing import Sequence

from mrta_opt.routes.exact_order import exact_order, path_length
from mrta_opt.routes.or_opt import or_opt
from mrta_opt.routes.two_opt import two_opt
from mrta_opt.tolerances import EPS

#: Routes up to this many tasks are ordered exactly, by trying every permutation.
EXACT_ORDER = 4


def polish(d: list[list[float]], start: int, end: int, route: Sequence[int]) -> list[int]:
    """Exact order for routes of up to ``EXACT_ORDER`` tasks, else 2-opt and or-opt
    alternately until neither shortens the path."""
    r = list(route)
    if len(r) <= EXACT_ORDER:
        return exact_order(d, start, end, r) if len(r) >= 2 else r
    while True:
        before = path_length(d, start, end, r)
        r = or_opt(d, start, end, two_opt(d, start, end, r))
        if path_length(d, start, end, r) > before - EPS:
            return r
