"""What a policy sees in one allocation round (paper §4, Fig. 2): a read-only snapshot.

A snapshot carries the rules of the scenario (map, distance cost and rounding, speed,
``return_to_start``) and the current state only: the allocable robots, the released tasks
nobody holds, and the busy robots' committed lists. It never carries future arrivals or
releases, so a policy cannot look ahead.

Shapes are small tuples of frozen records; :meth:`Snapshot.leg` computes a leg length with
the instance's rounding rule, so policies and the simulator agree on every distance.
:meth:`Snapshot.task_arrays` gives the open tasks as arrays (row r is ``tasks[r]``); a
simulator's snapshot gathers them from the instance's task table by index, once, instead of
from the records.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, NamedTuple, Sequence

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


class TaskArrays(NamedTuple):
    """The open tasks of a snapshot as read-only arrays, row r describing ``snapshot.tasks[r]``."""

    #: ``[n_open]`` the tasks' indices in the instance (``TaskView.index``).
    indices: np.ndarray
    #: ``[n_open, 2]``.
    position: np.ndarray
    #: ``[n_open, K]``.
    demand: np.ndarray
    #: ``[n_open]``.
    reward: np.ndarray

    @classmethod
    def of(cls, tasks: Sequence[TaskView], k: int) -> TaskArrays:
        """Built from the records (a snapshot made by hand)."""
        return cls(indices=_frozen(np.array([t.index for t in tasks], np.intp)),
                   position=_frozen(np.array([t.position for t in tasks], float).reshape(-1, 2)),
                   demand=_frozen(np.array([t.demand for t in tasks], float).reshape(len(tasks), -1)
                                  if tasks else np.zeros((0, k))),
                   reward=_frozen(np.array([t.reward for t in tasks], float)))


class TaskTable:
    """An instance's task arrays and one round's open-task indices: the simulator's
    :attr:`Snapshot.source`, gathering :class:`TaskArrays` on first use.

    ``table`` is ``[2 + K + 1, n]``: the tasks' x, y, demands and reward as rows, so one
    gather gives every column of the open tasks, each contiguous (``position.T`` and
    ``demand.T`` are C-contiguous: reductions over the coordinates or the resources run
    along the tasks).
    """

    __slots__ = ("table", "tasks", "open", "_arrays")

    def __init__(self, table: np.ndarray, tasks: tuple[TaskView, ...], open_: tuple[int, ...]):
        self.table = table
        #: The snapshot's ``tasks`` (a snapshot with other tasks reads its records instead).
        self.tasks = tasks
        self.open = open_
        self._arrays: TaskArrays | None = None

    @staticmethod
    def of(position: np.ndarray, demand: np.ndarray, reward: np.ndarray) -> np.ndarray:
        """The ``table`` of an instance's tasks."""
        return _frozen(np.vstack([np.asarray(position, float).T, np.asarray(demand, float).T,
                                  np.asarray(reward, float)[None]]))

    def arrays(self) -> TaskArrays:
        if self._arrays is None:
            index = _frozen(np.fromiter(self.open, np.intp, len(self.open)))
            cols = _frozen(self.table.take(index, axis=1))
            self._arrays = TaskArrays(index, cols[:2].T, cols[2:-1].T, cols[-1])
        return self._arrays


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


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
    #: Where :meth:`task_arrays` gathers from (set by the simulator); not part of the snapshot's
    #: value (left out of equality, hash and repr).
    source: Any = field(default=None, compare=False, repr=False)

    def leg(self, a: Sequence[float], b: Sequence[float]) -> float:
        return leg(a, b, self.distance_rounding)  # the instance's rule (mrta_opt.routes.distance)

    def robot(self, robot_id: str) -> RobotView:
        for r in self.robots:
            if r.id == robot_id:
                return r
        raise KeyError(robot_id)

    def task_positions(self) -> np.ndarray:
        """``[n_open, 2]`` positions of the open tasks, in ``tasks`` order (a fresh array)."""
        return self.task_arrays().position.copy()

    def task_arrays(self) -> TaskArrays:
        """The open tasks as read-only arrays (row r is ``tasks[r]``); a simulator's snapshot
        gathers them once and returns the same arrays on every call."""
        src = self.source
        if src is not None and src.tasks is self.tasks:
            return src.arrays()
        return TaskArrays.of(self.tasks, len(self.resources))
