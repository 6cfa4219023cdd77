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
decision): at turn ``i`` the ``i``-th robot of every decision that has one selects, all in
one batch, each from its own decision's shared pool.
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


def select_sequentially(selector: SelectionActor, st, k: int, *, greedy: bool, allow_stop: bool,
                        generator: torch.Generator | None = None, record: bool = False) -> Turns:
    """Turns of every robot over its decision's shared pool. ``st`` holds ``robots [E, M, Fr]``,
    ``tasks [E, N, Ft]``, ``task_mask [E, N]``, ``m [E]`` and, for a distance-aware selection
    layer, ``robot_xy [E, M, 2]``, ``task_xy [E, N, 2]``, ``dist_weight [E]`` (else None)
    — a :class:`learned.three_layer.episodes.Stacked`."""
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
        pool = st.tasks[rows[:, None], order, :k + 1]
        if spatial:
            pool = torch.cat([pool, st.task_xy[rows[:, None], order]], -1)
        pool = pool * real.unsqueeze(-1)
        robot = st.robots[rows, i]
        state = SelectionState(remaining=robot[:, :k].clone(), cost=robot[:, k].clone(), active=robot[:, k + 1] > 0.5,
                               pool=pool, available=real,
                               position=st.robot_xy[rows, i].clone() if spatial else None,
                               dist_weight=st.dist_weight[rows] if spatial else None)
        actions, running, trans = run_selection(selector, state, greedy=greedy, allow_stop=allow_stop,
                                                generator=generator, record=record)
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


@dataclass(frozen=True)
class _Copies:
    """One decision repeated ``E`` times, in the layout :func:`select_sequentially` reads."""

    robots: torch.Tensor
    tasks: torch.Tensor
    task_mask: torch.Tensor
    m: torch.Tensor
    robot_xy: torch.Tensor | None
    task_xy: torch.Tensor | None
    dist_weight: torch.Tensor | None


def sequential_selection(selector: SelectionActor, robots: torch.Tensor, tasks: torch.Tensor, k: int, *,
                         copies: int = 1, greedy: bool = True, allow_stop: bool = False,
                         generator: torch.Generator | None = None, space=None
                         ) -> list[list[list[int]]]:
    """One decision, ``robots [m, Fr]``, ``tasks [n, Ft]`` (``space``: the
    :class:`learned.three_layer.policy.Space` of a distance-aware selection layer, else None) -> per copy,
    per robot, the task indices it selected in pick order (``copies`` independent draws when
    sampling; the inference side of :func:`select_sequentially`)."""
    m, n = len(robots), len(tasks)
    if m == 0 or n == 0:
        return [[[] for _ in range(m)] for _ in range(copies)]
    rep = lambda t: t.unsqueeze(0).expand(copies, *t.shape)  # noqa: E731
    batch = _Copies(rep(robots), rep(tasks), torch.ones(copies, n, dtype=torch.bool), torch.full((copies,), m),
                    rep(space.robot_xy) if space is not None else None,
                    rep(space.task_xy) if space is not None else None,
                    torch.full((copies,), float(space.dist_weight)) if space is not None else None)
    return select_sequentially(selector, batch, k, greedy=greedy, allow_stop=allow_stop,
                               generator=generator).selected
