"""Or-opt on a fixed-endpoint path: move a short segment elsewhere, forwards or reversed."""

from __future__ import annotations

import math
import time
from typing import Sequence

from mrta_opt.routes.insertion import DeadlineReached
from mrta_opt.tolerances import EPS


def or_opt(
    d: list[list[float]], start: int, end: int, route: Sequence[int], max_segment: int = 3, deadline: float = math.inf
) -> list[int]:
    """First-improvement or-opt: move a segment of 1..max_segment tasks elsewhere in the
    route, forwards or reversed; :class:`~mrta_opt.routes.insertion.DeadlineReached` when
    ``deadline`` (a ``time.perf_counter()`` value, checked once per segment start) passes first."""
    path = [start, *route, end]
    timed = deadline < math.inf
    improved = True
    while improved:
        improved = False
        ntask = len(path) - 2
        for s in range(1, min(max_segment, ntask - 1) + 1):
            for i in range(1, ntask - s + 2):
                if timed and time.perf_counter() >= deadline:
                    raise DeadlineReached
                p, q = path[i - 1], path[i + s]
                f, last = path[i], path[i + s - 1]
                gain = d[p][f] + d[last][q] - d[p][q]
                if gain <= EPS:
                    continue
                rest = path[:i] + path[i + s :]
                seg = path[i : i + s]
                for k in range(len(rest) - 1):
                    if k == i - 1:
                        continue  # its old place
                    x, y = rest[k], rest[k + 1]
                    dxy = d[x][y]
                    fwd = d[x][f] + d[last][y] - dxy
                    rev = d[x][last] + d[f][y] - dxy
                    if fwd - gain < -EPS and fwd <= rev:
                        path = rest[: k + 1] + seg + rest[k + 1 :]
                        improved = True
                        break
                    if rev - gain < -EPS:
                        path = rest[: k + 1] + seg[::-1] + rest[k + 1 :]
                        improved = True
                        break
                if improved:
                    break
            if improved:
                break
    return path[1:-1]
