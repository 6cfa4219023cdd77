"""The one forward of the two allocation layers: Global Allocation → candidate pools →
Individual Selection over a padded batch of decisions, the decode chosen by an argument (as
RL4CO's policies take ``decode_type``). Training acts with it (:func:`learned.three_layer.train.act`:
E episodes, one drawn candidate each, transitions recorded) and so does inference
(:meth:`learned.three_layer.policy.ThreeLayerPolicy.select`: one decision, the greedy candidate,
then N drawn ones for best-of-N).

``decode`` (:data:`DECODE_TYPES`): ``"greedy"`` — one candidate a decision, greedy in both
layers (the Global layer's greedy decode of π under ``global_decode``: argmax per task, one
draw, or the capacity-aware packing; then argmax selection); ``"sample"`` — ``samples``
candidates a decision drawn in both layers (k ~ π per task, or :func:`pack_sample` with
"pack"); ``"best_of"`` — the greedy candidate first, then ``samples`` drawn ones. Without the
Global layer (``global_layer`` False) the robots select in turn from the shared pool
(:func:`~learned.three_layer.selection_only.select_sequentially`), greedy or drawn alike.

The random draws come from ``generator`` in one fixed order: the greedy candidates' Global
draws (only ``global_decode = "sample"`` has any) for every decision, then the drawn
candidates' Global draws ("pack": decision by decision, sample by sample; otherwise one
``multinomial`` over every task of the batch, ``samples`` draws each), then the Individual
Selection's, all candidates' robots in one batch (its rows: candidate-major, decision by
decision; with a greedy candidate the drawn selection runs over its rows too and they are
discarded, so its stream does not depend on which rows are greedy).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import torch

from learned.kit.diagnostics import policy_stats
from learned.three_layer.global_allocation import allocation_mask, decode as global_decode_of, pack_sample
from learned.three_layer.individual_selection import SelectionState, picks_of, run_selection
from learned.three_layer.selection_only import select_sequentially

DECODE_TYPES = ("greedy", "sample", "best_of")


@dataclass(frozen=True)
class Stacked:
    """``E`` decisions zero/False-padded into one batch: ``robots [E, M, Fr]``, ``robot_mask``,
    ``tasks [E, N, Ft]``, ``task_mask``, ``n [E]``, ``m [E]``, ``value_scale [E]``; positions for a
    distance-aware selection (``robot_xy [E, M, 2]``, ``task_xy [E, N, 2]``, ``dist_weight [E]``)."""

    robots: torch.Tensor
    robot_mask: torch.Tensor
    tasks: torch.Tensor
    task_mask: torch.Tensor
    n: torch.Tensor
    m: torch.Tensor
    value_scale: torch.Tensor
    robot_xy: torch.Tensor | None = None
    task_xy: torch.Tensor | None = None
    dist_weight: torch.Tensor | None = None

    def repeat(self, times: int) -> Stacked:
        """Each decision ``times`` times in a row (decision-major)."""
        if times == 1:
            return self

        def rep(t: Any) -> Any:
            return None if t is None else t.repeat_interleave(times, 0)

        return Stacked(**{name: rep(getattr(self, name)) for name in self.__dataclass_fields__})


def _pad(ts: list[torch.Tensor]) -> torch.Tensor:
    return torch.nn.utils.rnn.pad_sequence(ts, batch_first=True)


def stack(decisions: Sequence[Any]) -> Stacked:
    """:class:`learned.three_layer.episodes.Decision` s (robots, tasks, value_scale, space) as one batch."""
    n = torch.tensor([len(d.tasks) for d in decisions])
    m = torch.tensor([len(d.robots) for d in decisions])
    xy: dict[str, torch.Tensor | None] = {"robot_xy": None, "task_xy": None, "dist_weight": None}
    if decisions[0].space is not None:
        xy = {
            "robot_xy": _pad([d.space.robot_xy for d in decisions]),
            "task_xy": _pad([d.space.task_xy for d in decisions]),
            "dist_weight": torch.tensor([d.space.dist_weight for d in decisions], dtype=torch.float32),
        }
    return Stacked(
        robots=_pad([d.robots for d in decisions]),
        robot_mask=torch.arange(int(m.max()))[None] < m[:, None],
        tasks=_pad([d.tasks for d in decisions]),
        task_mask=torch.arange(int(n.max()))[None] < n[:, None],
        n=n,
        m=m,
        value_scale=torch.tensor([d.value_scale for d in decisions], dtype=torch.float32),
        **xy,
    )


def single(robots: torch.Tensor, tasks: torch.Tensor, space: Any = None) -> Stacked:
    """One decision (``robots [m, Fr]``, ``tasks [n, Ft]``, every row real, every robot allocable;
    ``space``: a :class:`learned.three_layer.policy.Space` for a distance-aware selection) as a batch."""
    m, n = len(robots), len(tasks)
    xy: dict[str, torch.Tensor | None] = {}
    if space is not None:
        xy = {
            "robot_xy": space.robot_xy[None],
            "task_xy": space.task_xy[None],
            "dist_weight": torch.tensor([space.dist_weight], dtype=torch.float32),
        }
    return Stacked(
        robots=robots[None],
        robot_mask=torch.ones(1, m, dtype=torch.bool),
        tasks=tasks[None],
        task_mask=torch.ones(1, n, dtype=torch.bool),
        n=torch.tensor([n]),
        m=torch.tensor([m]),
        value_scale=torch.ones(1),
        **xy,
    )


@dataclass(frozen=True)
class Pools:
    """Candidate pools of ``E`` decisions as one selection batch (row ``e·M + i`` = robot i of
    decision e): ``task [E·M, P]`` the task index in each pool slot (−1: padding; slots in
    increasing task order, as :func:`learned.three_layer.policy.pools_of`) and ``size [E·M]``
    each pool's length."""

    task: torch.Tensor
    size: torch.Tensor


def batch_pools(assign: torch.Tensor, task_mask: torch.Tensor, m: int) -> Pools:
    """Pools of a batch of assignments ``assign [E, N]`` (robot index per task; padded tasks,
    ``task_mask`` False, belong to no pool) over ``m`` robot slots per decision."""
    e, n = assign.shape
    dec, task = torch.nonzero(task_mask, as_tuple=True)  # decision-major, task order
    row = dec * m + assign[dec, task]
    row, order = torch.sort(row, stable=True)
    task = task[order]
    size = torch.bincount(row, minlength=e * m)
    start = torch.cumsum(size, 0) - size
    slot = torch.arange(len(row)) - start[row]
    table = torch.full((e * m, max(1, int(size.max())) if len(row) else 1), -1, dtype=torch.long)
    table[row, slot] = task
    return Pools(table, size)


def batch_selection_state(
    robots: torch.Tensor,
    tasks: torch.Tensor,
    pools: Pools,
    k: int,
    robot_xy: torch.Tensor | None = None,
    task_xy: torch.Tensor | None = None,
    dist_weight: torch.Tensor | None = None,
) -> SelectionState:
    """The selection state of ``E`` decisions: ``robots [E, M, Fr]``, ``tasks [E, N, Ft]`` -> one
    row per robot slot (``E·M`` rows; padded robots have empty pools) with ``pool [E·M, P, K + 1]``
    (demand and reward columns: selection matches on attributes). The distance-aware variant
    also takes ``robot_xy [E, M, 2]``, ``task_xy [E, N, 2]`` and ``dist_weight [E]`` (the pool then
    carries the tasks' positions, ``[E·M, P, K + 3]``)."""
    e, m = robots.shape[:2]
    real = pools.task >= 0
    dec = torch.arange(e).repeat_interleave(m)[:, None].expand_as(pools.task)
    idx = pools.task.clamp(min=0)
    pool = tasks[dec, idx, : k + 1]
    if robot_xy is not None:
        assert task_xy is not None and dist_weight is not None
        pool = torch.cat([pool, task_xy[dec, idx]], -1)
    pool = pool * real.unsqueeze(-1)
    flat = robots.reshape(e * m, -1)
    position = weight = None
    if robot_xy is not None:
        assert dist_weight is not None
        position = robot_xy.reshape(e * m, 2).clone()
        weight = dist_weight.repeat_interleave(m)
    return SelectionState(
        remaining=flat[:, :k].clone(),
        cost=flat[:, k].clone(),
        active=flat[:, k + 1] > 0.5,
        pool=pool,
        available=real,
        position=position,
        dist_weight=weight,
    )


@dataclass(frozen=True)
class Acted:
    """What :func:`forward` produced for ``E`` decisions of ``per_decision`` (C) candidates each;
    candidate rows are decision-major (row ``e·C + c``). ``selected`` (per candidate, per robot,
    task indices in pick order); ``assign [E·C, N]`` (robot per task; padded tasks get robot 0,
    and they are in no pool; all zeros without the Global layer). With ``record`` (training):
    ``reward [E·C]`` (eq. 13 in the features' units: Σ over robots that selected tasks of
    (Σ r_j − c_i); the distance-aware selection's leg charges are not part of it), the
    Individual Selection ``transitions`` (tensors, one row per pick or stop; ``row`` = robot slot
    (e·C + c)·M + i, its pool ``pool[row]`` of length ``pool_size[row]``) and ``policy``, the
    Global layer's π per decision (:func:`learned.kit.diagnostics.policy_stats`: Σ entropy /
    log M, Σ top-π, count over its tasks; None without the Global layer)."""

    per_decision: int
    selected: list[list[list[int]]]
    assign: torch.Tensor
    reward: torch.Tensor | None = None
    transitions: dict[str, torch.Tensor] | None = None
    pool_size: torch.Tensor | None = None
    pool: torch.Tensor | None = None
    policy: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None

    def candidates(self, e: int) -> list[list[list[int]]]:
        """Decision ``e``'s candidates (the greedy one first under ``"best_of"``)."""
        c = self.per_decision
        return self.selected[e * c : (e + 1) * c]


@torch.no_grad()
def forward(
    actor,
    selector,
    st: Stacked,
    *,
    k: int,
    allow_stop: bool,
    global_layer: bool = True,
    global_decode: str = "argmax",
    decode: str = "greedy",
    samples: int = 1,
    generator: torch.Generator | None = None,
    record: bool = False,
) -> Acted:
    """Both allocation layers on the decisions of ``st`` (see the module): ``decode`` one of
    :data:`DECODE_TYPES`, ``samples`` the drawn candidates a decision ("sample", "best_of");
    ``global_decode`` the Global layer's decode
    (:data:`learned.three_layer.global_allocation.DECODES`); ``record`` (training, ``decode =
    "sample"`` only) adds the rewards, transitions, pools and π statistics to the result."""
    if decode not in DECODE_TYPES:
        raise ValueError(f"decode must be one of {DECODE_TYPES}, got {decode!r}")
    if record and decode != "sample":
        raise ValueError("record=True records drawn candidates: decode must be 'sample'")
    greedy = decode != "sample"
    drawn = 0 if decode == "greedy" else int(samples)
    per = int(greedy) + drawn
    if not global_layer:
        return _turns(selector, st, k, allow_stop, greedy, drawn, generator, record)
    e, n = st.task_mask.shape
    m = st.robots.shape[1]
    logits = actor(st.robots, st.tasks, st.robot_mask, st.task_mask)  # [E, N, M]
    probs = torch.softmax(logits, -1)
    stats = policy_stats(probs, allocation_mask(st.robot_mask, st.task_mask)) if record else None
    assign = torch.zeros(e, per, n, dtype=torch.long)
    demand = lambda b: st.tasks[b, : int(st.n[b]), :k]  # noqa: E731
    capacity = lambda b: st.robots[b, : int(st.m[b]), :k]  # noqa: E731
    for b in range(e if greedy else 0):
        nb, mb = int(st.n[b]), int(st.m[b])
        assign[b, 0, :nb] = global_decode_of(
            probs[b, :nb, :mb], global_decode, demand=demand(b), capacity=capacity(b), sample=False, generator=generator
        )
    if drawn and global_decode == "pack":
        for b in range(e):
            nb, mb = int(st.n[b]), int(st.m[b])
            for s in range(drawn):
                assign[b, int(greedy) + s, :nb] = pack_sample(probs[b, :nb, :mb], demand(b), capacity(b), generator)
    elif drawn:  # k ~ π per task (one draw with replacement = one without: the same stream)
        out = torch.multinomial(probs.reshape(e * n, m), drawn, replacement=True, generator=generator)
        assign[:, int(greedy) :] = out.view(e, n, drawn).transpose(1, 2).masked_fill(~st.task_mask[:, None, :], 0)
    assign = assign.view(e * per, n)
    cand = st.repeat(per)
    pools = batch_pools(assign, cand.task_mask, m)
    state = batch_selection_state(cand.robots, cand.tasks, pools, k, cand.robot_xy, cand.task_xy, cand.dist_weight)
    rows, p = state.available.shape
    runs = {}  # "greedy" / "drawn" -> (actions [T, rows], running [T, rows])
    if greedy:
        runs["greedy"] = run_selection(selector, state, greedy=True, allow_stop=allow_stop)[:2]
    trans = None
    if drawn:
        actions, running, trans = run_selection(
            selector, state, greedy=False, allow_stop=allow_stop, generator=generator, record=record
        )
        runs["drawn"] = (actions, running)
    slots = {key: picks_of(a, r, p) for key, (a, r) in runs.items()}
    if greedy and drawn:  # the greedy candidates' rows from the greedy run, the others from the drawn one
        first = ((torch.arange(rows) // m) % per == 0).tolist()
        merged = [slots["greedy"][r] if first[r] else slots["drawn"][r] for r in range(rows)]
    else:
        merged = slots["greedy" if greedy else "drawn"]
    table = pools.task.tolist()
    selected = [
        [[table[c * m + i][x] for x in merged[c * m + i]] for i in range(int(cand.m[c]))] for c in range(e * per)
    ]
    if not record:
        return Acted(per, selected, assign)
    actions, running = runs["drawn"]
    picked = torch.zeros(rows, p + 1, dtype=torch.bool)
    t_idx, r_idx = torch.nonzero(running, as_tuple=True)
    picked[r_idx, actions[t_idx, r_idx]] = True
    picked = picked[:, :p]
    per_robot = (state.pool[..., k] * picked).sum(-1) - state.cost * picked.any(-1)
    return Acted(per, selected, assign, per_robot.view(e * per, m).sum(-1), trans or {}, pools.size, state.pool, stats)


def _turns(
    selector,
    st: Stacked,
    k: int,
    allow_stop: bool,
    greedy: bool,
    drawn: int,
    generator: torch.Generator | None,
    record: bool,
) -> Acted:
    """:func:`forward` without the Global layer: the greedy turns of every decision (one batch),
    then ``drawn`` drawn turns of each (one batch of the decisions repeated)."""
    e = len(st.m)
    per = int(greedy) + drawn
    picks: list[list[list[list[int]]]] = [[] for _ in range(e)]
    if greedy:
        g = select_sequentially(selector, st, k, greedy=True, allow_stop=allow_stop)
        for b in range(e):
            picks[b].append(g.selected[b])
    t = None
    if drawn:
        t = select_sequentially(
            selector, st.repeat(drawn), k, greedy=False, allow_stop=allow_stop, generator=generator, record=record
        )
        for b in range(e):
            picks[b] += t.selected[b * drawn : (b + 1) * drawn]
    assign = torch.zeros(e * per, st.task_mask.shape[1], dtype=torch.long)
    selected = [c for b in picks for c in b]
    if not record:
        return Acted(per, selected, assign)
    assert t is not None
    return Acted(per, selected, assign, t.reward, t.transitions, t.pool_size, t.pool)
