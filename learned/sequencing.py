"""The Sequence layer's interface as the upper layers use it, and a classical fallback.

:class:`Sequencer` is what :class:`learned.policy.ThreeLayerPolicy` needs from the paper's
§4.3 layer: an order for a robot's selected tasks. The pointer network in
:mod:`learned.sequence` implements it; :class:`InsertionSequencer` (cheapest insertion
followed by 2-opt, open path from the start) stands in when that checkpoint is absent.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from mrta_opt.errors import InputError

#: Where the Sequence layer's trained checkpoint lives.
POINTER_CHECKPOINT = Path(__file__).resolve().parent / "checkpoints" / "sequence.pt"


@runtime_checkable
class Sequencer(Protocol):
    def order(self, start_xy: np.ndarray, task_xy: np.ndarray, mode: str = "greedy",
              n_samples: int = 16) -> list[int]:
        """``start_xy [2]``, ``task_xy [p, 2]`` -> a permutation of ``range(p)``.

        A sequencer may also offer ``order_many(starts [R, 2], task_xys: list of [p_r, 2])
        -> list of permutations`` (greedy, one batched call for all robots of a round);
        :class:`learned.policy.ThreeLayerPolicy` uses it when present."""


def _path_len(start: np.ndarray, pts: np.ndarray, order: list[int]) -> float:
    seq = np.vstack([start[None], pts[order]])
    return float(np.sqrt(((seq[1:] - seq[:-1]) ** 2).sum(-1)).sum())


class InsertionSequencer:
    """Cheapest insertion into an open path, then 2-opt until no improving move (deterministic;
    ``mode`` and ``n_samples`` are accepted for the protocol and ignored)."""

    name = "insertion"

    def order(self, start_xy: np.ndarray, task_xy: np.ndarray, mode: str = "greedy",
              n_samples: int = 16) -> list[int]:
        pts = np.asarray(task_xy, dtype=float).reshape(-1, 2)
        start = np.asarray(start_xy, dtype=float).reshape(2)
        p = len(pts)
        if p <= 1:
            return list(range(p))
        allp = np.vstack([start[None], pts])  # node 0 = start
        d = np.sqrt(((allp[:, None] - allp[None]) ** 2).sum(-1))
        route = [1 + int(np.argmin(d[0, 1:]))]
        left = [j for j in range(1, p + 1) if j != route[0]]
        while left:
            best = (np.inf, 0, 0)
            for j in left:
                prev = [0] + route
                # insert j after prev[pos]; at the end there is no successor (open path)
                for pos in range(len(route) + 1):
                    a = prev[pos]
                    delta = d[a, j] + (d[j, route[pos]] - d[a, route[pos]] if pos < len(route) else 0.0)
                    if delta < best[0]:
                        best = (delta, j, pos)
            _, j, pos = best
            route.insert(pos, j)
            left.remove(j)
        improved = True
        while improved:  # 2-opt on the open path (segment reversal, tail end free)
            improved = False
            path = [0] + route
            for i in range(len(path) - 1):
                for k in range(i + 2, len(path)):
                    a, b, c = path[i], path[i + 1], path[k]
                    after = d[c, path[k + 1]] if k + 1 < len(path) else 0.0
                    new = d[a, c] + (d[b, path[k + 1]] if k + 1 < len(path) else 0.0)
                    if new < d[a, b] + after - 1e-12:
                        path[i + 1:k + 1] = path[i + 1:k + 1][::-1]
                        improved = True
            route = path[1:]
        return [j - 1 for j in route]


def default_sequencer(kind: str = "auto") -> Sequencer:
    """``"insertion"``, ``"pointer"`` (the trained §4.3 layer; InputError if its checkpoint
    is missing) or ``"auto"`` (pointer when available, else insertion)."""
    if kind == "insertion":
        return InsertionSequencer()
    available = POINTER_CHECKPOINT.is_file() and (Path(__file__).parent / "sequence").is_dir()
    if kind == "auto" and not available:
        return InsertionSequencer()
    if not available:
        raise InputError("sequencer", f"pointer-network checkpoint {POINTER_CHECKPOINT} not found")
    from learned.sequence.pointer import SequencePolicy  # lazy: the other layers do not need it

    return SequencePolicy.load(POINTER_CHECKPOINT)
