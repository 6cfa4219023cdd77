"""Individual Selection alone (ablation ``global_layer = false``; paper §5.1, Fig. 6–8: "a
sequential selection strategy without prior global allocation").

No Global layer and no candidate pools: the robots take turns, one after another in the
order they are given (instance order for a static instance, the snapshot's order in a
dynamic round), and each runs the Individual Selection (:func:`learned.individual_selection.rollout`)
over the shared pool of every task no earlier robot took, picking until nothing fits (or,
with ``allow_stop``, until it chooses "stop"). The picked tasks leave the shared pool, so no
task reaches two robots. Each robot's list is in pick order, as with the three layers.

Several independent copies of the same decision (best-of-N sampling) run side by side: the
copies' robot ``i`` select in one batched rollout, each copy from its own shared pool.
"""

from __future__ import annotations

from typing import Sequence

import torch

from learned.individual_selection import SelectionActor, rollout


def sequential_selection(selector: SelectionActor, robots: torch.Tensor, tasks: torch.Tensor, k: int, *,
                         copies: int = 1, greedy: bool = True, allow_stop: bool = False,
                         generator: torch.Generator | None = None, space=None, record: bool = False,
                         order: Sequence[int] | None = None
                         ) -> tuple[list[list[list[int]]], list[dict[str, torch.Tensor]]]:
    """``robots [m, Fr]``, ``tasks [n, Ft]`` -> (per copy, per robot, the task indices it
    selected in pick order; the selection transitions if ``record``).

    ``order`` is the turn order (default ``range(m)``: instance order); ``space`` is the
    :class:`learned.policy.Space` of a distance-aware selection layer (None otherwise)."""
    from learned.policy import selection_state  # lazy: learned.policy imports this module

    m, n = len(robots), len(tasks)
    turns = list(range(m)) if order is None else [int(i) for i in order]
    selected: list[list[list[int]]] = [[[] for _ in range(m)] for _ in range(copies)]
    taken = [set() for _ in range(copies)]
    transitions: list[dict[str, torch.Tensor]] = []
    if n == 0:
        return selected, transitions
    for i in turns:
        pools = [[j for j in range(n) if j not in taken[c]] for c in range(copies)]
        if not any(pools):
            break
        state = selection_state(robots[[i] * copies], tasks, pools, k, space, [i] * copies)
        picks, trans = rollout(selector, state, greedy=greedy, allow_stop=allow_stop, generator=generator,
                               record=record)
        transitions.extend(trans)
        for c in range(copies):
            chosen = [pools[c][s] for s in picks[c]]
            selected[c][i] = chosen
            taken[c].update(chosen)
    return selected, transitions
