"""The three-layer policy at inference: Global Allocation → candidate pools → Individual
Selection → Sequence layer → routes (paper Fig. 1). Batch-free CPU inference: one instance
(or one dynamic snapshot) at a time, through the forward training acts with
(:func:`learned.three_layer.acting.forward`); best-of-N sampling runs its N samples as one batch.

Shapes: robot features ``[m, Fr]``, task features ``[n, Ft]`` (:mod:`learned.three_layer.features`);
an assignment is ``[n]`` robot indices (Global layer); a selection is, per robot, the task
indices it keeps (Individual layer); routes are those lists in visiting order.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import torch

from mrta_opt.dynamic.snapshot import Allocation, Snapshot
from mrta_opt.errors import InputError
from mrta_opt.evaluator import objective
from mrta_opt.instance import Instance
from learned.three_layer.acting import Pools, batch_pools, batch_selection_state  # noqa: F401 (their old home)
from learned.three_layer.acting import forward, single
from learned.three_layer.features import Scale, instance_features, robot_features, task_features
from learned.three_layer.global_allocation import DECODES, AllocationActor
from learned.three_layer.individual_selection import SelectionActor, SelectionState
from learned.three_layer.sequencing import InsertionSequencer, Sequencer

MODES = ("greedy", "sample")
#: Best-of-N sampling draws its samples in batches of at most this many (bounded memory, and
#: the deadline is checked between batches); N up to this is one batch, as it always was.
SAMPLE_BATCH = 64


@contextlib.contextmanager
def torch_threads(n: int | None):
    """Run with ``n`` torch threads (None: leave as is), restoring the previous count.

    Small networks, one instance at a time: one thread is fastest, and on a busy machine
    several threads mostly wait for each other (measured here: 8 ms vs ~200 ms a round)."""
    if n is None:
        yield
        return
    old = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(old)


def pools_of(assign: np.ndarray, m: int) -> list[list[int]]:
    """Candidate pools C_i = {j | k_j = i} from an assignment ``[n]`` (the one-decision form of
    :func:`~learned.three_layer.acting.batch_pools`, which the forward uses)."""
    pools: list[list[int]] = [[] for _ in range(m)]
    for j, i in enumerate(np.asarray(assign).tolist()):
        pools[int(i)].append(j)
    return pools


@dataclass(frozen=True)
class Space:
    """What the distance-aware Individual Selection needs besides features: map-normalised
    ``robot_xy [m, 2]`` (current positions) and ``task_xy [n, 2]``, and ``dist_weight`` (distance
    cost per normalised map unit, in the features' value units)."""

    robot_xy: torch.Tensor
    task_xy: torch.Tensor
    dist_weight: float

    @classmethod
    def of(cls, robot_xy: np.ndarray, task_xy: np.ndarray, distance_cost: float, scale: Scale) -> Space:
        return cls(
            torch.as_tensor(np.asarray(robot_xy, float).reshape(-1, 2) / scale.size, dtype=torch.float32),
            torch.as_tensor(np.asarray(task_xy, float).reshape(-1, 2) / scale.size, dtype=torch.float32),
            float(distance_cost) * scale.size / scale.value,
        )


def selection_state(
    robots: torch.Tensor,
    tasks: torch.Tensor,
    pools: Sequence[Sequence[int]],
    k: int,
    space: Space | None = None,
    robot_rows: Sequence[int] | None = None,
) -> SelectionState:
    """One row per pool: ``robots [R, Fr]`` (row r's robot), ``tasks [n, Ft]`` -> state with
    ``pool [R, P, K + 1]`` (demand and reward columns: selection matches on attributes).

    With ``space`` (distance-aware variant) the pool also carries the tasks' positions
    (``[R, P, K + 3]``) and the state the robots' positions; ``robot_rows [R]`` says which
    robot of ``space.robot_xy`` each row is (default: row r is robot r). The list form of
    :func:`~learned.three_layer.acting.batch_selection_state` (which the forward uses): the
    reference the batched one is checked against."""
    r = len(pools)
    p = max(1, max((len(x) for x in pools), default=0))
    width = k + 1 + (2 if space is not None else 0)
    pool = torch.zeros(r, p, width)
    available = torch.zeros(r, p, dtype=torch.bool)
    for row, idx in enumerate(pools):
        if idx:
            pool[row, : len(idx), : k + 1] = tasks[list(idx), : k + 1]
            if space is not None:
                pool[row, : len(idx), k + 1 :] = space.task_xy[list(idx)]
            available[row, : len(idx)] = True
    position = weight = None
    if space is not None:
        rows = list(range(r)) if robot_rows is None else list(robot_rows)
        position = space.robot_xy[rows].clone()
        weight = torch.full((r,), space.dist_weight)
    return SelectionState(
        remaining=robots[:, :k].clone(),
        cost=robots[:, k].clone(),
        active=robots[:, k + 1] > 0.5,
        pool=pool,
        available=available,
        position=position,
        dist_weight=weight,
    )


@dataclass
class Plan:
    """Selected task indices per robot (unordered, ``selected``) and the ordered ``routes``."""

    selected: list[list[int]]
    routes: list[list[int]] = field(default_factory=list)
    value: float = float("-inf")


class ThreeLayerPolicy:
    """Inference wrapper around the trained actors and a :class:`Sequencer`."""

    def __init__(
        self,
        actor: AllocationActor,
        selector: SelectionActor,
        *,
        k: int,
        use_position: bool,
        allow_stop: bool,
        sequencer: Sequencer | None = None,
        name: str = "three-layer",
        threads: int | None = 1,
        selection_distance: bool = False,
        global_decode: str = "argmax",
        dynamic_scale: str = "episode",
        global_layer: bool = True,
        round_samples: int = 0,
    ):
        self.actor = actor.eval()
        self.selector = selector.eval()
        self.k = int(k)
        self.use_position = bool(use_position)
        self.allow_stop = bool(allow_stop)
        self.selection_distance = bool(selection_distance)
        if global_decode not in DECODES:
            raise ValueError(f"global_decode must be one of {DECODES}, got {global_decode!r}")
        #: the Global layer's decode (learned.three_layer.global_allocation.DECODES)
        self.global_decode = global_decode
        #: Env B normalisers: "episode" (the episode's first round's, kept) or "round"
        self.dynamic_scale = dynamic_scale
        #: False: no Global layer, the Individual Selection alone over the shared pool
        #: (ablation global_layer = false; learned.three_layer.selection_only)
        self.global_layer = bool(global_layer)
        #: Env B rounds: 0 = one candidate (the greedy decode); N > 0 = best of the greedy one and N
        #: drawn in both layers, by the round's eq.-4 value (:func:`round_value`)
        self.round_samples = int(round_samples)
        self._episode: tuple[Scale, int] | None = None  # (scale, last round seen) in "episode" mode
        self.sequencer = sequencer or InsertionSequencer()
        self.name = name
        self.threads = threads
        self.seed = 0

    # ------------------------------------------------------------ two upper layers
    @torch.inference_mode()
    def select(
        self,
        robots: np.ndarray,
        tasks: np.ndarray,
        *,
        mode: str = "greedy",
        n_samples: int = 16,
        generator: torch.Generator | None = None,
        space: Space | None = None,
    ) -> list[list[list[int]]]:
        """Candidates, each a per-robot list of selected task indices, from the one three-layer
        forward (:func:`learned.three_layer.acting.forward` on this one decision). Greedy: one
        candidate (the Global layer's decode of π, ``global_decode``: argmax per task, one draw,
        or the capacity-aware packing; then argmax selection). Sample: the greedy one plus
        ``n_samples`` drawn in both layers (from π, §4.1; "pack": the sampled packing,
        :func:`~learned.three_layer.global_allocation.pack_sample`).
        ``space`` is required by a distance-aware selection layer and ignored otherwise.
        Without the Global layer (``global_layer`` False) the robots select in turn from the
        shared pool (:mod:`learned.three_layer.selection_only`): the greedy candidate, plus
        ``n_samples`` sampled ones."""
        if not self.selection_distance:
            space = None
        elif space is None:
            raise ValueError("this policy's Individual Selection is distance-aware: pass space=")
        rb = torch.as_tensor(robots)
        tb = torch.as_tensor(tasks)
        m, n = len(rb), len(tb)
        if n == 0 or m == 0:
            return [[[] for _ in range(m)]]
        acted = forward(
            self.actor,
            self.selector,
            single(rb, tb, space),
            k=self.k,
            allow_stop=self.allow_stop,
            global_layer=self.global_layer,
            global_decode=self.global_decode,
            decode="best_of" if mode == "sample" else "greedy",
            samples=n_samples,
            generator=generator,
        )
        return acted.candidates(0)

    # ---------------------------------------------------------------- sequence layer
    def order(
        self, start: np.ndarray, task_xy: np.ndarray, tasks: list[int], mode: str, rounding: str = "none"
    ) -> list[int]:
        if len(tasks) <= 1:
            return list(tasks)
        kw = {"rounding": rounding} if getattr(self.sequencer, "uses_rounding", False) else {}
        o = self.sequencer.order(start, task_xy[tasks], mode=mode, **kw)
        return [tasks[x] for x in o]

    def order_all(
        self, starts: np.ndarray, task_xy: np.ndarray, selected: list[list[int]], rounding: str = "none"
    ) -> list[list[int]]:
        """Every robot's route. A sequencer may offer ``order_many(starts [R, 2], [task_xy_r])``
        (one batched call, e.g. a pointer network decoding all robots at once); otherwise
        one ``order`` call per robot with two or more tasks (legs rounded by ``rounding``
        where the sequencer measures them)."""
        many = getattr(self.sequencer, "order_many", None)
        todo = [i for i, sel in enumerate(selected) if len(sel) > 1]
        routes = [list(sel) for sel in selected]
        if many is not None and todo:
            orders = many(np.asarray(starts)[todo], [task_xy[selected[i]] for i in todo])
            for i, o in zip(todo, orders):
                routes[i] = [selected[i][x] for x in o]
            return routes
        for i in todo:
            routes[i] = self.order(starts[i], task_xy, selected[i], "greedy", rounding)
        return routes

    def plan(
        self, inst: Instance, *, mode: str = "greedy", n_samples: int = 16, seed: int = 0, deadline: float | None = None
    ) -> Plan:
        """Routes for a static instance; best-of-N by the evaluator's eq. 4 when sampling.
        Past ``deadline`` (a ``time.perf_counter()`` value) no further batch of samples is
        drawn and no further candidate ordered: the best so far is returned (the greedy
        candidate, the first, always is)."""
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}")
        robots, tasks, scale = instance_features(inst, self.use_position)
        space = Space.of(inst.robot_pos, inst.task_pos, inst.distance_cost, scale) if self.selection_distance else None
        gen = torch.Generator().manual_seed(int(seed))
        best: Plan | None = None
        late = lambda: deadline is not None and time.perf_counter() > deadline  # noqa: E731
        with torch_threads(self.threads):  # the Sequence layer's decodes too
            drawn = 0
            while best is None or (mode == "sample" and drawn < n_samples and not late()):
                batch = min(SAMPLE_BATCH, n_samples - drawn) if mode == "sample" else 0
                candidates = self.select(robots, tasks, mode=mode, n_samples=batch, generator=gen, space=space)
                if best is not None:
                    candidates = candidates[1:]  # each batch repeats the greedy candidate
                drawn += batch
                for selected in candidates:
                    if best is not None and late():
                        break
                    routes = self.order_all(inst.robot_pos, inst.task_pos, selected, inst.distance_rounding)
                    v = objective(inst, routes)
                    if best is None or v > best.value + 1e-9:  # ties keep the earlier (greedy) candidate
                        best = Plan(selected=selected, routes=routes, value=v)
        assert best is not None
        return best

    # -------------------------------------------------------- dynamic policy adapter
    def reset(self, seed: int) -> None:
        self.seed = int(seed)
        self._episode = None

    def round_scale(self, snapshot: Snapshot) -> Scale | None:
        """The normalisers for this round: ``dynamic_scale = "episode"``: the episode's first
        round's :func:`snapshot_scale`, kept until :meth:`reset` or a round number that does not
        increase (a new episode); ``"round"``: None (each round its own)."""
        if self.dynamic_scale != "episode":
            return None
        if self._episode is None or snapshot.round <= self._episode[1]:
            self._episode = (snapshot_scale(snapshot), snapshot.round)
        self._episode = (self._episode[0], snapshot.round)
        return self._episode[0]

    def allocate(self, snapshot: Snapshot) -> Allocation:
        """One allocation round of a dynamic episode (mrta_opt.dynamic Policy contract):
        allocable robots and open tasks go through the three layers; each robot's list is
        ordered from its current position."""
        robots_v, tasks_v = snapshot.robots, snapshot.tasks
        if len(snapshot.resources) != self.k:
            raise InputError("scenario", f"K = {len(snapshot.resources)} resources, the checkpoint expects {self.k}")
        scale = self.round_scale(snapshot)  # before the early return: the first round sets it
        if not robots_v or not tasks_v:
            return {}
        rf, tf = snapshot_features(snapshot, self.use_position, scale)
        starts = np.array([r.position for r in robots_v], float).reshape(-1, 2)
        space = snapshot_space(snapshot, scale) if self.selection_distance else None
        gen = torch.Generator().manual_seed(self.seed * 1_000_003 + snapshot.round)  # "sample" decode only
        txy = snapshot.task_positions()
        with torch_threads(self.threads):
            if self.round_samples <= 0:
                selected = self.select(rf, tf, mode="greedy", space=space, generator=gen)[0]
                routes = self.order_all(starts, txy, selected, snapshot.distance_rounding)
            else:  # best of the greedy candidate (first: it wins ties) and round_samples draws
                best = None
                for selected in self.select(
                    rf, tf, mode="sample", n_samples=self.round_samples, space=space, generator=gen
                ):
                    cand = self.order_all(starts, txy, selected, snapshot.distance_rounding)
                    v = round_value(snapshot, cand)
                    if best is None or v > best[0] + 1e-9:
                        best = (v, cand)
                assert best is not None
                routes = best[1]
        return {robots_v[i].id: [tasks_v[j].id for j in route] for i, route in enumerate(routes) if route}


def round_value(snapshot: Snapshot, routes: Sequence[Sequence[int]]) -> float:
    """Eq. 4 of one round's plan as the snapshot sees it: per robot with a route (indices into
    ``snapshot.tasks``, robot i = ``snapshot.robots[i]``), its tasks' rewards, minus its
    activation cost unless deployed, minus the distance cost of the path from where it stands.
    With ``return_to_start`` the path ends at the robot's start, less the leg home from where it
    stands, which the simulator charges whether or not the robot is routed (0 for a robot still
    at its start)."""
    txy = snapshot.task_positions()
    total = 0.0
    for robot, route in zip(snapshot.robots, routes):
        if not route:
            continue
        pts = [robot.position, *(tuple(txy[j]) for j in route)]
        length = sum(snapshot.leg(a, b) for a, b in zip(pts[:-1], pts[1:]))
        if snapshot.return_to_start:  # the way home is charged either way: count only the change
            length += snapshot.leg(pts[-1], robot.start) - snapshot.leg(robot.position, robot.start)
        total += (
            sum(snapshot.tasks[j].reward for j in route)
            - (0.0 if robot.deployed else robot.activation_cost)
            - snapshot.distance_cost * length
        )
    return total


def snapshot_scale(snapshot: Snapshot) -> Scale:
    """Normalisers of a dynamic round: the allocable robots' full capacities and activation
    costs, the open tasks' rewards, the map (what the snapshot shows). With
    ``dynamic_scale = "episode"`` the first round's is kept for the whole episode (a snapshot
    never shows the robots and tasks still to come, so that is as far as a policy can see)."""
    k = len(snapshot.resources)
    cap = np.array([r.capacity for r in snapshot.robots], float).reshape(-1, k)
    rew = np.array([t.reward for t in snapshot.tasks], float)
    act = np.array([r.activation_cost for r in snapshot.robots], float)
    return Scale.of(cap, rew, act, snapshot.width, snapshot.height)


def snapshot_space(snapshot: Snapshot, scale: Scale | None = None) -> Space:
    """Positions of a dynamic round for the distance-aware selection (robots where they are
    now); ``scale`` None: this round's :func:`snapshot_scale`."""
    return Space.of(
        np.array([r.position for r in snapshot.robots], float),
        snapshot.task_positions(),
        snapshot.distance_cost,
        scale or snapshot_scale(snapshot),
    )


def snapshot_features(
    snapshot: Snapshot, use_position: bool, scale: Scale | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Features of a dynamic round: robots = allocable robots (remaining resources; a deployed
    robot's activation cost is sunk), tasks = open tasks. Normalised by ``scale`` (None: this
    round's :func:`snapshot_scale`)."""
    rv, tv = snapshot.robots, snapshot.tasks
    k = len(snapshot.resources)
    rew = np.array([t.reward for t in tv], float)
    act = np.array([r.activation_cost for r in rv], float)
    scale = scale or snapshot_scale(snapshot)
    robots = robot_features(
        np.array([r.remaining for r in rv], float).reshape(-1, k),
        act,
        np.array([r.deployed for r in rv], float),
        np.array([r.position for r in rv], float).reshape(-1, 2),
        scale,
        use_position,
    )
    tasks = task_features(
        np.array([t.demand for t in tv], float).reshape(-1, k), rew, snapshot.task_positions(), scale, use_position
    )
    return robots, tasks
