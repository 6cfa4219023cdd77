"""The one distance rule: Euclidean legs, rounded to the nearest integer under ``"nint"``
(TSPLIB). The instance's distance tables, the dynamic snapshot's legs, the learned sequencer
and Held–Karp all measure with these functions, so every distance agrees with the evaluator's.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

ROUNDINGS = ("none", "nint")


def leg(a: Sequence[float], b: Sequence[float], rounding: str = "none") -> float:
    """Length of the leg from point ``a`` to point ``b``."""
    d = math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2)
    return math.floor(d + 0.5) if rounding == "nint" else d


def legs(a: ArrayLike, b: ArrayLike, rounding: str = "none") -> np.ndarray:
    """``[len(a), len(b)]`` leg lengths between the points ``a [p, 2]`` and ``b [q, 2]``."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    d = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))
    return np.floor(d + 0.5) if rounding == "nint" else d


def point_path(points: ArrayLike, start: ArrayLike, end: ArrayLike | None = None,
               rounding: str = "none") -> tuple[list[list[float]], int, int]:
    """Node distances for a path over ``points`` without an instance: nodes ``0..p-1`` are the
    points, ``p`` the start and ``p + 1`` the end (``end=None``: an open path, whose end is a
    sink at distance 0 from every node). Returns (distances, start node, end node)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    p = len(pts)
    nodes = np.vstack([pts, np.reshape(start, (1, 2)), np.reshape(start if end is None else end, (1, 2))])
    d = legs(nodes, nodes, rounding)
    if end is None:
        d[:, p + 1] = 0.0
        d[p + 1, :] = 0.0
    return d.tolist(), p, p + 1
