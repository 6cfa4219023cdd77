"""The static problem as the column generation sees it: classes of identical robots and routes.

A column is one route of one class: the ordered tasks a robot of the class visits. Its value
is eq. 4 of that robot (:func:`mrta_opt.evaluator.route_value`, so the instance's distance
rounding and ``return_to_start`` are the evaluator's own). Arcs are numbered over nodes
``0..n-1`` (tasks), ``SOURCE = n`` (the robot's start) and ``SINK = n + 1`` (the end of the
route: the return leg to the start when routes are closed, nothing when they are open).

Fields of the instance that this static model ignores, as the evaluator does: arrival and
release times, service times, speed, horizon and ``max_active_robots`` (a limit on robots
active *at the same time* in an episode, not on robots used by a static plan). A bound of
this model is therefore a bound of the static relaxation of a dynamic scenario. (The
time-aware episode bound adds time back: :mod:`.timing`, with classes split by arrival time,
``classes_of(instance, by_arrival=True)``.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrta_opt.evaluator import CAPACITY_TOL, route_value
from mrta_opt.instance import Instance
from mrta_opt.solvers.symmetry import robot_classes


@dataclass(frozen=True)
class RobotClass:
    """Interchangeable robots (same start, capacity, activation cost): one column family."""

    index: int
    robots: tuple[int, ...]
    capacity: np.ndarray  # [K]
    activation: float
    start_dist: np.ndarray  # [n] leg start -> task (also task -> start)
    fits: np.ndarray  # [n] bool: the task alone fits
    max_tasks: int  # tasks an elementary route can hold (per-resource knapsack count)

    @property
    def count(self) -> int:
        return len(self.robots)


def classes_of(instance: Instance, *, by_arrival: bool = False) -> list[RobotClass]:
    """The robot classes; with ``by_arrival`` robots arriving at different times are in different
    classes (the time-aware bound's routes depend on the arrival)."""
    groups = robot_classes(instance)
    if by_arrival:
        split: list[list[int]] = []
        for g in groups:
            at: dict[float, list[int]] = {}
            for i in g:
                at.setdefault(float(instance.arrival_time[i]), []).append(i)
            split.extend(at.values())
        groups = sorted(split, key=lambda g: g[0])
    out = []
    for q, robots in enumerate(groups):
        i = robots[0]
        cap = instance.capacity[i]
        fits = np.all(instance.demand <= cap + CAPACITY_TOL, axis=1)
        out.append(
            RobotClass(
                q,
                tuple(robots),
                cap,
                float(instance.activation_cost[i]),
                instance.robot_task_dist[i],
                fits,
                _max_tasks(instance.demand[fits], cap),
            )
        )
    return out


def _max_tasks(demand: np.ndarray, cap: np.ndarray) -> int:
    """Most tasks (distinct, each fitting alone) whose summed demand fits ``cap``."""
    best = len(demand)
    for kk in range(demand.shape[1]):
        cum = np.cumsum(np.sort(demand[:, kk]))
        best = min(best, int(np.searchsorted(cum, cap[kk] + CAPACITY_TOL, side="right")))
    return best


@dataclass(frozen=True)
class Route:
    """A column: class ``klass`` visits ``tasks`` in order; ``value`` is its eq. 4 value."""

    klass: int
    tasks: tuple[int, ...]
    value: float

    @property
    def elementary(self) -> bool:
        return len(set(self.tasks)) == len(self.tasks)

    def arcs(self, n: int) -> list[tuple[int, int]]:
        seq = [n, *self.tasks, n + 1]
        return list(zip(seq, seq[1:]))


def make_route(instance: Instance, cls: RobotClass, tasks) -> Route:
    tasks = tuple(int(j) for j in tasks)
    return Route(cls.index, tasks, route_value(instance, cls.robots[0], tasks))


def plan_of(instance: Instance, classes: list[RobotClass], routes: list[Route]) -> list[list[int]]:
    """Index routes (one per robot) of a packing: a class's routes go to its robots in order."""
    plan: list[list[int]] = [[] for _ in range(instance.m)]
    free = {c.index: list(c.robots) for c in classes}
    for r in routes:
        plan[free[r.klass].pop(0)] = list(r.tasks)
    return plan


def class_of_robot(classes: list[RobotClass], m: int) -> np.ndarray:
    out = np.zeros(m, dtype=np.int64)
    for c in classes:
        out[list(c.robots)] = c.index
    return out
