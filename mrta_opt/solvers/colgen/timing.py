"""Time in the column generation: what an episode of a dynamic scenario lets one robot do.

Used by the time-aware episode bound (:func:`.cg.colgen_bound` with ``timed=True``,
:mod:`mrta_opt.dynamic.bound`). The argument, from the simulator's semantics
(:mod:`mrta_opt.dynamic.simulator`; noise off):

* A robot is allocable only after its ``arrival_time`` a_i, and a task only once released
  (r_j): it must be OPEN when it is assigned. A robot departs for its next task at the round
  that assigns it or when it completes the task before, so it departs for task j at a time
  ≥ max(a_i, r_j) (first task) or ≥ max(c_prev, r_j) (after completing c_prev's task). It
  travels at ``speed`` (travel time = the instance's leg / speed), and the reward is earned at
  the end of the service: ``c_j = depart + leg / speed + service_time_j``. Without noise a
  robot completes every task it travels to (exhaustion happens before a departure), so the
  tasks it completes, in order, are exactly its path but for one last task still in progress
  at the end. Events after the horizon H are never processed: a reward counts only when
  ``c_j ≤ H``. Hence for each robot's completed tasks j_1..j_q:
  ``T_1 = max(a_i, r_1) + d(s_i, j_1)/v + σ_1``, ``T_l = max(T_{l−1}, r_l) + d(j_{l−1}, j_l)/v + σ_l``
  are lower bounds on the completion times (floating-point addition and max are monotone,
  so the computed values are ≤ the simulator's own), and ``T_q ≤ H``. Routes breaking that
  are no robot's completed tasks; the pricing never builds them (a label's resource T,
  checked at every extension; a route's T is non-decreasing along it, and its extension
  non-decreasing in T, so a label with no more T, load and memory and at least the profit
  dominates). Robots with different arrival times are different classes.
* With ``max_active_robots = M``: a robot is active (deployed, not gone) at least from its
  first departure to the completion of its last task, an interval inside [a_i, H] at least
  ``D = Σ legs/v + Σ σ_j`` long. At any instant at most M robots are active and only robots
  already arrived, so ``Σ_robots D ≤ A = ∫_0^H min(M, #{i: a_i ≤ t}) dt``: one more master
  row ``Σ_routes D_r x_r ≤ A`` (its dual costs μ·(leg/v + σ) per arc in the pricing).

Both only remove plans no episode can realise, so the bound stays ≥ every policy's return.
Tolerances: H and A are padded by 1e-9 (relative), which only loosens.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from mrta_opt.instance import Instance

PAD = 1e-9


@dataclass(frozen=True)
class ClassTiming:
    """One class's time data for the labelling (:func:`.labels.search`)."""

    first: np.ndarray  # [n] T after serving j first (max(a, r_j) + leg/v + σ_j)
    leg: np.ndarray  # [n, n] travel time a -> b
    release: np.ndarray  # [n]
    service: np.ndarray  # [n]
    horizon: float  # padded: T must stay <= it


@dataclass(frozen=True)
class Timing:
    horizon: float  # padded
    release: np.ndarray  # [n]
    service: np.ndarray  # [n]
    leg: np.ndarray  # [n, n] task -> task travel time
    start_leg: np.ndarray  # [m, n] robot start -> task travel time
    arrival: np.ndarray  # [m]
    #: A = ∫_0^H min(M, robots arrived) dt (padded), None without a fleet limit.
    active_cap: float | None

    @classmethod
    def of(cls, instance: Instance) -> Timing | None:
        """None when the instance has no horizon (then time restricts nothing)."""
        if instance.horizon is None:
            return None
        h = float(instance.horizon)
        v = float(instance.speed)
        cap = None
        if instance.max_active_robots is not None:
            cap = active_time(np.asarray(instance.arrival_time, float), int(instance.max_active_robots), h)
            cap += PAD * max(1.0, cap)
        return cls(
            h + PAD * max(1.0, abs(h)),
            np.asarray(instance.release_time, float),
            np.asarray(instance.service_time, float),
            np.asarray(instance.task_task_dist, float) / v,
            np.asarray(instance.robot_task_dist, float) / v,
            np.asarray(instance.arrival_time, float),
            cap,
        )

    def first(self, robot: int) -> np.ndarray:
        """``[n]`` T after serving each task first (the simulator's order of operations)."""
        return (np.maximum(self.arrival[robot], self.release) + self.start_leg[robot]) + self.service

    def for_class(self, robot: int) -> ClassTiming:
        return ClassTiming(self.first(robot), self.leg, self.release, self.service, self.horizon)

    def end(self, robot: int, tasks: Sequence[int]) -> float:
        """T after the last of ``tasks`` (the route's earliest completion)."""
        t = float(self.arrival[robot])
        prev = -1
        for j in tasks:
            leg = self.start_leg[robot, j] if prev < 0 else self.leg[prev, j]
            t = (max(t, float(self.release[j])) + float(leg)) + float(self.service[j])
            prev = j
        return t

    def feasible(self, robot: int, tasks: Sequence[int]) -> bool:
        return self.end(robot, tasks) <= self.horizon

    def duration(self, robot: int, tasks: Sequence[int]) -> float:
        """D: travel plus service time of the route (no waiting), its coefficient in the active-time row."""
        d, prev = 0.0, -1
        for j in tasks:
            d += float(self.start_leg[robot, j] if prev < 0 else self.leg[prev, j]) + float(self.service[j])
            prev = j
        return d


def active_time(arrival: np.ndarray, limit: int, horizon: float) -> float:
    """∫_0^H min(limit, #{i: a_i ≤ t}) dt."""
    times = np.sort(np.asarray(arrival, float))
    total = 0.0
    for k, t0 in enumerate(times):
        if t0 >= horizon:
            break
        t1 = min(horizon, float(times[k + 1])) if k + 1 < len(times) else horizon
        total += min(limit, k + 1) * max(0.0, t1 - float(t0))
    return total
