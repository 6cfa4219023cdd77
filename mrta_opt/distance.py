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


#: Rows of a :func:`legs` table computed per block, so the temporaries stay ``block × len(b)``.
LEG_BLOCK = 512


def legs(a: ArrayLike, b: ArrayLike, rounding: str = "none", out: np.ndarray | None = None) -> np.ndarray:
    """``[len(a), len(b)]`` leg lengths between the points ``a [p, 2]`` and ``b [q, 2]``
    (written into ``out``, a float64 ``[p, q]`` array or view, when given).

    Each entry is ``sqrt(dx * dx + dy * dy)``, the same floating-point operations as
    :func:`leg`; rows are filled in blocks of :data:`LEG_BLOCK` with in-place operations, so
    a 10 000 × 10 000 table needs its 800 MB and a few MB beside it (a broadcast
    ``[p, q, 2]`` temporary took 1.6 GB more)."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    if out is None:
        out = np.empty((len(a), len(b)))
    elif out.shape != (len(a), len(b)):
        raise ValueError(f"out must have shape {(len(a), len(b))}, got {out.shape}")
    bx, by = b[:, 0], b[:, 1]
    tmp = np.empty((min(LEG_BLOCK, len(a)), len(b)))
    for lo in range(0, len(a), LEG_BLOCK):
        blk = a[lo : lo + LEG_BLOCK]
        d, t = out[lo : lo + len(blk)], tmp[: len(blk)]
        np.subtract(blk[:, 0:1], bx[None, :], out=d)
        np.multiply(d, d, out=d)
        np.subtract(blk[:, 1:2], by[None, :], out=t)
        np.multiply(t, t, out=t)
        np.add(d, t, out=d)
        np.sqrt(d, out=d)
        if rounding == "nint":
            np.add(d, 0.5, out=d)
            np.floor(d, out=d)
    return out


def paired_legs(a: ArrayLike, b: ArrayLike, rounding: str = "none") -> np.ndarray:
    """``[p]`` leg lengths from each point of ``a [p, 2]`` to the point of ``b [p, 2]`` in the
    same row: entry ``i`` equals ``legs(a, b, rounding)[i, i]`` bit for bit (the same
    operations), without the ``[p, p]`` table."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    d = a[:, 0] - b[:, 0]
    d *= d
    t = a[:, 1] - b[:, 1]
    t *= t
    d += t
    np.sqrt(d, out=d)
    if rounding == "nint":
        d += 0.5
        np.floor(d, out=d)
    return d


def point_path(
    points: ArrayLike, start: ArrayLike, end: ArrayLike | None = None, rounding: str = "none"
) -> tuple[list[list[float]], int, int]:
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
