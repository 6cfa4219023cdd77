"""The Sequence layer's interface as the upper layers use it, and a classical fallback.

:class:`Sequencer` is what :class:`learned.three_layer.policy.ThreeLayerPolicy` needs from the paper's
§4.3 layer: an order for a robot's selected tasks. The pointer network in
:mod:`learned.three_layer.sequence` implements it; :class:`InsertionSequencer` (cheapest insertion
followed by 2-opt, open path from the start) stands in when that checkpoint is absent.
:class:`PickOrderSequencer` (``sequencer = "none"``) is no Sequence layer at all: tasks run
in the order the upper layers picked them (paper Fig. 9 "directly executing the tasks
assigned by the upper layer", and the two-stage baseline of §5.3 (5)).
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from mrta_opt.errors import InputError
from mrta_opt.routes.distance import point_path
from mrta_opt.routes.insertion import cheapest_order
from mrta_opt.routes.two_opt import two_opt

#: Where the Sequence layer's trained checkpoint lives.
POINTER_CHECKPOINT = Path(__file__).resolve().parents[1] / "checkpoints" / "sequence.pt"


@runtime_checkable
class Sequencer(Protocol):
    def order(self, start_xy: np.ndarray, task_xy: np.ndarray, mode: str = "greedy", n_samples: int = 16) -> list[int]:
        """``start_xy [2]``, ``task_xy [p, 2]`` -> a permutation of ``range(p)``.

        A sequencer that measures legs may take ``rounding=`` (the instance's
        ``distance_rounding``); the policy passes it to those that do (``uses_rounding``).

        A sequencer may also offer ``order_many(starts [R, 2], task_xys: list of [p_r, 2])
        -> list of permutations`` (greedy, one batched call for all robots of a round);
        :class:`learned.three_layer.policy.ThreeLayerPolicy` uses it when present."""


class InsertionSequencer:
    """Cheapest insertion into an open path, then 2-opt until no improving move
    (:mod:`mrta_opt.routes`; deterministic; ``mode`` and ``n_samples`` are accepted for the
    protocol and ignored). Legs follow ``rounding``, the instance's ``distance_rounding``."""

    name = "insertion"
    uses_rounding = True

    def order(
        self,
        start_xy: np.ndarray,
        task_xy: np.ndarray,
        mode: str = "greedy",
        n_samples: int = 16,
        rounding: str = "none",
    ) -> list[int]:
        d, start, end = point_path(task_xy, start_xy, None, rounding)
        return two_opt(d, start, end, cheapest_order(d, start, end, range(start)))  # tasks: 0..start-1


class PickOrderSequencer:
    """No Sequence layer: the identity order, i.e. the tasks in the order they were given
    (the Individual Selection's pick order). Deterministic; ``mode``/``n_samples`` ignored."""

    name = "none"
    uses_rounding = False

    def order(self, start_xy: np.ndarray, task_xy: np.ndarray, mode: str = "greedy", n_samples: int = 16) -> list[int]:
        return list(range(len(task_xy)))


def training_sequencer(kind: str) -> Sequencer:
    """The Sequence layer a training run scores its plans with (eq. 4 logging and the eq.-4
    reward): pick order for ``"none"``, otherwise cheapest insertion (the pointer network
    is an evaluation-time layer, too slow to run on every training episode)."""
    return PickOrderSequencer() if kind == "none" else InsertionSequencer()


def default_sequencer(kind: str = "auto") -> Sequencer:
    """``"insertion"``, ``"none"`` (pick order), ``"pointer"`` (the trained §4.3 layer;
    InputError if its checkpoint is missing) or ``"auto"`` (pointer when available, else
    insertion)."""
    if kind == "insertion":
        return InsertionSequencer()
    if kind == "none":
        return PickOrderSequencer()
    available = POINTER_CHECKPOINT.is_file() and (Path(__file__).parent / "sequence").is_dir()
    if kind == "auto" and not available:
        return InsertionSequencer()
    if not available:
        raise InputError("sequencer", f"pointer-network checkpoint {POINTER_CHECKPOINT} not found")
    from learned.three_layer.sequence.pointer import SequencePolicy  # lazy: the other layers do not need it

    return SequencePolicy.load(POINTER_CHECKPOINT)
