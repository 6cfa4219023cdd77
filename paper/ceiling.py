"""The distance-blind ceiling (issue 21): how far allocations chosen without positions can get.

The paper's Global Allocation and Individual Selection layers, and their training reward
(eq. 12–13: ``R_i = Σ_{j∈a_i} r_j − c_i``, ``R = Σ_i R_i``), never see a position; only the
Sequence layer orders each robot's tasks spatially. The true objective is eq. 4 (rewards −
activation costs − distance_cost · path length, :mod:`mrta_opt.evaluator`). Two ceilings of
such allocations, each scored by the evaluator with every robot's tasks in their optimal
order (:func:`mrta_opt.routes.held_karp.shortest_path`, open or closed as the instance says):

- :func:`eq13_optimal_allocation`: the allocation a perfect optimiser of the training reward
  returns (a MILP on HiGHS). Eq. 13 has many optima (any re-partition of the same tasks among
  the same robots that keeps capacities scores the same), so two readings are reported: the
  one HiGHS returns (*neutral*: the tie-break knows nothing of positions), and the best eq. 4
  among all eq.-13-optimal allocations (*best case*: a second, lexicographic stage over
  enumerated task sets with their shortest paths; it uses the positions, so it is an upper
  reading of what eq. 13 could lead to).
- :func:`best_distance_blind_allocation`: the best a position-blind allocator can do in
  expectation (definition in its docstring).

Nothing here imports torch. ``python -m paper.ceiling -o reports/paper`` (or
``python -m paper ceiling``) writes ``ceiling.csv`` (per instance) and
``ceiling-length.csv`` (the L(k) estimates), then re-renders ``table2.md`` with its ceiling
section; ``claims.md`` gets its row from ``ceiling.csv`` on the next report build.
"""

from __future__ import annotations

import argparse
import csv
import gzip
import io
import math
import shutil
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import highspy
import numpy as np

from mrta_opt.bench.spread import t975
from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate_indices
from mrta_opt.instance import Instance
from mrta_opt.io import write_atomic
from mrta_opt.routes import held_karp
from mrta_opt.distance import legs
from mrta_opt.solvers.milp import MilpParams
from mrta_opt.solvers.milp import highs as hi
from mrta_opt.solvers.milp.packing import packing_model
from mrta_opt.solvers.route_enum import TooManyStates, enumerate_columns
from mrta_opt.solvers.symmetry import robot_classes
from mrta_opt.tolerances import CAPACITY_TOL

#: The families the report covers: (name, instance folder, store holding its references).
FAMILIES = (
    ("paper-table2", "instances/paper-table2", "reports/paper/table2.sqlite.gz"),
    ("paper-static", "instances/paper-static", "reports/full/results.sqlite"),
)
#: The paper's Table 2 Env A total return of the three-layer policy (paper-table2 is calibrated to it).
PAPER_TOTAL = 263.5


@dataclass(frozen=True)
class CeilingParams:
    #: Monte Carlo samples of L(k) (one random start and k_max random tasks per sample).
    samples: int = 2000
    seed: int = 0
    #: HiGHS time limit per MILP (seconds); the eq.-13 and distance-blind models solve in well under 1 s.
    time_limit: float = 120.0
    #: State budget and seconds of the best-case stage's task-set enumeration (beyond: not computed).
    max_states: int = 3_000_000
    enumeration_time: float = 15.0
    #: HiGHS gaps: rewards and activation costs have 2 decimals, so eq. 13 values lie on a 0.01
    #: grid and an absolute gap below 0.01 proves the eq.-13 optimum exactly.
    mip_rel_gap: float = 0.0
    mip_abs_gap: float = 1e-3
    #: L(k) is estimated by Held–Karp up to this k (cost 2^k per sample); beyond it the model
    #: uses L(k_cap), a lower bound (L is nondecreasing), so the model's value stays an upper
    #: bound in expectation, and its allocation is exactly optimal when no robot holds more.
    k_cap: int = 12

    def __post_init__(self) -> None:
        if self.samples < 2:
            raise ValueError("samples must be >= 2")
        if not self.time_limit > 0:
            raise ValueError("time_limit must be > 0")


@dataclass(frozen=True)
class Allocation:
    """Task sets per robot (``sets[i]``, unordered) and the MILP's own objective value."""

    sets: tuple[tuple[int, ...], ...]
    milp_value: float
    status: str
    #: HiGHS's proven upper bound on the model's objective (= milp_value when Optimal).
    bound: float = math.nan


# ------------------------------------------------------------------ the allocation MILPs
def _solve(model: hi.Model, p: CeilingParams) -> tuple[np.ndarray, float, str, float]:
    h = hi.highs(MilpParams(threads=1, mip_rel_gap=p.mip_rel_gap, mip_abs_gap=p.mip_abs_gap), p.seed)
    model.to_highs(h)
    h.setOptionValue("time_limit", float(p.time_limit))
    h.run()
    status = h.modelStatusToString(h.getModelStatus())
    if h.getInfo().primal_solution_status != 2:
        raise RuntimeError(f"HiGHS found no allocation ({status})")
    info = h.getInfo()
    return (
        np.asarray(h.getSolution().col_value),
        float(info.objective_function_value),
        status,
        float(info.mip_dual_bound),
    )


def _allocation_model(instance: Instance) -> tuple[hi.Model, np.ndarray, np.ndarray]:
    """max Σ r_j x_ij − Σ c_i y_i s.t. each task at most once, Σ_j d_jk x_ij <= C_ik y_i, x_ij <= y_i."""
    n, m = instance.n, instance.m
    mdl = hi.Model()
    x = np.array([[mdl.col(instance.reward[j]) for j in range(n)] for _ in range(m)], dtype=np.int64).reshape(m, n)
    y = np.array([mdl.col(-instance.activation_cost[i]) for i in range(m)], dtype=np.int64)
    for j in range(n):
        mdl.row([(int(x[i, j]), 1.0) for i in range(m)], -highspy.kHighsInf, 1.0)
    for i in range(m):
        for k in range(instance.k):
            terms = [(int(x[i, j]), instance.demand[j, k]) for j in range(n) if instance.demand[j, k] > 0]
            mdl.row(terms + [(int(y[i]), -(instance.capacity[i, k] + CAPACITY_TOL))], -highspy.kHighsInf, 0.0)
        for j in range(n):
            mdl.row([(int(x[i, j]), 1.0), (int(y[i]), -1.0)], -highspy.kHighsInf, 0.0)
    return mdl, x, y


def _sets(values: np.ndarray, x: np.ndarray) -> tuple[tuple[int, ...], ...]:
    return tuple(tuple(int(j) for j in np.flatnonzero(values[x[i]] > 0.5)) for i in range(x.shape[0]))


def eq13_optimal_allocation(
    instance: Instance, params: CeilingParams | None = None, sets: TaskSets | None = None
) -> Allocation:
    """An allocation maximising the training reward of eq. 12–13, ``Σ_i (Σ_{j∈a_i} r_j − c_i)``
    over used robots, subject to capacity in every resource and each task at most once (a MILP
    on HiGHS, :class:`mrta_opt.solvers.milp.highs.Model`). Of the many optima, the one HiGHS
    returns (seeded, deterministic): the *neutral* tie-break. With ``sets``
    (:func:`task_sets`), the same problem as set packing over them (a far tighter LP; the
    families' MILPs then prove their optimum in seconds)."""
    p = params or CeilingParams()
    if sets is not None and len(sets.v13):
        out = sets.packing(instance, sets.v13, p)
        if out is not None:
            return out
    mdl, x, _ = _allocation_model(instance)
    values, obj, status, bound = _solve(mdl, p)
    return Allocation(_sets(values, x), obj, status, bound)


def _cardinality_bound(instance: Instance) -> np.ndarray:
    """Per robot an upper bound on how many tasks it can hold: the largest k whose k smallest
    demands fit in every resource separately (capped at Held–Karp's limit)."""
    out = []
    for i in range(instance.m):
        k_i = instance.n
        for k in range(instance.k):
            cum = np.cumsum(np.sort(instance.demand[:, k]))
            k_i = min(k_i, int(np.searchsorted(cum, instance.capacity[i, k] + CAPACITY_TOL, side="right")))
        out.append(k_i)
    return np.array(out, dtype=np.int64)


def max_tasks(instance: Instance) -> int:
    """The most tasks any robot of ``instance`` can hold (an upper bound; see :func:`_cardinality_bound`)."""
    return int(_cardinality_bound(instance).max(initial=0))


@dataclass(frozen=True)
class PathLengths:
    """L(k), k = 0..k_max: the expected shortest path from a uniform random start through k
    uniform random tasks on a ``width`` × ``height`` map (closed: back to the start), with the
    standard error of each Monte Carlo mean."""

    mean: np.ndarray
    se: np.ndarray
    samples: int
    closed: bool

    def __call__(self, k: int) -> float:
        """L(k); beyond the estimated range L(k_max), a lower bound (L is nondecreasing)."""
        return float(self.mean[min(k, len(self.mean) - 1)])


def expected_path_lengths(
    width: float,
    height: float,
    k_max: int,
    *,
    closed: bool = False,
    rounding: str = "none",
    samples: int = 2000,
    seed: int = 0,
) -> PathLengths:
    """Monte Carlo estimate of L(0..k_max). Each sample draws a start and ``k_max`` tasks
    uniformly on the map (``np.random.default_rng(seed)``), runs Held–Karp once and reads the
    shortest path through its first k tasks for every k, so L is estimated on common samples
    (and is nondecreasing in every sample: a shortest path through more points is no shorter)."""
    if not 0 <= k_max <= held_karp.MAX_TASKS:
        raise ValueError(f"k_max must lie in [0, {held_karp.MAX_TASKS}], got {k_max}")
    rng = np.random.default_rng(seed)
    out = np.zeros((samples, k_max + 1))
    masks = (1 << np.arange(k_max + 1)) - 1
    for s in range(samples):
        pts = rng.uniform(0.0, 1.0, size=(k_max + 1, 2)) * np.array([width, height])
        if k_max == 0:
            continue
        start_leg = legs(pts[:1], pts[1:], rounding)[0]
        dist = legs(pts[1:], pts[1:], rounding)
        lengths = held_karp.lengths(held_karp.table(start_leg, dist), start_leg, closed)
        out[s] = lengths[masks]
    return PathLengths(out.mean(0), out.std(0, ddof=1) / math.sqrt(samples), samples, closed)


def path_lengths_for(instance: Instance, p: CeilingParams | None = None, k_max: int | None = None) -> PathLengths:
    p = p or CeilingParams()
    k = min(max_tasks(instance) if k_max is None else k_max, p.k_cap, held_karp.MAX_TASKS)
    return expected_path_lengths(
        instance.width,
        instance.height,
        k,
        closed=instance.return_to_start,
        rounding=instance.distance_rounding,
        samples=p.samples,
        seed=p.seed,
    )


def best_distance_blind_allocation(
    instance: Instance,
    lengths: PathLengths | None = None,
    params: CeilingParams | None = None,
    sets: TaskSets | None = None,
) -> Allocation:
    """The best allocation, in expectation, of an allocator that never sees a position.

    Definition. A position-blind allocator sees demands, rewards, capacities, activation costs
    and the counts (and the map's size and open/closed rule, common to the family), never the
    robots' or tasks' positions. In the paper's scenarios (:mod:`mrta_opt.generate.paper`,
    ``paper_table2`` / ``paper_static``) every robot and task position is an independent
    uniform draw on the map, drawn independently of every one of those features. Given the
    features, the expected eq. 4 value of an allocation ``a`` whose robots' tasks are then
    ordered optimally is therefore ``Σ_i [a_i ≠ ∅] (Σ_{j∈a_i} r_j − c_i − distance_cost ·
    L(|a_i|))``, with L(k) the expected shortest path from a uniform start through k uniform
    tasks (:func:`expected_path_lengths`); no position-blind rule, randomised or learned, has
    a higher expectation than the allocation maximising it. This is that maximiser (a MILP:
    the eq.-13 model plus cardinality indicators ``z_ik``, ``Σ_k z_ik = 1``, ``Σ_j x_ij = Σ_k k
    z_ik``, cost ``distance_cost · L(k)`` on ``z_ik``). Its realised eq. 4 score on one
    instance can lie above or below that expectation; the family mean of the realised scores
    estimates it. ``milp_value`` is the model's expected value. With ``sets``
    (:func:`task_sets`) the same problem is solved as set packing (value ``v13 −
    distance_cost · L(|S|)`` per task set)."""
    p = params or CeilingParams()
    lengths = lengths if lengths is not None else path_lengths_for(instance, p)
    k_top = len(lengths.mean) - 1
    if sets is not None and len(sets.v13):
        size = np.minimum(sets.size, k_top)
        out = sets.packing(instance, sets.v13 - instance.distance_cost * lengths.mean[size], p)
        if out is not None:
            return out
    mdl, x, y = _allocation_model(instance)
    most = _cardinality_bound(instance)
    for i in range(instance.m):
        z = [mdl.col(-instance.distance_cost * lengths(k)) for k in range(int(most[i]) + 1)]
        mdl.row([(c, 1.0) for c in z], 1.0, 1.0)
        mdl.row([(int(x[i, j]), 1.0) for j in range(instance.n)] + [(c, -float(k)) for k, c in enumerate(z)], 0.0, 0.0)
    values, obj, status, bound = _solve(mdl, p)
    return Allocation(_sets(values, x), obj, status, bound)


# ------------------------------------------------------------------ ordering and scoring
def ordered_routes(instance: Instance, sets: Sequence[Sequence[int]]) -> list[list[int]]:
    """Every robot's tasks in their shortest order (open or closed as the instance says)."""
    routes: list[list[int]] = []
    for i, s in enumerate(sets):
        t = np.asarray(s, dtype=np.intp)
        if len(t) == 0:
            routes.append([])
            continue
        seq = held_karp.shortest_path(
            instance.robot_task_dist[i, t], instance.task_task_dist[np.ix_(t, t)], closed=instance.return_to_start
        )
        routes.append([int(t[q]) for q in seq])
    return routes


def score(instance: Instance, sets: Sequence[Sequence[int]]) -> float:
    """Eq. 4 by the evaluator of ``sets`` in their optimal orders (a capacity violation is an error)."""
    ev = evaluate_indices(instance, ordered_routes(instance, sets))
    if not ev.feasible:
        raise RuntimeError(f"{instance.name}: infeasible allocation: {ev.violations[0].message}")
    return ev.objective


def eq13_value(instance: Instance, sets: Sequence[Sequence[int]]) -> float:
    """The training reward (eq. 13) of an allocation."""
    return float(sum(instance.reward[list(s)].sum() - instance.activation_cost[i] for i, s in enumerate(sets) if s))


@dataclass(frozen=True)
class TaskSets:
    """Every capacity-feasible task set of every robot class with a positive eq.-13 value:
    ``member [c, n]``, ``v13 [c]`` (rewards − activation cost), ``length [c]`` (its shortest
    path, Held–Karp), ``klass [c]`` and the classes (:func:`~mrta_opt.solvers.symmetry.robot_classes`)."""

    member: np.ndarray
    v13: np.ndarray
    length: np.ndarray
    klass: np.ndarray
    classes: list[list[int]]

    @property
    def size(self) -> np.ndarray:
        return self.member.sum(1)

    def packing(
        self, instance: Instance, value: np.ndarray, p: CeilingParams, at_least: float | None = None
    ) -> Allocation | None:
        """max Σ value_c z_c over packings (each task at most once, at most |class| sets per
        class; ``at_least``: and Σ v13_c z_c >= it − 1e-6), on HiGHS
        (:func:`mrta_opt.solvers.milp.packing.packing_model`). None when HiGHS finds no solution."""
        limit = np.array([len(c) for c in self.classes], dtype=float)
        mp = MilpParams(threads=1, mip_rel_gap=p.mip_rel_gap, mip_abs_gap=p.mip_abs_gap)
        h = packing_model(mp, p.seed, value, self.member, self.klass, limit, integer=True)
        if at_least is not None:
            h.addRow(
                at_least - 1e-6, highspy.kHighsInf, len(self.v13), np.arange(len(self.v13), dtype=np.int32), self.v13
            )
        h.setOptionValue("time_limit", float(p.time_limit))
        h.run()
        status = h.modelStatusToString(h.getModelStatus())
        info = h.getInfo()
        if info.primal_solution_status != 2:
            return None
        chosen = np.flatnonzero(np.asarray(h.getSolution().col_value) > 0.5)
        sets: list[tuple[int, ...]] = [() for _ in range(instance.m)]
        free = [list(c) for c in self.classes]
        for col in chosen:
            sets[free[self.klass[col]].pop(0)] = tuple(int(j) for j in np.flatnonzero(self.member[col]))
        return Allocation(tuple(sets), float(info.objective_function_value), status, float(info.mip_dual_bound))


def task_sets(instance: Instance, params: CeilingParams | None = None) -> TaskSets | None:
    """:class:`TaskSets` by :func:`mrta_opt.solvers.route_enum.enumerate_columns` on the
    instance at distance cost 0 (so no set is dropped as dominated; the orders are still the
    shortest); None beyond ``max_states`` states or ``enumeration_time`` seconds."""
    p = params or CeilingParams()
    flat = instance.replace(distance_cost=0.0)
    classes = robot_classes(instance)
    masks, v13, length, klass = [], [], [], []
    budget = p.max_states
    deadline = time.perf_counter() + p.enumeration_time
    try:
        for q, cls in enumerate(classes):
            cols = enumerate_columns(flat, cls[0], budget, deadline)
            budget -= cols.states
            for c in range(len(cols.masks)):
                masks.append(int(cols.masks[c]))
                v13.append(float(cols.value[c]))
                length.append(float(_route_length(instance, cls[0], cols.order(c, instance.n))))
                klass.append(q)
    except TooManyStates:
        return None
    mk = np.array(masks, dtype=np.int64)
    member = ((mk[:, None] >> np.arange(instance.n)) & 1).astype(bool).reshape(len(mk), instance.n)
    return TaskSets(member, np.array(v13), np.array(length), np.array(klass, dtype=np.int64), classes)


def eq13_worst_case(
    instance: Instance, target: float, params: CeilingParams | None = None, sets: TaskSets | None = None
) -> Allocation | None:
    """The eq.-13-optimal allocation of lowest eq. 4 (as :func:`eq13_best_case`, minimising):
    with the best case it brackets every tie-break, HiGHS's included. ``milp_value`` is minus
    its eq. 4."""
    p = params or CeilingParams()
    ts = sets if sets is not None else task_sets(instance, p)
    if ts is None or len(ts.v13) == 0:
        return None
    return ts.packing(instance, -(ts.v13 - instance.distance_cost * ts.length), p, at_least=target)


def eq13_best_case(
    instance: Instance, target: float, params: CeilingParams | None = None, sets: TaskSets | None = None
) -> Allocation | None:
    """The eq.-13-optimal allocation of highest eq. 4 (lexicographic second stage): set packing
    over :func:`task_sets` with their shortest paths, maximising eq. 4 subject to eq. 13 >=
    ``target`` − 1e-6. None when the task sets are too many to enumerate."""
    p = params or CeilingParams()
    ts = sets if sets is not None else task_sets(instance, p)
    if ts is None:
        return None
    if len(ts.v13) == 0:
        return Allocation(tuple(() for _ in range(instance.m)), 0.0, "Optimal", 0.0)
    return ts.packing(instance, ts.v13 - instance.distance_cost * ts.length, p, at_least=target)


def _route_length(instance: Instance, robot: int, route: Sequence[int]) -> float:
    from mrta_opt.evaluator import route_length

    return route_length(instance, robot, route)


# ------------------------------------------------------------------ references
@dataclass(frozen=True)
class Reference:
    kind: str  # the mrta_opt.bench.gaps kind
    optimum: float | None  # a proven optimum, else None
    best_known: float | None  # the best feasible plan stored
    upper: float | None  # the reference value when it is a bound (else the optimum)


def references(store_path: Path) -> dict[str, Reference]:
    """Per instance name the committed reference of a results store (``.gz``: unpacked to a
    temporary file; nothing is computed: ``bounds=False``)."""
    from mrta_opt.bench.gaps import references as refs_of
    from mrta_opt.bench.store import Store

    with tempfile.TemporaryDirectory() as tmp:
        db = Path(tmp) / "store.sqlite"
        if store_path.suffix == ".gz":
            with gzip.open(store_path, "rb") as fh, open(db, "wb") as raw:
                shutil.copyfileobj(fh, raw)
        else:
            shutil.copyfile(store_path, db)
        with Store(db, readonly=True) as store:
            runs = store.runs()
            refs = refs_of(store, runs, bounds=False)
            best: dict[str, float] = {}
            for r in runs:
                if r["kind"] == "static" and r["status"] == "ok" and r["feasible"]:
                    best[r["instance_sha256"]] = max(best.get(r["instance_sha256"], -math.inf), r["objective"])
    out = {}
    for sha, ref in refs.items():
        proven = ref.kind in ("certified", "proven")
        out[ref.name] = Reference(
            ref.kind, ref.value if proven else None, best.get(sha), ref.value if ref.value is not None else None
        )
    return out


# ------------------------------------------------------------------ the family table
COLUMNS = (
    "family",
    "instance",
    "n",
    "m",
    "eq13_reward",
    "eq13_bound",
    "eq13_status",
    "eq13_neutral",
    "eq13_best_case",
    "eq13_worst_case",
    "blind_expected",
    "blind_status",
    "blind",
    "blind_largest_set",
    "k_cap",
    "reference_kind",
    "optimum",
    "best_known",
    "upper_bound",
)


def ceiling_rows(
    family: str, folder: Path, store: Path, p: CeilingParams, echo=lambda s: None
) -> tuple[list[dict[str, Any]], PathLengths]:
    files = sorted(f for f in folder.glob("*.json") if f.name not in ("manifest.json", "best_known.json"))
    insts = [Instance.load(f) for f in files]
    k_max = max(max_tasks(i) for i in insts)
    shapes = {(i.width, i.height, i.return_to_start, i.distance_rounding) for i in insts}
    if len(shapes) != 1:
        raise InputError(str(folder), f"instances on different maps / route rules: {sorted(shapes)}")
    t0 = time.perf_counter()
    lengths = path_lengths_for(insts[0], p, k_max)
    echo(
        f"{family}: L(0..{len(lengths.mean) - 1}) from {p.samples} samples in {time.perf_counter() - t0:.0f} s "
        f"(a robot may hold up to {k_max} tasks)"
    )
    refs = references(store)
    rows = []
    for inst in insts:
        t0 = time.perf_counter()
        ts = task_sets(inst, p)
        a13 = eq13_optimal_allocation(inst, p, ts)
        best = eq13_best_case(inst, a13.milp_value, p, ts) if a13.status == "Optimal" and ts is not None else None
        worst = eq13_worst_case(inst, a13.milp_value, p, ts) if best is not None else None
        blind = best_distance_blind_allocation(inst, lengths, p, ts)
        ref = refs.get(inst.name)
        rows.append(
            {
                "family": family,
                "instance": inst.name,
                "n": inst.n,
                "m": inst.m,
                "eq13_reward": a13.milp_value,
                "eq13_bound": a13.bound,
                "eq13_status": a13.status,
                "eq13_neutral": score(inst, a13.sets),
                "blind_status": blind.status,
                "eq13_best_case": None if best is None else score(inst, best.sets),
                "eq13_worst_case": None if worst is None else score(inst, worst.sets),
                "blind_expected": blind.milp_value,
                "blind": score(inst, blind.sets),
                "blind_largest_set": max(len(x) for x in blind.sets),
                "k_cap": len(lengths.mean) - 1,
                "reference_kind": ref.kind if ref else "none",
                "optimum": ref.optimum if ref else None,
                "best_known": ref.best_known if ref else None,
                "upper_bound": ref.upper if ref else None,
            }
        )
        for tie in (best, worst):
            if tie is not None and not math.isclose(eq13_value(inst, tie.sets), a13.milp_value, abs_tol=1e-5):
                raise RuntimeError(f"{inst.name}: a tie-break stage lost eq.-13 optimality")
        echo(f"  {inst.name}: {rows[-1]} ({time.perf_counter() - t0:.1f} s)")
    return rows, lengths


def _cell(v: Any) -> str:
    if v is None:
        return ""
    return repr(float(v)) if isinstance(v, float) else str(v)


def write_csvs(
    out: Path, rows: Sequence[Mapping[str, Any]], lengths: Mapping[str, PathLengths], p: CeilingParams
) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in COLUMNS])
    write_atomic(out / "ceiling.csv", buf.getvalue())
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("family", "k", "L_mean", "L_se", "samples", "seed", "closed"))
    for fam, L in lengths.items():
        for k in range(len(L.mean)):
            w.writerow((fam, k, repr(float(L.mean[k])), repr(float(L.se[k])), L.samples, p.seed, L.closed))
    write_atomic(out / "ceiling-length.csv", buf.getvalue())


def read_csv(path: Path) -> list[dict[str, Any]]:
    """``ceiling.csv`` (or ``ceiling-length.csv``) rows, numbers as floats, blanks as None; [] if absent."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError:
        return []
    out = []
    for r in csv.DictReader(io.StringIO(text)):
        row: dict[str, Any] = {}
        for k, v in r.items():
            if v == "":
                row[k] = None
            else:
                try:
                    row[k] = float(v)
                except ValueError:
                    row[k] = v
        out.append(row)
    return out


# ------------------------------------------------------------------ summaries for the report
def _reference_of(r: Mapping[str, Any]) -> float | None:
    """The optimum, else the upper bound (the % against it is then a lower bound on the true share)."""
    return r["optimum"] if r.get("optimum") is not None else r.get("upper_bound")


def summary(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per family and quantity: mean, median, mean % of the per-instance reference, t interval."""
    out = []
    for fam in dict.fromkeys(r["family"] for r in rows):
        rs = [r for r in rows if r["family"] == fam]
        proven = sum(r.get("optimum") is not None for r in rs)
        for key, label in (
            ("eq13_neutral", "eq.-13-optimal allocation, optimal order (HiGHS's tie-break)"),
            ("eq13_best_case", "eq.-13-optimal allocation, best eq. 4 among the ties, optimal order"),
            ("eq13_worst_case", "eq.-13-optimal allocation, worst eq. 4 among the ties, optimal order"),
            ("blind", "best distance-blind allocation, optimal order (realised)"),
            ("blind_expected", "best distance-blind allocation: its expected value (the MILP's)"),
            ("best_known", "best known plan (stored runs)"),
            ("optimum", "exact optimum"),
            ("upper_bound", "reference (optimum, else upper bound)"),
        ):
            vals = [r[key] for r in rs if r.get(key) is not None]
            pct = [100.0 * r[key] / _reference_of(r) for r in rs if r.get(key) is not None and _reference_of(r)]
            if not vals:
                continue
            mean = statistics.fmean(vals)
            half = t975(len(vals) - 1) * statistics.stdev(vals) / math.sqrt(len(vals)) if len(vals) > 1 else math.nan
            out.append(
                {
                    "family": fam,
                    "key": key,
                    "label": label,
                    "count": len(vals),
                    "mean": mean,
                    "median": statistics.median(vals),
                    "low": mean - half,
                    "high": mean + half,
                    "pct": statistics.fmean(pct) if pct else None,
                    "proven": proven,
                    "instances": len(rs),
                }
            )
    return out


def markdown(out: Path) -> list[str]:
    """The ceiling section of table2.md from ``out/ceiling.csv`` ([] when it is absent)."""
    rows = read_csv(out / "ceiling.csv")
    if not rows:
        return []
    lengths = read_csv(out / "ceiling-length.csv")
    L = [
        "## The distance-blind ceiling (issue 21)",
        "",
        "Eq. 12–13, the reward the Global Allocation and Individual Selection layers train on, and their inputs "
        "never involve positions; only the Sequence layer orders each robot's tasks spatially. Two ceilings of "
        "such allocations, each with every robot's tasks in their optimal order (Held–Karp; open routes) and "
        "scored by the evaluator (eq. 4): (1) the allocation that maximises eq. 13 exactly (a MILP on HiGHS), "
        "read two ways, as HiGHS returns it (its tie-break knows nothing of positions) and as the best eq. 4 "
        "among all eq.-13-optimal allocations (a second, lexicographic stage that does use positions: an upper "
        "reading); (2) the best distance-blind allocation: positions are independent uniform draws, independent "
        "of demands, rewards, capacities and costs (mrta_opt/generate/paper.py), so no position-blind allocator "
        "has a higher expected eq. 4 than the one maximising Σ (rewards − activation − distance_cost · L(|tasks|)), "
        "L(k) the expected shortest path from a random start through k random tasks on the map "
        "(`paper/ceiling.py`, docstrings). % = mean over instances of value / reference, the "
        "reference being the exact optimum, else the column-generation upper bound (then the % is a lower "
        "bound of the share of the optimum). Rebuild: `python -m paper.ceiling -o reports/paper`.",
        "",
    ]
    fam_lengths: dict[Any, list[dict[str, Any]]] = {}
    for r in lengths:
        fam_lengths.setdefault(r["family"], []).append(r)
    for fam in dict.fromkeys(r["family"] for r in rows):
        s = [x for x in summary(rows) if x["family"] == fam]
        if not s:
            continue
        first = [r for r in rows if r["family"] == fam][0]
        L += [
            f"### `{fam}` (n {int(first['n'])}, m {int(first['m'])}; {s[0]['instances']} instances, "
            f"{s[0]['proven']} with a proven optimum)",
            "",
            "| quantity | instances | mean | 95 % interval (t, instances) | median | % of reference |",
            "|---|---|---|---|---|---|",
        ]
        for x in s:
            pct = "—" if x["pct"] is None else f"{x['pct']:.1f} %"
            L.append(
                f"| {x['label']} | {x['count']} | {x['mean']:.1f} | {x['low']:.1f} … {x['high']:.1f} | "
                f"{x['median']:.1f} | {pct} |"
            )
        fr = [r for r in rows if r["family"] == fam]
        opt13 = sum(r.get("eq13_status") == "Optimal" for r in fr)
        optb = sum(r.get("blind_status") == "Optimal" for r in fr)
        gaps = [
            r["eq13_bound"] - r["eq13_reward"]
            for r in fr
            if r.get("eq13_status") != "Optimal" and r.get("eq13_bound") is not None
        ]
        best_n = sum(r.get("eq13_best_case") is not None for r in fr)
        L += [
            "",
            f"HiGHS proved the eq.-13 optimum on {opt13} of {len(fr)} instances"
            + (
                f" (else its incumbent at the time limit, on average {statistics.fmean(gaps):.2f} below its "
                "eq.-13 bound: near-optimal, not proven)"
                if gaps
                else ""
            )
            + f", the distance-blind model's optimum on {optb} of {len(fr)}; the best case among eq.-13 ties "
            f"was computed on {best_n} of {len(fr)}"
            + (
                " (it needs a proven eq.-13 optimum and every feasible task set per robot enumerated)"
                if best_n < len(fr)
                else ""
            )
            + ".",
        ]
        caps = [
            (float(r["blind_largest_set"]), float(r["k_cap"]))
            for r in fr
            if r.get("k_cap") is not None and r.get("blind_largest_set") is not None
        ]
        if caps:
            largest = max(c[0] for c in caps)
            cap = int(min(c[1] for c in caps))
            L += [
                "",
                f"L(k) is estimated up to k = {cap} (Held–Karp per sample); larger sets would be priced at "
                f"L({cap}), a lower bound (an optimistic model); the distance-blind allocations hold at most "
                f"{int(largest)} tasks per robot"
                + (", so the cap does not bind." if largest <= cap else ", so the cap binds on some.")
                + (
                    ""
                    if optb == len(fr)
                    else " Where HiGHS stopped at its time limit, both MILPs' allocations are incumbents, not proven "
                    "optima: the figures then understate the ceilings (the eq.-13 ones by at most the gap "
                    "above in eq. 13 terms; the distance-blind one by an unknown amount)."
                ),
            ]
        if fam == "paper-table2":
            blind = next((x for x in s if x["key"] == "blind"), None)
            neutral = next((x for x in s if x["key"] == "eq13_neutral"), None)
            if blind and neutral:
                L += [
                    "",
                    f"Against the paper's three-layer total return on Table 2 Env A ({PAPER_TOTAL:g}, the "
                    f"scenario this family is calibrated to): the eq.-13-optimal allocation reaches "
                    f"{100 * neutral['mean'] / PAPER_TOTAL:.1f} %, the best distance-blind allocation "
                    f"{100 * blind['mean'] / PAPER_TOTAL:.1f} % (its 95 % interval {blind['low']:.1f} … "
                    f"{blind['high']:.1f}).",
                ]
        ls = fam_lengths.get(fam, [])
        if ls:
            L += [
                "",
                f"L(k), {int(ls[0]['samples'])} Monte Carlo samples (seed {int(ls[0]['seed'])}), mean ± "
                "standard error: "
                + ", ".join(f"L({int(r['k'])}) = {r['L_mean']:.2f} ± {r['L_se']:.2f}" for r in ls[1:])
                + ".",
            ]
        L.append("")
    return L


def claim_row(out: Path) -> dict[str, Any] | None:
    """The claims.md row "the distance-blind ceiling" from ``out/ceiling.csv`` (None when absent).

    Verdict: the paper's 263.5 on Env A needs allocations chosen from the paper's inputs; the
    best distance-blind allocation's expected eq. 4 bounds every such allocator, and the mean of
    its realised scores over the family's instances estimates it. Refuted when the 95 % t
    interval over instances lies wholly below 263.5, reproduced when wholly above, else
    inconclusive."""
    rows = [r for r in read_csv(out / "ceiling.csv") if r["family"] == "paper-table2"]
    if not rows:
        return None
    s = {x["key"]: x for x in summary(rows)}
    blind, neutral = s.get("blind"), s.get("eq13_neutral")
    ref = s.get("upper_bound")
    if blind is None or neutral is None or ref is None:
        return None
    if blind["high"] < PAPER_TOTAL:
        verdict = "refuted"
    elif blind["low"] > PAPER_TOTAL:
        verdict = "reproduced"
    else:
        verdict = "inconclusive"
    best, worst = s.get("eq13_best_case"), s.get("eq13_worst_case")
    ours = (
        f"paper-table2 ({len(rows)} instances): eq.-13-optimal allocation, optimal order, HiGHS's tie-break "
        f"{neutral['mean']:.1f} ({neutral['pct']:.1f} % of the optimum)"
        + (
            f", over all its ties {worst['mean']:.1f} … {best['mean']:.1f} ({worst['pct']:.1f} … {best['pct']:.1f} %)"
            if best and worst
            else ""
        )
        + f"; best distance-blind allocation {blind['mean']:.1f} ({blind['pct']:.1f} %; 95 % interval "
        f"{blind['low']:.1f} … {blind['high']:.1f}); optimum {ref['mean']:.1f}"
    )
    return {
        "id": "T2.ceiling",
        "figure": "Table 2",
        "experiment": "table2",
        "claim": f"Env A: the distance-blind ceiling (allocations from the paper's inputs can reach {PAPER_TOTAL:g})",
        "paper": f"{PAPER_TOTAL:g} (three-layer, Table 2 Env A)",
        "ours": ours,
        "verdict": verdict,
        "reason": f"95 % t interval over instances of the best distance-blind allocation's eq. 4 "
        f"({blind['low']:.1f} … {blind['high']:.1f}) against {PAPER_TOTAL:g}; no allocator that never "
        "sees positions has a higher expected score on this family (table2.md, ceiling section)",
        "budget": f"computed, no training: ceiling.csv, ceiling-length.csv "
        f"({int(read_csv(out / 'ceiling-length.csv')[0]['samples'])} L(k) samples)",
    }


def run(
    out: Path, p: CeilingParams, families: Sequence[str] | None = None, echo=lambda s: None, root: Path = Path(".")
) -> list[dict]:
    """``ceiling.csv`` / ``ceiling-length.csv`` in ``out`` (instances and stores read under ``root``)."""
    rows: list[dict[str, Any]] = []
    lengths: dict[str, PathLengths] = {}
    for fam, folder, store in FAMILIES:
        if families and fam not in families:
            continue
        r, L = ceiling_rows(fam, root / folder, root / store, p, echo)
        rows += r
        lengths[fam] = L
    out.mkdir(parents=True, exist_ok=True)
    if families:  # a partial run keeps the other families' rows
        done = {r["family"] for r in rows}
        rows = [r for r in read_csv(out / "ceiling.csv") if r["family"] not in done] + rows
        for lr in read_csv(out / "ceiling-length.csv"):
            if lr["family"] not in done:
                kept = lengths.setdefault(
                    lr["family"], PathLengths(np.zeros(0), np.zeros(0), int(lr["samples"]), lr["closed"] == "True")
                )
                lengths[lr["family"]] = PathLengths(
                    np.append(kept.mean, lr["L_mean"]), np.append(kept.se, lr["L_se"]), kept.samples, kept.closed
                )
        order = [f for f, _, _ in FAMILIES]
        rows.sort(key=lambda r: order.index(r["family"]) if r["family"] in order else len(order))
        lengths = dict(sorted(lengths.items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else len(order)))
    write_csvs(out, rows, lengths, p)
    table2_json = out / "table2.json"
    if table2_json.is_file():  # table2.md's generator appends the ceiling section
        from mrta_opt.io import read_json
        from paper.table2 import render

        write_atomic(out / "table2.md", render.markdown(read_json(table2_json), out) + "\n")
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m paper.ceiling", description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", default="reports/paper")
    ap.add_argument("--root", default=".", help="the checkout: instances/ and reports/ are read under it")
    ap.add_argument("--samples", type=int, default=CeilingParams.samples, help="Monte Carlo samples of L(k)")
    ap.add_argument("--seed", type=int, default=CeilingParams.seed)
    ap.add_argument("--time-limit", type=float, default=CeilingParams.time_limit, help="seconds per HiGHS MILP")
    ap.add_argument(
        "--enumeration-time",
        type=float,
        default=CeilingParams.enumeration_time,
        help="seconds for enumerating every robot's feasible task sets (beyond: the x/y model)",
    )
    ap.add_argument(
        "--family",
        default=None,
        help="one of "
        + ", ".join(f for f, _, _ in FAMILIES)
        + " (default: all; a partial run keeps the other families' rows of ceiling.csv)",
    )
    args = ap.parse_args(argv)
    try:
        if args.samples < 2:
            raise InputError("--samples", f"expected an integer >= 2, got {args.samples}")
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise InputError("-o", f"{out} is a file, expected a folder")
        names = [f for f, _, _ in FAMILIES]
        if args.family is not None and args.family not in names:
            raise InputError("--family", f"unknown family {args.family!r} (known: {', '.join(names)})")
        if not args.time_limit > 0:
            raise InputError("--time-limit", f"expected seconds > 0, got {args.time_limit}")
        rows = run(
            out,
            CeilingParams(
                samples=args.samples, seed=args.seed, time_limit=args.time_limit, enumeration_time=args.enumeration_time
            ),
            [args.family] if args.family else None,
            echo=lambda s: print(s, file=sys.stderr, flush=True),
            root=Path(args.root),
        )
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for x in summary(rows):
        pct = "" if x["pct"] is None else f" ({x['pct']:.1f} % of the reference)"
        print(f"{x['family']}: {x['label']}: mean {x['mean']:.1f}, median {x['median']:.1f}{pct}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
