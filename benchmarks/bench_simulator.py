"""Simulator throughput: events per second on a 200-task, 40-robot scenario with a trivial policy.

Run: ``.venv/bin/python -m pytest benchmarks/bench_simulator.py --benchmark-only``. The
events/s figure is in each benchmark's ``extra_info`` (``--benchmark-json`` keeps it):
``test_events_per_second`` times whole episodes with the nearest policy deciding
(``events_per_s_median``; ``cpu_events_per_s`` over the process's CPU time, which moves less
with the load of a shared machine; ``sim_events_per_s`` with the policy's own time taken out);
``test_simulator_events_per_second`` replays that policy's recorded answers, so it times the
simulator alone (the same episode, event for event). An event is one entry of the episode's
event log (``EpisodeRecord.events``, round events included). ``simulator_speed.py`` sets
checkouts side by side (before / after a change) on these episodes.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from mrta_opt.dynamic.policies import AuctionPolicy, NearestPolicy
from mrta_opt.dynamic.scenario import random_scenario
from mrta_opt.dynamic.simulator import simulate


def _median(benchmark, fallback):
    """The benchmark's median time (with ``--benchmark-disable`` there is none: ``fallback``, or NaN)."""
    stats = benchmark.stats
    return stats.stats.median if stats is not None else (fallback or float("nan"))


def scenario(n: int = 200, m: int = 40, seed: int = 0):
    inst = random_scenario(np.random.default_rng(seed), n=n, m=m, k=3, interval=10.0)
    # tasks trickle in too, so rounds are triggered by releases as well as by robots
    release = np.sort(np.random.default_rng(seed + 1).uniform(0, 100, size=n)).round(2)
    return inst.replace(release_time=release, service_time=np.full(n, 0.5))


@pytest.mark.parametrize(
    "policy", [NearestPolicy(tasks_per_robot=1), NearestPolicy(tasks_per_robot=5)], ids=["nearest-1", "nearest-5"]
)
def test_events_per_second(benchmark, policy):
    inst = scenario()
    rec = benchmark(simulate, inst, policy, seed=0)
    t0, c0 = time.perf_counter(), time.process_time()
    simulate(inst, policy, seed=0)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    benchmark.extra_info.update(
        events=len(rec.events),
        rounds=rec.rounds,
        events_per_s_median=len(rec.events) / _median(benchmark, wall),
        cpu_events_per_s=len(rec.events) / cpu,
        sim_events_per_s=len(rec.events) / (wall - sum(rec.latencies)),
        policy_share=sum(rec.latencies) / wall,
    )
    assert rec.tasks_completed > 0


class Replay:
    """Answers round k with the k-th recorded allocation."""

    name = "replay"

    def __init__(self, allocations):
        self.allocations = allocations

    def reset(self, seed):
        self.k = 0

    def allocate(self, snapshot):
        self.k += 1
        return self.allocations[self.k - 1]


@pytest.mark.parametrize("tasks_per_robot", [1, 5], ids=["nearest-1", "nearest-5"])
def test_simulator_events_per_second(benchmark, tasks_per_robot):
    inst, policy, answers = scenario(), NearestPolicy(tasks_per_robot=tasks_per_robot), []

    class Recorder:
        name = "nearest"

        def allocate(self, snapshot):
            answers.append(policy.allocate(snapshot))
            return answers[-1]

    ref = simulate(inst, Recorder(), seed=0)
    rec = benchmark(simulate, inst, Replay(answers), seed=0)
    assert [e for e in rec.events if e["type"] != "round"] == [e for e in ref.events if e["type"] != "round"]
    benchmark.extra_info.update(
        events=len(rec.events), rounds=rec.rounds, events_per_s_median=len(rec.events) / _median(benchmark, None)
    )


def test_auction_round_latency(benchmark):
    inst = scenario()
    rec = benchmark.pedantic(simulate, args=(inst, AuctionPolicy()), kwargs={"seed": 0}, rounds=3)
    benchmark.extra_info.update(
        events=len(rec.events),
        rounds=rec.rounds,
        latency_p50_ms=1e3 * rec.latency["p50"],
        latency_p95_ms=1e3 * rec.latency["p95"],
    )
