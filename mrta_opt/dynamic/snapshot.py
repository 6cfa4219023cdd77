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

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Mapping, NamedTuple, Sequence

import numpy as np

from mrta_opt.distance import leg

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
    """The open tasks of a snapshot as read-only arrays, task r being ``snapshot.tasks[r]``."""

    #: ``[n_open]`` the tasks' indices in the instance (``TaskView.index``).
    indices: np.ndarray
    #: ``[2 + K + 1, n_open]``: x, y, the K demands and the reward, one row each. C-contiguous,
    #: so reductions over the coordinates or the resources run along the tasks (numpy is slow
    #: reducing a short last axis).
    columns: np.ndarray

    @property
    def position(self) -> np.ndarray:
        """``[n_open, 2]``."""
        return self.columns[:2].T

    @property
    def demand(self) -> np.ndarray:
        """``[n_open, K]``."""
        return self.columns[2:-1].T

    @property
    def reward(self) -> np.ndarray:
        """``[n_open]``."""
        return self.columns[-1]

    @classmethod
    def of(cls, tasks: Sequence[TaskView], k: int) -> TaskArrays:
        """Built from the records (a snapshot made by hand)."""
        cols = np.zeros((2 + k + 1, len(tasks)))
        if tasks:
            cols[:2] = np.array([t.position for t in tasks], float).T
            cols[2:-1] = np.array([t.demand for t in tasks], float).reshape(len(tasks), k).T
            cols[-1] = [t.reward for t in tasks]
        return cls(_frozen(np.array([t.index for t in tasks], np.intp)), _frozen(cols))


class SnapshotSource:
    """What a simulator's snapshot reads its lazy parts from (:attr:`Snapshot.source`): the
    instance's task table with the round's open tasks, gathered into :class:`TaskArrays` on the
    first :meth:`Snapshot.task_arrays`, and the busy robots' state at the round, made into
    :class:`BusyView` records on the first read of :attr:`Snapshot.busy` (most policies never
    look at the busy robots, and their views cost more than the rest of a round's).

    ``table`` is ``[2 + K + 1, n]``: the tasks' x, y, demands and reward as rows, so one gather
    gives every column of the open tasks, each contiguous (``position.T`` and ``demand.T`` are
    C-contiguous: reductions over the coordinates or the resources run along the tasks).
    ``busy`` holds ``(time, rows, places)``: per busy robot ``(id, index, node, leg, remaining,
    task ids)`` as the simulator keeps them, and ``places = (robot starts, task positions)``.
    """

    __slots__ = ("table", "tasks", "open", "busy", "_arrays")

    def __init__(
        self,
        table: np.ndarray,
        tasks: tuple[TaskView, ...],
        open_: tuple[int, ...],
        busy: tuple[float, list, tuple] | None = None,
    ):
        self.table = table
        #: The snapshot's ``tasks`` (a snapshot with other tasks reads its records instead).
        self.tasks = tasks
        self.open = open_
        self.busy = busy
        self._arrays: TaskArrays | None = None

    @staticmethod
    def table_of(position: np.ndarray, demand: np.ndarray, reward: np.ndarray) -> np.ndarray:
        """The ``table`` of an instance's tasks."""
        return _frozen(
            np.vstack([np.asarray(position, float).T, np.asarray(demand, float).T, np.asarray(reward, float)[None]])
        )

    def arrays(self) -> TaskArrays:
        if self._arrays is None:
            index = _frozen(np.fromiter(self.open, np.intp, len(self.open)))
            self._arrays = TaskArrays(index, _frozen(self.table.take(index, axis=1)))
        return self._arrays

    def busy_views(self) -> tuple[BusyView, ...]:
        assert self.busy is not None
        now, rows, (robot_xy, task_xy) = self.busy
        views = []
        for rid, i, node, way, remaining, tasks in rows:
            here = robot_xy[i] if node < 0 else task_xy[node]
            if way is not None and now < way[1]:  # on its way: where along the leg
                t0, t1, frm = way
                a = robot_xy[i] if frm < 0 else task_xy[frm]
                f = (now - t0) / (t1 - t0)
                here = (a[0] + f * (here[0] - a[0]), a[1] + f * (here[1] - a[1]))
            views.append(
                record(BusyView, {"id": rid, "index": i, "position": here, "remaining": remaining, "tasks": tasks})
            )
        return tuple(views)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _plain_record(cls) -> bool:
    """A frozen dataclass whose instances are just their field dict (no slots, no
    ``__post_init__``, every field an ``__init__`` argument)."""
    return not (
        hasattr(cls, "__slots__") or hasattr(cls, "__post_init__") or not all(f.init for f in dataclasses.fields(cls))
    )


def record(cls, values: dict[str, Any]):
    """``cls(**values)`` for the view records, about three times faster: a frozen
    dataclass's generated ``__init__`` sets each field through ``object.__setattr__``, and
    building the round's views that way was the simulator's largest per-round cost. The
    records are the same (equal, same hash and repr, still frozen); ``values`` holds every
    field (a simulator's :class:`Snapshot` may leave out ``busy``: see :class:`SnapshotSource`)."""
    obj = _new_object(cls)
    _set_attribute(obj, "__dict__", values)
    return obj


_new_object, _set_attribute = object.__new__, object.__setattr__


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

    if not TYPE_CHECKING:  # (hidden from mypy, which would take every attribute as existing)

        def __getattr__(self, name: str) -> Any:
            # only reached for an attribute missing from the instance: a simulator's snapshot
            # makes its busy views on their first read
            src = self.__dict__.get("source")
            if name == "busy" and src is not None and src.busy is not None:
                busy = src.busy_views()
                _set_attribute(self, "busy", busy)
                return busy
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def leg(self, a: Sequence[float], b: Sequence[float]) -> float:
        return leg(a, b, self.distance_rounding)  # the instance's rule (mrta_opt.distance)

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


if not all(map(_plain_record, (RobotView, TaskView, BusyView, Snapshot))):

    def record(cls, values: dict[str, Any]):  # noqa: F811 (a record changed shape: the plain constructor)
        if cls is Snapshot and "busy" not in values:
            values = {**values, "busy": values["source"].busy_views()}
        return cls(**values)
