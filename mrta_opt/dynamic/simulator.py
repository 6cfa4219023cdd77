"""Event-driven simulator of dynamic episodes (paper §3–4, Fig. 2; DESIGN.md "Dynamic episodes").

Semantics (every choice the paper leaves open is fixed here):

- **Time** is continuous; events sit in a heap ordered by (time, insertion order). All events
  at one time are processed before an allocation round is held at that time.
- **Robots** arrive at ``arrival_time`` into a FIFO standby queue (ties by index). With
  ``max_active_robots = M`` at most M robots are *active* (deployed and not gone); only the
  first ``M - active`` queued robots are allocable (the queue's head), all of them when M is
  None. A standby robot given a non-empty list is *deployed* and pays its activation cost
  once. A deployed robot executing a list is *busy* (K_i = 0) and cannot be re-allocated.
- **Tasks** are released at ``release_time``; only released tasks nobody holds (S_j = 0) are
  offered to the policy.
- **Motion**: straight lines at ``speed``. Leg lengths are the instance's legs (Euclidean,
  TSPLIB-rounded when ``distance_rounding == "nint"``) and travel time = leg / speed. A leg's
  distance is charged when the robot *departs* (so a robot still travelling at the horizon
  has paid for its whole current leg and counts as being at its destination).
- **Service**: on arrival the task takes ``service_time``; at its end the reward is earned
  and the demand consumed. With ``noise_std > 0`` the actual consumption per resource is
  ``demand * max(0, 1 + N(0, noise_std))`` (rng from the seed); off by default.
- **Exhaustion** (paper eq. 3 exit rule): before departing for its next task a robot checks
  the task's nominal demand against its remaining resources; if it does not fit (or, with
  noise, the actual consumption exceeds what is left), the robot is *exhausted*: its
  remaining resources are set to zero, it leaves, and its unexecuted tasks return to the
  pool (Q_j = 0 ⇒ S_j = 0). Without noise this only happens to over-full lists.
- **Finishing**: a robot that completes its list becomes allocable again (K_i: 0 → 1) if
  some not-yet-done, unheld task (released or not) still fits its remaining resources;
  otherwise it *retires* (leaves, freeing its active slot; it can never act again). A
  standby robot that no unfinished task (held ones included) fits is dropped from the queue.
- **Rounds** are held at t = 0 and after any trigger — robot arrival, task release, a robot
  becoming allocable again, an exhaustion, a departure that frees an active slot while
  robots wait — provided some robot is allocable and some task is open. No round is held
  at or after the horizon.
- **Return to start**: with ``return_to_start`` a robot's path is closed: the leg from its
  last position back to its start is charged when it leaves (retires or is exhausted) or at
  the episode's end. Idle robots wait where they finished, so each robot's concatenated
  lists cost exactly what the evaluator charges the static closed route.
- **End** (``end_reason``): ``all_tasks_done``; ``no_robots`` (every robot has left or was
  dropped); ``no_progress`` (no pending event, no busy robot, and the last round gave no
  work: nothing can change any more); ``horizon``.
- **Return** (eq. 4 over the episode) = rewards − activation costs − distance_cost ×
  distance travelled. Because every robot's completed tasks form a feasible static route
  from its start whose cost is at most what the robot was charged, the static optimum of
  the instance with arrival times ignored bounds the return of every policy (noise off;
  with ``nint`` rounding the triangle inequality can fail by rounding, so the argument is
  exact only for ``"none"``).
"""

from __future__ import annotations

import heapq
import math
import time
from bisect import bisect_left, insort
from operator import itemgetter, le
from typing import Any, Mapping, Sequence

import numpy as np

from mrta_opt.dynamic.record import EpisodeRecord
from mrta_opt.dynamic.snapshot import Allocation, RobotState, RobotView, Snapshot, SnapshotSource, TaskView
from mrta_opt.dynamic.snapshot import record as _record
from mrta_opt import fields
from mrta_opt.errors import InputError
from mrta_opt.evaluator import CAPACITY_TOL
from mrta_opt.instance import Instance

# robot status
PENDING, STANDBY, IDLE, BUSY, GONE = range(5)
# task status
UNRELEASED, OPEN, HELD, DONE = range(4)
_all = np.logical_and.reduce  # ndarray.all without its Python-level wrapper
# event kinds (heap payloads)
_ROBOT_ARRIVAL, _TASK_RELEASE, _ARRIVE, _COMPLETE = range(4)


class AllocationError(InputError):
    """A policy's allocation names a robot or task it may not (the round is not applied)."""


class Simulator:
    """One episode on ``instance``. Drive it with :meth:`reset` then :meth:`step` per round.

    ``reset()`` returns the first round's :class:`Snapshot` (or None if the episode ends
    before any round); ``step(allocation)`` applies a policy's answer and runs to the next
    round. :attr:`events` is the JSON-ready event log; :meth:`metrics` the running totals.
    """

    def __init__(self, instance: Instance, *, seed: int = 0, noise_std: float = 0.0):
        if not (math.isfinite(noise_std) and noise_std >= 0):
            raise InputError("noise_std", f"expected a finite number >= 0, got {noise_std}")
        self.instance = instance
        self.seed = fields.seed(seed)
        self.noise_std = float(noise_std)
        # leg lengths are read one at a time, at departures: no n x n list per episode
        self._rt = instance.robot_task_dist
        self._tt = instance.task_task_dist
        self._demand = instance.demand.tolist()
        self._reward = instance.reward.tolist()
        self._service = instance.service_time.tolist()
        self._robot_xy = [tuple(p) for p in instance.robot_pos.tolist()]
        self._task_xy_ = [tuple(p) for p in instance.task_pos.tolist()]
        self._capacity = [tuple(c) for c in instance.capacity.tolist()]
        self._activation = instance.activation_cost.tolist()
        # the scenario's rules, the same in every snapshot
        self._rules = {
            "resources": instance.resources,
            "width": instance.width,
            "height": instance.height,
            "distance_cost": instance.distance_cost,
            "distance_rounding": instance.distance_rounding,
            "return_to_start": instance.return_to_start,
            "speed": instance.speed,
            "horizon": instance.horizon,
            "instance_name": instance.name,
        }
        # task views never change: build them once
        self._task_views = tuple(
            _record(
                TaskView,
                {
                    "id": tid,
                    "index": j,
                    "position": self._task_xy_[j],
                    "demand": tuple(self._demand[j]),
                    "reward": self._reward[j],
                    "service_time": self._service[j],
                },
            )
            for j, tid in enumerate(instance.task_ids)
        )
        # ... and their arrays, which each snapshot's task_arrays() gathers from by index
        self._task_table = SnapshotSource.table_of(instance.task_pos, instance.demand, instance.reward)
        self._places = (self._robot_xy, self._task_xy_)
        self.reset_state()

    # ------------------------------------------------------------------ state
    def reset_state(self) -> None:
        inst = self.instance
        m, n = inst.m, inst.n
        self.rng = np.random.default_rng(self.seed)
        self.time = 0.0
        self.r_status = [PENDING] * m
        self._idle: set[int] = set()  # robots whose r_status is IDLE
        self._busy: list[int] = []  # ... and BUSY, ascending
        self._robot_views: list[RobotView | None] = [None] * m  # see _robot_view
        self.r_node = [-1] * m  # -1 = at its start, else the task index it is at / heading to
        self.r_remaining = [list(map(float, c)) for c in inst.capacity.tolist()]
        self.r_queue: list[list[int]] = [[] for _ in range(m)]
        # the views' tuples and the fit limits (remaining + CAPACITY_TOL), rebuilt only when
        # r_remaining[i] / r_queue[i] change
        self._remaining_t = [tuple(r) for r in self.r_remaining]
        self._limit = [[x + CAPACITY_TOL for x in r] for r in self.r_remaining]
        self._queue_ids: list[tuple[str, ...]] = [()] * m
        self.r_deployed = [False] * m
        self.r_returned = [False] * m
        self.r_leg: list[tuple[float, float, int] | None] = [None] * m  # (depart t, arrive t, from node)
        # per busy robot, what a snapshot keeps of it (id, index, node, leg, remaining, queued
        # task ids): set at each departure and arrival, the only changes while it is busy
        self._busy_rows: list[tuple | None] = [None] * m
        # task status as a plain list (read it as an array through :attr:`t_status`), and the
        # open tasks (released, unheld) in ascending order, kept in step with every change
        self._ts = [UNRELEASED] * n
        self._open: list[int] = []
        # ... and as the last row of the fit scans' table (_useful): [K demands + status, n]
        self._scan = np.vstack([np.asarray(inst.demand, float).T, np.full((1, n), float(UNRELEASED))])
        self._ts_array = self._scan[-1]
        # per robot, the last task found to fit it (-1: none yet)
        self._witness = [-1] * m
        self.t_holder = [-1] * n
        self.standby: list[int] = []
        self.active = 0
        self.gone = 0
        self.reward = 0.0
        self.activation = 0.0
        self.distance = 0.0
        self.tasks_done = 0
        self.robots_deployed = 0
        self.rounds = 0
        self.latencies: list[float] = []
        self.events: list[dict[str, Any]] = []
        self.ended = False
        self.end_reason: str | None = None
        self._heap: list[tuple[float, int, int, int]] = []
        self._seq = 0
        self._pending_round = False
        self._snapshot: Snapshot | None = None
        # the initial events, heapified at once (pops follow the (time, seq) order all the same)
        heap = self._heap
        heap.extend((float(t), i, _ROBOT_ARRIVAL, i) for i, t in enumerate(inst.arrival_time.tolist()))
        heap.extend((float(t), m + j, _TASK_RELEASE, j) for j, t in enumerate(inst.release_time.tolist()))
        heapq.heapify(heap)
        self._seq = m + n

    def reset(self) -> Snapshot | None:
        self.reset_state()
        return self._advance()

    @property
    def t_status(self) -> np.ndarray:
        """Status of every task (UNRELEASED, OPEN, HELD, DONE) as a fresh int8 array."""
        return self._ts_array.astype(np.int8)

    @property
    def episode_return(self) -> float:
        return self.reward - self.activation - self.instance.distance_cost * self.distance

    def metrics(self) -> dict[str, Any]:
        return {
            "return": self.episode_return,
            "reward": self.reward,
            "activation_cost": self.activation,
            "distance_cost": self.instance.distance_cost * self.distance,
            "distance": self.distance,
            "tasks_completed": self.tasks_done,
            "robots_deployed": self.robots_deployed,
            "rounds": self.rounds,
        }

    def record(self, policy: str = "") -> EpisodeRecord:
        """The :class:`~mrta_opt.dynamic.record.EpisodeRecord` of the (ended) episode."""
        m = self.metrics()
        return EpisodeRecord(
            instance=self.instance.name,
            policy=policy,
            seed=self.seed,
            noise_std=self.noise_std,
            return_=m["return"],
            reward=m["reward"],
            activation_cost=m["activation_cost"],
            distance_cost=m["distance_cost"],
            distance=m["distance"],
            tasks_completed=m["tasks_completed"],
            tasks_total=self.instance.n,
            robots_deployed=m["robots_deployed"],
            robots_total=self.instance.m,
            rounds=m["rounds"],
            end_reason=self.end_reason or "running",
            end_time=self.time,
            latencies=tuple(self.latencies),
            events=tuple(self.events),
        )

    # ------------------------------------------------------------------- loop
    def step(self, allocation: Allocation, *, latency_s: float | None = None) -> Snapshot | None:
        """Apply ``allocation`` to the current round and run until the next round (or the end)."""
        if self.ended or self._snapshot is None:
            raise InputError("step", "the episode has ended (call reset())")
        plan = self._validate(self._snapshot, allocation)
        if latency_s is not None:
            self.latencies.append(float(latency_s))
            self.events[self._round_event]["latency_s"] = float(latency_s)
        self._snapshot = None
        for i, tasks in plan:
            self._assign(i, tasks)
        return self._advance()

    def _advance(self) -> Snapshot | None:
        inst = self.instance
        heap, pop, horizon, n, m = self._heap, heapq.heappop, inst.horizon, inst.n, inst.m
        while True:
            if self._pending_round:
                self._pending_round = False
                snap = self._make_snapshot()
                if snap is not None:
                    self._snapshot = snap
                    return snap
            if self.tasks_done == n:
                return self._end("all_tasks_done")
            if self.gone == m:
                return self._end("no_robots")
            if not heap:
                return self._end("no_progress")
            t = heap[0][0]
            if horizon is not None and t > horizon:
                self.time = float(horizon)
                return self._end("horizon")
            self.time = t
            while heap and heap[0][0] == t:
                _, _, kind, x = pop(heap)
                if kind == _ARRIVE:
                    self._on_arrive(x)
                elif kind == _COMPLETE:
                    self._on_complete(x)
                elif kind == _ROBOT_ARRIVAL:
                    self.r_status[x] = STANDBY
                    self.standby.append(x)
                    self.events.append({"time": t, "type": "robot_arrival", "robot": inst.robot_ids[x]})
                    self._pending_round = True
                else:
                    self._ts[x] = OPEN
                    self._ts_array[x] = OPEN
                    insort(self._open, x)
                    self.events.append({"time": t, "type": "task_release", "task": inst.task_ids[x]})
                    self._pending_round = True

    def _end(self, reason: str) -> None:
        inst = self.instance
        if inst.return_to_start:
            for i in range(inst.m):
                if self.r_deployed[i] and not self.r_returned[i]:
                    self._return_home(i)
        self.ended = True
        self.end_reason = reason
        self._snapshot = None
        self._log("end", reason=reason, **{"return": self.episode_return})
        return None

    # -------------------------------------------------------------- helpers
    def _push(self, t: float, kind: int, x: int) -> None:
        heapq.heappush(self._heap, (float(t), self._seq, kind, x))
        self._seq += 1

    def _log(self, type_: str, **fields: Any) -> None:
        # (the most frequent events are appended inline, in the same shape)
        self.events.append({"time": self.time, "type": type_, **fields})

    def _fits(self, i: int, j: int) -> bool:
        return all(map(le, self._demand[j], self._limit[i]))

    def _useful(self, robots: Sequence[int], *, held: bool = False) -> list[bool]:
        """Whether some task not done and not held (or, with ``held``, merely not done;
        released or not) fits each robot."""
        useless = self._useless(robots, HELD if held else OPEN)
        return [i not in useless for i in robots]

    def _useless(self, robots: Sequence[int], top: int) -> list[int]:
        """The robots that no task of status ``top`` or below (OPEN: not done, not held; HELD:
        not done) fits, in order.

        Each robot keeps a witness, the last task found to fit it, tried first (it usually
        still answers: a robot's resources change only while it is busy, and then its witness
        is checked again). Otherwise one array scan over all tasks (demands and statuses)
        finds the first that does, the new witness.
        """
        ts, witness, limits = self._ts, self._witness, self._limit
        out = []
        for i in robots:
            w = witness[i]
            if w >= 0 and ts[w] <= top:  # (a witness always fits: see _recheck_witness)
                continue
            ok = _all(self._scan <= np.array([*limits[i], top], float)[:, None], axis=0)
            j = int(ok.argmax())
            if ok[j]:
                witness[i] = j
            else:
                out.append(i)
        return out

    def _recheck_witness(self, i: int) -> None:
        """Robot i's resources shrank: keep its witness only if the task still fits."""
        w = self._witness[i]
        if w >= 0 and not all(map(le, self._demand[w], self._limit[i])):
            self._witness[i] = -1

    def _xy(self, i: int, node: int) -> tuple[float, float]:
        return self._robot_xy[i] if node < 0 else self._task_xy_[node]

    def robot_state(self, i: int) -> RobotState:
        """Robot ``i`` now, read-only: status, position (along its current leg), remaining
        resources, whether it has deployed, its queued tasks."""
        return RobotState(
            status=self.r_status[i],
            position=self._position(i),
            remaining=tuple(self.r_remaining[i]),
            deployed=bool(self.r_deployed[i]),
            queue=tuple(self.r_queue[i]),
        )

    def _position(self, i: int) -> tuple[float, float]:
        leg = self.r_leg[i]
        here = self._xy(i, self.r_node[i])
        if leg is None or self.time >= leg[1]:
            return here
        t0, t1, frm = leg
        a = self._xy(i, frm)
        f = (self.time - t0) / (t1 - t0)
        return (a[0] + f * (here[0] - a[0]), a[1] + f * (here[1] - a[1]))

    # ------------------------------------------------------------- rounds
    def _make_snapshot(self) -> Snapshot | None:
        inst = self.instance
        now = self.time
        if inst.horizon is not None and now >= inst.horizon:
            return None
        idle = sorted(self._idle)
        busy_robots = self._busy  # retiring idle robots and dropping standby ones leave it be
        if idle:
            retire = self._useless(idle, OPEN)
            if retire:
                for i in retire:
                    self._log("retire", robot=inst.robot_ids[i])
                    self._leave(i)
                idle = [i for i in idle if self.r_status[i] == IDLE]
        standby = self.standby
        if standby:
            # held tasks count here: an exhausted robot may give them back later
            for i in self._useless(standby, HELD):
                standby.remove(i)
                self.r_status[i] = GONE
                self.gone += 1
                self._log("drop", robot=inst.robot_ids[i])
        open_ = self._open
        if not open_:
            return None
        if inst.max_active_robots is None:
            head, queued = standby, 0
        else:
            slots = max(0, inst.max_active_robots - self.active)
            head, queued = standby[:slots], max(0, len(standby) - slots)
        if not (idle or head):
            return None
        rids, cache = inst.robot_ids, self._robot_views
        allocable = idle + head
        robots = tuple([cache[i] or self._robot_view(i) for i in allocable])
        views = self._task_views
        tasks = itemgetter(*open_)(views) if len(open_) > 1 else (views[open_[0]],)
        # the busy robots as they are now; their views are made if the snapshot's busy is read
        busy = list(map(self._busy_rows.__getitem__, busy_robots))
        values = self._rules.copy()
        values.update(
            round=self.rounds,
            time=now,
            robots=robots,
            tasks=tasks,
            queued=queued,
            source=SnapshotSource(self._task_table, tasks, tuple(open_), (now, busy, self._places)),
        )
        self._round_event = len(self.events)
        self.events.append(
            {
                "time": now,
                "type": "round",
                "round": self.rounds,
                "robots": [rids[i] for i in allocable],
                "tasks": len(tasks),
            }
        )
        self.rounds += 1
        return _record(Snapshot, values)

    def _robot_view(self, i: int) -> RobotView:
        """Robot i's view as an allocable robot, kept until it is next assigned: a standby or
        idle robot does not move, consume or deploy."""
        node = self.r_node[i]
        view = self._robot_views[i] = _record(
            RobotView,
            {
                "id": self.instance.robot_ids[i],
                "index": i,
                "position": self._robot_xy[i] if node < 0 else self._task_xy_[node],
                "start": self._robot_xy[i],
                "remaining": self._remaining_t[i],
                "capacity": self._capacity[i],
                "activation_cost": self._activation[i],
                "deployed": self.r_deployed[i],
            },
        )
        return view

    def _validate(self, snap: Snapshot, allocation: Allocation) -> list[tuple[int, list[int]]]:
        inst = self.instance
        if type(allocation) is not dict and not isinstance(allocation, Mapping):
            raise AllocationError(
                "allocation", f"expected a mapping robot id -> task ids, got {type(allocation).__name__}"
            )
        if not allocation:
            return []
        allocable = {r.id for r in snap.robots}
        # the state has not moved since the snapshot: its open tasks are exactly the OPEN ones
        task_index, ts = inst.task_indices, self._ts
        seen: dict[str, str] = {}
        plan = []
        for rid, tids in allocation.items():
            if rid not in inst.robot_indices:
                raise AllocationError(f"allocation.{rid}", "unknown robot id")
            if rid not in allocable:
                status = self.r_status[inst.robot_index(rid)]
                state = {PENDING: "not arrived yet", BUSY: "busy", GONE: "gone"}.get(
                    status, "not allocable (queued behind the active-robot limit)"
                )
                raise AllocationError(f"allocation.{rid}", f"robot is {state} in round {snap.round}")
            if (
                type(tids) is not list
                and type(tids) is not tuple
                and (isinstance(tids, (str, bytes)) or not isinstance(tids, Sequence))
            ):
                raise AllocationError(f"allocation.{rid}", "expected a list of task ids")
            idx = []
            for pos, tid in enumerate(tids):
                if not isinstance(tid, str) or tid not in task_index:
                    raise AllocationError(f"allocation.{rid}[{pos}]", f"unknown task id {tid!r}")
                if tid in seen:
                    raise AllocationError(f"allocation.{rid}[{pos}]", f"task {tid!r} given twice (also to {seen[tid]})")
                j = task_index[tid]
                if ts[j] != OPEN:
                    why = {UNRELEASED: "not released yet", HELD: "already allocated", DONE: "already completed"}[ts[j]]
                    raise AllocationError(f"allocation.{rid}[{pos}]", f"task {tid!r} is {why}")
                seen[tid] = rid
                idx.append(j)
            if idx:
                plan.append((inst.robot_index(rid), idx))
        plan.sort()
        return plan

    # ------------------------------------------------------------ execution
    def _assign(self, i: int, tasks: list[int]) -> None:
        inst = self.instance
        rid = inst.robot_ids[i]
        ids = self._queue_ids[i] = itemgetter(*tasks)(inst.task_ids) if len(tasks) > 1 else (inst.task_ids[tasks[0]],)
        self.events.append({"time": self.time, "type": "assign", "robot": rid, "tasks": list(ids)})
        if self.r_status[i] == STANDBY:
            self.standby.remove(i)
            self.r_deployed[i] = True
            self.active += 1
            self.robots_deployed += 1
            cost = self._activation[i]
            self.activation += cost
            self._log("deploy", robot=rid, cost=cost)
        self.r_status[i] = BUSY
        self._robot_views[i] = None
        self._idle.discard(i)
        insort(self._busy, i)  # it was standby or idle
        open_ = self._open
        for j in tasks:
            self._ts[j] = HELD
            self._ts_array[j] = HELD
            del open_[bisect_left(open_, j)]  # validated: j is open
            self.t_holder[j] = i
        self.r_queue[i] = list(tasks)
        self._start_next(i)

    def _start_next(self, i: int) -> None:
        queue = self.r_queue[i]
        if not queue:
            return self._finish(i)
        j = queue[0]
        if not self._fits(i, j):
            return self._exhaust(i, j)
        node = self.r_node[i]
        leg = float(self._rt[i, j] if node < 0 else self._tt[node, j])
        self.distance += leg
        self.events.append(
            {
                "time": self.time,
                "type": "depart",
                "robot": self.instance.robot_ids[i],
                "task": self.instance.task_ids[j],
                "distance": leg,
            }
        )
        arrive = self.time + leg / self.instance.speed
        self.r_leg[i] = leg_ = (self.time, arrive, node)
        self.r_node[i] = j
        self._busy_rows[i] = (self.instance.robot_ids[i], i, j, leg_, self._remaining_t[i], self._queue_ids[i])
        self._push(arrive, _ARRIVE, i)

    def _on_arrive(self, i: int) -> None:
        j = self.r_queue[i][0]
        self.r_leg[i] = None
        self._busy_rows[i] = (self.instance.robot_ids[i], i, j, None, self._remaining_t[i], self._queue_ids[i])
        self.events.append(
            {
                "time": self.time,
                "type": "arrive",
                "robot": self.instance.robot_ids[i],
                "task": self.instance.task_ids[j],
            }
        )
        if self._service[j] > 0:
            self._push(self.time + self._service[j], _COMPLETE, i)
        else:
            self._on_complete(i)

    def _on_complete(self, i: int) -> None:
        inst = self.instance
        j = self.r_queue[i][0]
        demand = self._demand[j]
        if self.noise_std > 0:
            eps = self.rng.normal(0.0, self.noise_std, size=len(demand))
            used = [d * max(0.0, 1.0 + float(e)) for d, e in zip(demand, eps)]
            if any(u > r + CAPACITY_TOL for u, r in zip(used, self.r_remaining[i])):
                return self._exhaust(i, j)
        else:
            used = demand
        rem = self.r_remaining[i]
        self.r_remaining[i] = rem = [max(0.0, r - u) for r, u in zip(rem, used)]
        self._remaining_t[i] = tuple(rem)
        self._limit[i] = [x + CAPACITY_TOL for x in rem]
        self._recheck_witness(i)
        self.r_queue[i].pop(0)
        self._queue_ids[i] = self._queue_ids[i][1:]
        self._ts[j] = DONE
        self._ts_array[j] = DONE
        self.tasks_done += 1
        self.reward += self._reward[j]
        self.events.append(
            {
                "time": self.time,
                "type": "complete",
                "robot": inst.robot_ids[i],
                "task": inst.task_ids[j],
                "reward": self._reward[j],
                "consumed": list(used),
            }
        )
        self._start_next(i)

    def _finish(self, i: int) -> None:
        rid = self.instance.robot_ids[i]
        if not self._useless((i,), OPEN):
            self.r_status[i] = IDLE
            self._unbusy(i)
            self._idle.add(i)
            self._log("finish", robot=rid)
            self._pending_round = True
        else:
            self._log("retire", robot=rid)
            self._leave(i)

    def _exhaust(self, i: int, j: int) -> None:
        inst = self.instance
        back = self.r_queue[i]
        for t in back:
            self._ts[t] = OPEN
            self._ts_array[t] = OPEN
            insort(self._open, t)
            self.t_holder[t] = -1
        self._log(
            "exhausted", robot=inst.robot_ids[i], task=inst.task_ids[j], returned=[inst.task_ids[t] for t in back]
        )
        self.r_queue[i] = []
        self._queue_ids[i] = ()
        self.r_remaining[i] = [0.0] * inst.k
        self._remaining_t[i] = tuple(self.r_remaining[i])
        self._limit[i] = [CAPACITY_TOL] * inst.k
        self._recheck_witness(i)
        self._leave(i)
        self._pending_round = True

    def _leave(self, i: int) -> None:
        self.r_status[i] = GONE
        self._idle.discard(i)
        self._unbusy(i)
        self.gone += 1
        self.active -= 1
        if self.instance.return_to_start and not self.r_returned[i]:
            self._return_home(i)
        if self.instance.max_active_robots is not None and self.standby:
            self._pending_round = True  # a slot opened for the queue

    def _unbusy(self, i: int) -> None:
        busy = self._busy
        k = bisect_left(busy, i)
        if k < len(busy) and busy[k] == i:
            del busy[k]

    def _return_home(self, i: int) -> None:
        node = self.r_node[i]
        leg = 0.0 if node < 0 else float(self._rt[i, node])
        self.distance += leg
        self.r_returned[i] = True
        self._log("return", robot=self.instance.robot_ids[i], distance=leg)


def simulate(
    instance: Instance, policy: Any, *, seed: int = 0, noise_std: float = 0.0, policy_name: str | None = None
) -> EpisodeRecord:
    """Run one episode of ``policy`` on ``instance`` and return its record.

    ``policy`` has ``allocate(snapshot) -> {robot_id: [task_id, ...]}`` and optionally
    ``reset(seed)``; each round's decision latency is the wall time of ``allocate``.
    """
    sim = Simulator(instance, seed=seed, noise_std=noise_std)
    reset = getattr(policy, "reset", None)
    if reset is not None:
        reset(seed)
    snap = sim.reset()
    while snap is not None:
        t0 = time.perf_counter()
        allocation = policy.allocate(snap)
        snap = sim.step(allocation, latency_s=time.perf_counter() - t0)
    return sim.record(policy_name or getattr(policy, "name", type(policy).__name__))
