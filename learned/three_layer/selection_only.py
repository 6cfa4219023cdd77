"""Individual Selection alone (ablation ``global_layer = false``; paper §5.1, Fig. 6–8: "a
sequential selection strategy without prior global allocation").

No Global layer and no candidate pools: the robots take turns, one after another in the
order they are given (instance order for a static instance, the snapshot's order in a
dynamic round), and each runs the Individual Selection
(:func:`learned.three_layer.individual_selection.run_selection`) over the shared pool of every task no
earlier robot took, picking until nothing fits (or, with ``allow_stop``, until it chooses
"stop"). The picked tasks leave the shared pool, so no task reaches two robots. Each robot's
list is in pick order, as with the three layers.

Batched over ``E`` decisions (training's stacked episodes, or best-of-N copies of one
decision, both through :func:`learned.three_layer.acting.forward`): at turn ``i`` the ``i``-th
robot of every decision that has one selects, all in one batch, each from its own decision's
shared pool.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from learned.three_layer.individual_selection import SelectionActor, SelectionState, picks_of, run_selection


@dataclass(frozen=True)
class Turns:
    """What :func:`select_sequentially` produced for ``E`` decisions of at most ``M`` robots:
    ``selected`` (per decision, per robot, task indices in pick order), ``reward [E]`` (eq. 13
    in the features' units: Σ over robots that picked of (Σ r_j − c_i)), and, when recorded,
    the selection ``transitions`` as tensors (``row`` = robot slot ``e·M + i``, as
    :func:`learned.three_layer.individual_selection.run_selection` rows; the pool is ``pool[row]``),
    ``pool [E·M, P, W]`` (each robot's shared pool at its turn) and ``pool_size [E·M]``."""

    selected: list[list[list[int]]]
    reward: torch.Tensor
    transitions: dict[str, torch.Tensor]
    pool: torch.Tensor
    pool_size: torch.Tensor


def select_sequentially(
    selector: SelectionActor,
    st,
    k: int,
    *,
    greedy: bool,
    allow_stop: bool,
    generator: torch.Generator | None = None,
    record: bool = False,
) -> Turns:
    """Turns of every robot over its decision's shared pool. ``st`` holds ``robots [E, M, Fr]``,
    ``tasks [E, N, Ft]``, ``task_mask [E, N]``, ``m [E]`` and, for a distance-aware selection
    layer, ``robot_xy [E, M, 2]``, ``task_xy [E, N, 2]``, ``dist_weight [E]`` (else None)
    — a :class:`learned.three_layer.acting.Stacked`."""
    e, m_max = st.robots.shape[:2]
    spatial = st.robot_xy is not None
    width = k + 1 + (2 if spatial else 0)
    free = st.task_mask.clone()  # [E, N]: still in the shared pool
    n_max = max(1, free.shape[1])
    selected: list[list[list[int]]] = [[[] for _ in range(int(st.m[b]))] for b in range(e)]
    reward = torch.zeros(e)
    pool_all = torch.zeros(e * m_max, n_max, width)
    size_all = torch.zeros(e * m_max, dtype=torch.long)
    parts: list[dict[str, torch.Tensor]] = []
    for i in range(m_max):
        rows = torch.nonzero(st.m > i).flatten()
        size = free[rows].sum(-1)
        if not len(rows) or not bool((size > 0).any()):
            break
        p = max(1, int(size.max()))
        # pool slots: the free tasks in task order, then padding
        order = torch.argsort((~free[rows]).to(torch.int8), dim=1, stable=True)[:, :p]
        real = torch.arange(p)[None] < size[:, None]
        pool = st.tasks[rows[:, None], order, : k + 1]
        if spatial:
            pool = torch.cat([pool, st.task_xy[rows[:, None], order]], -1)
        pool = pool * real.unsqueeze(-1)
        robot = st.robots[rows, i]
        state = SelectionState(
            remaining=robot[:, :k].clone(),
            cost=robot[:, k].clone(),
            active=robot[:, k + 1] > 0.5,
            pool=pool,
            available=real,
            position=st.robot_xy[rows, i].clone() if spatial else None,
            dist_weight=st.dist_weight[rows] if spatial else None,
        )
        actions, running, trans = run_selection(
            selector, state, greedy=greedy, allow_stop=allow_stop, generator=generator, record=record
        )
        slot = rows * m_max + i
        pool_all[slot, :p] = pool
        size_all[slot] = size
        for x, slots in enumerate(picks_of(actions, running, p)):
            if slots:
                b = int(rows[x])
                tasks = order[x, slots]
                selected[b][i] = tasks.tolist()
                free[b, tasks] = False
                reward[b] += float(st.tasks[b, tasks, k].sum() - robot[x, k])
        if trans:
            trans["row"] = slot[trans["row"]]
            for key in ("available", "next_available"):  # pool axis: pad every turn to N
                trans[key] = torch.nn.functional.pad(trans[key], (0, n_max - p))
            parts.append(trans)
    transitions = {key: torch.cat([q[key] for q in parts]) for key in parts[0]} if parts else {}
    return Turns(selected, reward, transitions, pool_all, size_all)
