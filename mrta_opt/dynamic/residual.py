"""The residual static instance of a round: what is left to plan, as an ordinary :class:`Instance`.

Robots are the snapshot's allocable robots at their current positions with their remaining
resources; a robot already deployed has activation cost 0 (it has paid). Tasks are the
released tasks nobody holds. Any static solver can then plan the round.

Approximation with ``return_to_start``: an :class:`Instance` closes each route at the
robot's *position*, while the simulator brings a deployed robot back to its original
*start*. For a deployed robot away from its start the residual therefore charges
d(last, p) instead of the true marginal d(last, s) − d(p, s); by the triangle inequality
the residual cost is never lower than the true one (the plan is judged pessimistically),
and it is exact for standby robots (p = s) and for open routes.
"""

from __future__ import annotations

import numpy as np

from mrta_opt.dynamic.snapshot import Allocation, Snapshot
from mrta_opt.instance import Instance


def residual_instance(snap: Snapshot) -> Instance:
    """Static instance of round ``snap.round``; robot i / task j follow ``snap.robots`` / ``snap.tasks``."""
    k = len(snap.resources)
    rs, ts = snap.robots, snap.tasks
    return Instance(
        name=f"{snap.instance_name or 'episode'}@round{snap.round}",
        resources=snap.resources,
        width=snap.width,
        height=snap.height,
        robot_ids=tuple(r.id for r in rs),
        robot_pos=np.array([r.position for r in rs], float).reshape(len(rs), 2),
        capacity=np.array([r.remaining for r in rs], float).reshape(len(rs), k),
        activation_cost=np.array([0.0 if r.deployed else r.activation_cost for r in rs], float),
        task_ids=tuple(t.id for t in ts),
        task_pos=np.array([t.position for t in ts], float).reshape(len(ts), 2),
        demand=np.array([t.demand for t in ts], float).reshape(len(ts), k),
        reward=np.array([t.reward for t in ts], float),
        service_time=np.array([t.service_time for t in ts], float),
        distance_cost=snap.distance_cost,
        distance_rounding=snap.distance_rounding,
        return_to_start=snap.return_to_start,
        speed=snap.speed,
    )


def allocation_from_routes(residual: Instance, routes) -> dict[str, list[str]]:
    """Index routes on ``residual`` -> ``{robot_id: [task_id, ...]}`` (non-empty routes only)."""
    return {residual.robot_ids[i]: [residual.task_ids[j] for j in r] for i, r in enumerate(routes) if len(r)}


def routes_from_allocation(residual: Instance, allocation: Allocation) -> list[list[int]]:
    """The inverse, dropping robots and tasks the residual does not hold (for warm starts)."""
    out: list[list[int]] = [[] for _ in range(residual.m)]
    for rid, tids in allocation.items():
        if rid in residual.robot_indices:
            out[residual.robot_index(rid)] = [residual.task_index(t) for t in tids if t in residual.task_indices]
    return out
