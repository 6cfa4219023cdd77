"""2-opt on a fixed-endpoint path: reverse a segment when that shortens the path."""

from __future__ import annotations

import math
import time
from typing import Sequence

from mrta_opt.routes.insertion import DeadlineReached
from mrta_opt.tolerances import EPS


def two_opt(d: list[list[float]], start: int, end: int, route: Sequence[int], deadline: float = math.inf) -> list[int]:
    """First-improvement 2-opt of ``route`` between the ``start`` and ``end`` nodes;
    :class:`~mrta_opt.routes.insertion.DeadlineReached` when ``deadline`` (a
    ``time.perf_counter()`` value, checked once per first position) passes first."""
    path = [start, *route, end]
    last = len(path) - 2  # index of the last task
    timed = deadline < math.inf
    improved = True
    while improved:
        improved = False
        for i in range(1, last):
            if timed and time.perf_counter() >= deadline:
                raise DeadlineReached
            a, b = path[i - 1], path[i]
            dab = d[a][b]
            for j in range(i + 1, last + 1):
                c, e = path[j], path[j + 1]
                if d[a][c] + d[b][e] - dab - d[c][e] < -EPS:
                    path[i : j + 1] = path[i : j + 1][::-1]
                    improved = True
                    b = path[i]
                    dab = d[a][b]
    return path[1:-1]
