"""Dynamic-episode jobs for the runner (``mrta bench --policies``): one episode of a policy
(``rolling:SOLVER``, ``auction``, ``nearest`` or a plugin; see :mod:`mrta_opt.dynamic.registry`)
per (scenario, policy, seed), stored as ``kind = 'dynamic'`` rows.

The worker simulates and sends back the event log; the parent replays it
(:func:`mrta_opt.dynamic.replay.replay`) and stores the replayed return, so an episode's score
comes from the instance and the simulator's rules, never from the policy's own bookkeeping.
"""

from __future__ import annotations

import time
from typing import Any, Mapping, Sequence

from mrta_opt.bench.jobs import InstanceRef, Job
from mrta_opt.errors import InputError
from mrta_opt.instance import Instance
from mrta_opt.tolerances import close


def make_episode_jobs(
    instances: Sequence[InstanceRef],
    policies: Sequence[str],
    seeds: Sequence[int],
    time_limit: float,
    params: Mapping[str, Mapping[str, Any]] | None = None,
) -> list[Job]:
    """Every (scenario, policy, seed) episode; ``time_limit`` is per allocation round."""
    from mrta_opt.dynamic.registry import make_policy

    params = params or {}
    for p in policies:  # unknown names fail here, once, not in every worker
        make_policy(p, time_limit=time_limit, params=params.get(p))
    return [
        Job(instance=ref, solver=p, seed=int(s), time_limit=float(time_limit), params=params.get(p), kind="dynamic")
        for ref in instances
        for p in policies
        for s in seeds
    ]


def run_episode(
    inst: Instance, policy: str, *, seed: int, time_limit: float, params: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Worker side: simulate one episode; returns its metrics and the event log."""
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.simulator import simulate

    pol = make_policy(policy, time_limit=time_limit, params=params)
    t0 = time.perf_counter()
    rec = simulate(inst, pol, seed=seed, policy_name=policy)
    runtime = time.perf_counter() - t0
    metrics = rec.to_dict(events=False)
    metrics.pop("format", None)
    return {"objective": rec.return_, "runtime": runtime, "metrics": metrics, "events": list(rec.events)}


def episode_row(inst: Instance, result: dict[str, Any]) -> dict[str, Any]:
    """Parent side: the store columns of a finished episode, re-scored by replaying its log."""
    from mrta_opt.dynamic.replay import replay

    metrics = result.get("metrics") or {}
    problems = []
    try:
        rep = replay(inst, result.get("events") or [])
        feasible = True
        value = rep.return_
        reward, act, dist = rep.reward, rep.activation_cost, rep.distance_cost
        reported = result.get("objective")
        if reported is not None and not close(reported, value):
            problems.append(f"simulator return {reported!r} != replayed {value!r}")
    except InputError as exc:
        feasible = False
        value = result.get("objective")
        reward, act, dist = metrics.get("reward"), metrics.get("activation_cost"), metrics.get("distance_cost")
        problems.append(f"event log breaks the rules: {exc}")
    # keep the log with the row: the report's timeline is drawn from it
    metrics = {**metrics, "events": list(result.get("events") or [])}
    return {
        "objective": value,
        "reward": reward,
        "activation_cost": act,
        "distance_cost": dist,
        "feasible": feasible,
        "optimal": False,
        "bound": None,
        "runtime": result.get("runtime"),
        "trace": [],
        "routes": None,
        "metrics": metrics,
        "integrity": "; ".join(problems) or None,
    }
