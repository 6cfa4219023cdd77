"""What a policy sees in one allocation round (paper §4, Fig. 2): a read-only snapshot.

A snapshot carries the rules of the scenario (map, distance cost and rounding, speed,
``return_to_start``) and the current state only: the allocable robots, the released tasks
nobody holds, and the busy robots' committed lists. It never carries future arrivals or
releases, so a policy cannot look ahead.

Shapes are small tuples of frozen records; :meth:`Snapshot.leg` computes a leg length with
the instance's rounding rule, so policies and the simulator agree on every distance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from mrta_opt.routes.distance import leg

#: A policy's answer: robot id -> ordered task ids (robots left out get nothing this round).
Allocation = Mapping[str, Sequence[str]]


@dataclass(frozen=True)
class RobotView:
    """An allocable robot: a deployed idle robot (K_i = 1) or one at the head of the standby queue."""

    id: str
    index: int
    position: tuple[float, float]
    #: The robot's start; with ``return_to_start`` its path ends here.
    start: tuple[float, float]
    remaining: tuple[float, ...]
    capacity: tuple[float, ...]
    activation_cost: float
    #: True when the robot already paid its activation cost (it is deployed, idle).
    deployed: bool

    @property
    def standby(self) -> bool:
        return not self.deployed

    def fits(self, demand: Sequence[float], tol: float = 1e-9) -> bool:
        return all(d <= r + tol for d, r in zip(demand, self.remaining))


@dataclass(frozen=True)
class TaskView:
    """A released task nobody holds (S_j = 0, Q_j = 0)."""

    id: str
    index: int
    position: tuple[float, float]
    demand: tuple[float, ...]
    reward: float
    service_time: float


@dataclass(frozen=True)
class BusyView:
    """A robot executing a committed list (K_i = 0); ``tasks`` are those not completed yet."""

    id: str
    index: int
    position: tuple[float, float]
    remaining: tuple[float, ...]
    tasks: tuple[str, ...]


@dataclass(frozen=True)
class RobotState:
    """Any robot as an observer of the episode sees it now (:meth:`Simulator.robot_state`: the
    Gymnasium env's observation, the renderer), not only an allocable one."""

    #: The simulator's robot status code (PENDING, STANDBY, IDLE, BUSY, GONE).
    status: int
    position: tuple[float, float]
    remaining: tuple[float, ...]
    deployed: bool
    #: Task indices still queued, in order.
    queue: tuple[int, ...]


@dataclass(frozen=True)
class Snapshot:
    """The state at the start of allocation round ``round`` (time ``time``)."""

    round: int
    time: float
    robots: tuple[RobotView, ...]
    tasks: tuple[TaskView, ...]
    busy: tuple[BusyView, ...]
    #: Robots waiting in the standby queue beyond the allocable head (count only).
    queued: int
    # rules of the scenario
    resources: tuple[str, ...]
    width: float
    height: float
    distance_cost: float
    distance_rounding: str
    return_to_start: bool
    speed: float
    horizon: float | None
    instance_name: str = ""

    def leg(self, a: Sequence[float], b: Sequence[float]) -> float:
        return leg(a, b, self.distance_rounding)  # the instance's rule (mrta_opt.routes.distance)

    def robot(self, robot_id: str) -> RobotView:
        for r in self.robots:
            if r.id == robot_id:
                return r
        raise KeyError(robot_id)

    def task_positions(self) -> np.ndarray:
        """``[n_open, 2]`` positions of the open tasks, in ``tasks`` order."""
        return np.array([t.position for t in self.tasks], dtype=float).reshape(-1, 2)
