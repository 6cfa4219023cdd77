"""The one evaluator: feasibility (eq. 1–3) and the objective of paper eq. 4.

Every objective the toolkit reports — a solver's, the simulator's check of a static plan,
the runner's stored value — is computed here. Internally routes are index lists
(``routes[i]`` = task indices of robot ``i`` in visiting order); :func:`evaluate` takes the
id form used in files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from mrta_opt.instance import Instance
from mrta_opt.distance import paired_legs
from mrta_opt.tolerances import CAPACITY_TOL

IndexRoutes = Sequence[Sequence[int]]


@dataclass(frozen=True)
class Violation:
    """One reason a plan is infeasible."""

    kind: str  # "unknown_robot" | "unknown_task" | "duplicate_task" | "capacity"
    message: str
    robot: str | None = None
    task: str | None = None
    resource: str | None = None
    excess: float | None = None


@dataclass(frozen=True)
class RobotBreakdown:
    robot: str
    tasks: tuple[str, ...]
    reward: float
    activation_cost: float
    distance: float
    distance_cost: float
    load: tuple[float, ...]

    @property
    def value(self) -> float:
        return self.reward - self.activation_cost - self.distance_cost


@dataclass(frozen=True)
class Evaluation:
    objective: float
    reward: float
    activation_cost: float
    distance_cost: float
    distance: float
    tasks_served: int
    robots_used: int
    violations: tuple[Violation, ...] = ()
    per_robot: tuple[RobotBreakdown, ...] = field(default=(), repr=False)

    @property
    def feasible(self) -> bool:
        return not self.violations

    def to_dict(self) -> dict:
        return {
            "objective": self.objective,
            "reward": self.reward,
            "activation_cost": self.activation_cost,
            "distance_cost": self.distance_cost,
            "distance": self.distance,
            "tasks_served": self.tasks_served,
            "robots_used": self.robots_used,
            "feasible": self.feasible,
            "violations": [{k: v for k, v in vars(x).items() if v is not None} for x in self.violations],
            "per_robot": [
                {
                    "robot": r.robot,
                    "tasks": list(r.tasks),
                    "reward": r.reward,
                    "activation_cost": r.activation_cost,
                    "distance": r.distance,
                    "distance_cost": r.distance_cost,
                    "value": r.value,
                    "load": list(r.load),
                }
                for r in self.per_robot
            ],
        }


def route_length(instance: Instance, robot: int, tasks: Sequence[int]) -> float:
    """Path length of robot ``robot`` visiting ``tasks`` in order (closed if return_to_start)."""
    if len(tasks) == 0:
        return 0.0
    t = np.asarray(tasks, dtype=np.intp)
    length = instance.robot_task_dist[robot, t[0]] + _task_legs(instance, t).sum()
    if instance.return_to_start:
        length += instance.robot_task_dist[robot, t[-1]]
    return float(length)


def _task_legs(instance: Instance, t: np.ndarray) -> np.ndarray:
    """The legs between consecutive tasks of ``t``: from the instance's ``[n, n]`` table when
    it exists, else computed for these pairs alone (the same values bit for bit), so scoring a
    plan of a 10 000-task instance does not build an 800 MB table."""
    if "task_task_dist" in vars(instance):
        return instance.task_task_dist[t[:-1], t[1:]]
    return paired_legs(instance.task_pos[t[:-1]], instance.task_pos[t[1:]], instance.distance_rounding)


def route_value(instance: Instance, robot: int, tasks: Sequence[int]) -> float:
    """Contribution R_i of one robot (eq. 4); 0 for an empty route."""
    if len(tasks) == 0:
        return 0.0
    t = np.asarray(tasks, dtype=np.intp)
    return float(
        instance.reward[t].sum()
        - instance.activation_cost[robot]
        - instance.distance_cost * route_length(instance, robot, tasks)
    )


def objective(instance: Instance, routes: IndexRoutes) -> float:
    """Eq. 4 for index routes, without feasibility checks (hot path for search)."""
    return float(sum(route_value(instance, i, r) for i, r in enumerate(routes) if len(r)))


def fits(instance: Instance, robot: int, tasks: Sequence[int]) -> bool:
    """Whether the summed demand of ``tasks`` fits robot ``robot`` in every resource."""
    if len(tasks) == 0:
        return True
    load = instance.demand[np.asarray(tasks, dtype=np.intp)].sum(0)
    return bool(np.all(load <= instance.capacity[robot] + CAPACITY_TOL))


def evaluate_indices(instance: Instance, routes: IndexRoutes) -> Evaluation:
    """Evaluate index routes (one list per robot, ``len(routes) == m`` or fewer)."""
    named = {instance.robot_ids[i]: [instance.task_ids[j] for j in r] for i, r in enumerate(routes)}
    return evaluate(instance, named)


def evaluate(instance: Instance, routes: Mapping[str, Sequence[str]]) -> Evaluation:
    """Feasibility and eq. 4 for a plan given by ids; every violation is listed."""
    violations: list[Violation] = []
    seen: dict[str, str] = {}
    per_robot: list[RobotBreakdown] = []
    for rid, tids in routes.items():
        if rid not in instance.robot_indices:
            violations.append(Violation("unknown_robot", f"routes.{rid}: unknown robot id", robot=rid))
            continue
        i = instance.robot_index(rid)
        idx: list[int] = []
        for pos, tid in enumerate(tids):
            if tid not in instance.task_indices:
                violations.append(
                    Violation("unknown_task", f"routes.{rid}[{pos}]: unknown task id {tid!r}", robot=rid, task=tid)
                )
                continue
            if tid in seen:
                violations.append(
                    Violation(
                        "duplicate_task",
                        f"routes.{rid}[{pos}]: task {tid!r} already served by {seen[tid]}",
                        robot=rid,
                        task=tid,
                    )
                )
            seen.setdefault(tid, rid)
            idx.append(instance.task_index(tid))
        if not idx:
            continue
        load = instance.demand[idx].sum(0)
        for kk in np.flatnonzero(load > instance.capacity[i] + CAPACITY_TOL):
            excess = float(load[kk] - instance.capacity[i, kk])
            violations.append(
                Violation(
                    "capacity",
                    f"routes.{rid}: capacity of resource {instance.resources[kk]!r} exceeded by "
                    f"{excess:g} ({load[kk]:g} > {instance.capacity[i, kk]:g})",
                    robot=rid,
                    resource=instance.resources[kk],
                    excess=excess,
                )
            )
        dist = route_length(instance, i, idx)
        per_robot.append(
            RobotBreakdown(
                robot=rid,
                tasks=tuple(instance.task_ids[j] for j in idx),
                reward=float(instance.reward[idx].sum()),
                activation_cost=float(instance.activation_cost[i]),
                distance=dist,
                distance_cost=float(instance.distance_cost * dist),
                load=tuple(float(x) for x in load),
            )
        )
    reward = sum(r.reward for r in per_robot)
    act = sum(r.activation_cost for r in per_robot)
    dcost = sum(r.distance_cost for r in per_robot)
    return Evaluation(
        objective=float(reward - act - dcost),
        reward=float(reward),
        activation_cost=float(act),
        distance_cost=float(dcost),
        distance=float(sum(r.distance for r in per_robot)),
        tasks_served=sum(len(r.tasks) for r in per_robot),
        robots_used=len(per_robot),
        violations=tuple(violations),
        per_robot=tuple(per_robot),
    )
