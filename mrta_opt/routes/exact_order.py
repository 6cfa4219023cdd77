"""The shortest order of a short route, by trying every permutation."""

from __future__ import annotations

import itertools
from typing import Sequence

from mrta_opt.tolerances import EPS


def path_length(d: list[list[float]], start: int, end: int, route: Sequence[int]) -> float:
    """Length of the path ``start -> route -> end`` (0 for an empty route)."""
    if not route:
        return 0.0
    prev = start
    total = 0.0
    for j in route:
        total += d[prev][j]
        prev = j
    return total + d[prev][end]


def exact_order(d: list[list[float]], start: int, end: int, route: Sequence[int]) -> list[int]:
    """Shortest order of ``route`` (every permutation; ties keep the earlier one)."""
    best, best_len = list(route), path_length(d, start, end, route)
    for perm in itertools.permutations(route):
        total, prev = 0.0, start
        for j in perm:
            total += d[prev][j]
            prev = j
        total += d[prev][end]
        if total < best_len - EPS:
            best, best_len = list(perm), total
    return best
