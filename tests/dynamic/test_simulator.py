"""The event-driven simulator: hand-checked episodes, triggers, limits, errors, static consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrta_opt.dynamic.policies import NearestPolicy, StaticPlanPolicy
from mrta_opt.dynamic.replay import replay
from mrta_opt.dynamic.scenario import staggered_arrivals
from mrta_opt.dynamic.simulator import AllocationError, Simulator, simulate
from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate, evaluate_indices, fits
from mrta_opt.solvers import registry

from .conftest import scenario


def types(events):
    return [e["type"] for e in events]


def test_hand_checked_episode():
    # robot at the origin, tasks at (3,4) and (3,0): legs 5 then 4; service 1 at the first
    inst = scenario(
        [(0, 0, [5], 2.0, 0.0)], [(3, 4, [2], 10.0, 0.0, 1.0), (3, 0, [3], 7.0, 0.0)], distance_cost=0.5, speed=2.0
    )
    sim = Simulator(inst)
    snap = sim.reset()
    assert snap.time == 0 and [r.id for r in snap.robots] == ["A0"] and len(snap.tasks) == 2
    assert snap.robots[0].standby
    assert sim.step({"A0": ["T0", "T1"]}) is None
    m = sim.metrics()
    assert m["distance"] == pytest.approx(9.0)
    assert m["return"] == pytest.approx(17.0 - 2.0 - 0.5 * 9.0)
    assert m["tasks_completed"] == 2 and m["robots_deployed"] == 1
    done = {e["task"]: e["time"] for e in sim.events if e["type"] == "complete"}
    # T0: 5 / 2 = 2.5 travel + 1 service; T1: + 4 / 2 = 2
    assert done == {"T0": pytest.approx(3.5), "T1": pytest.approx(5.5)}
    assert sim.end_reason == "all_tasks_done"
    assert types(sim.events)[-1] == "end"


def test_robot_arrival_triggers_round_and_standby_is_not_allocable_before():
    inst = scenario([(0, 0, [9], 1.0, 0.0), (10, 10, [9], 1.0, 5.0)], [(1, 0, [1], 5.0, 0.0), (10, 11, [1], 5.0, 0.0)])
    sim = Simulator(inst)
    snap = sim.reset()
    assert [r.id for r in snap.robots] == ["A0"]
    with pytest.raises(AllocationError, match="not arrived"):
        sim.step({"A1": ["T1"]})
    snap = sim.step({"A0": ["T0"]})  # A0 finishes at t=1, becomes allocable again (K_i 0 -> 1)
    assert snap.time == pytest.approx(1.0) and [r.id for r in snap.robots] == ["A0"]
    assert snap.robots[0].deployed and snap.robots[0].position == (1.0, 0.0)
    snap = sim.step({})  # nothing given; A1 arrives at t=5 and triggers a round
    assert snap.time == pytest.approx(5.0)
    assert {r.id for r in snap.robots} == {"A0", "A1"}
    assert sim.step({"A1": ["T1"]}) is None
    assert sim.metrics()["robots_deployed"] == 2


def test_task_release_and_allocation_errors():
    inst = scenario(
        [(0, 0, [9], 0.0, 0.0), (5, 5, [9], 0.0, 0.0)],
        [(1, 0, [1], 5.0, 0.0), (2, 0, [1], 5.0, 3.0), (3, 0, [1], 5.0, 0.0)],
    )
    sim = Simulator(inst)
    snap = sim.reset()
    assert {t.id for t in snap.tasks} == {"T0", "T2"}
    for bad, msg in [
        ({"A9": ["T0"]}, "unknown robot"),
        ({"A0": ["T9"]}, "unknown task"),
        ({"A0": ["T1"]}, "not released"),
        ({"A0": ["T0"], "A1": ["T0"]}, "given twice"),
        ({"A0": ["T0", "T0"]}, "given twice"),
        ({"A0": "T0"}, "list of task ids"),
        (["A0"], "mapping"),
    ]:
        with pytest.raises(AllocationError, match=msg) as exc:
            sim.step(bad)
        assert isinstance(exc.value, InputError)
    snap = sim.step({"A0": ["T0"]})  # A1 still allocable when A0 finishes at t=1
    assert snap.time == pytest.approx(1.0)
    with pytest.raises(AllocationError, match="already completed"):
        sim.step({"A1": ["T0"]})
    snap = sim.step({"A1": ["T2"]})  # T1 released at t=3 -> round
    assert snap.time == pytest.approx(3.0) and [t.id for t in snap.tasks] == ["T1"]
    assert "A1" in {b.id for b in snap.busy}
    with pytest.raises(AllocationError, match="busy"):
        sim.step({"A1": ["T1"]})
    with pytest.raises(AllocationError, match="already allocated"):
        sim.step({"A0": ["T2"]})


def test_exhaustion_returns_unexecuted_tasks_to_the_pool():
    # A0 can carry 3 units; its list needs 2 + 2: it serves T0, cannot cover T1 and leaves
    inst = scenario([(0, 0, [3], 1.0, 0.0), (0, 5, [9], 1.0, 0.0)], [(1, 0, [2], 5.0, 0.0), (2, 0, [2], 6.0, 0.0)])
    sim = Simulator(inst)
    sim.reset()
    snap = sim.step({"A0": ["T0", "T1"]})
    ex = [e for e in sim.events if e["type"] == "exhausted"]
    assert ex == [{"time": pytest.approx(1.0), "type": "exhausted", "robot": "A0", "task": "T1", "returned": ["T1"]}]
    assert snap.time == pytest.approx(1.0) and [t.id for t in snap.tasks] == ["T1"]
    assert [r.id for r in snap.robots] == ["A1"]  # A0 left
    assert sim.step({"A1": ["T1"]}) is None
    assert sim.metrics()["tasks_completed"] == 2


def test_max_active_robots_gates_the_standby_queue():
    inst = scenario(
        [(0, 0, [1], 1.0, 0.0), (0, 0, [1], 1.0, 0.0)],
        [(1, 0, [1], 5.0, 0.0), (2, 0, [1], 5.0, 0.0)],
        max_active_robots=1,
    )
    sim = Simulator(inst)
    snap = sim.reset()
    assert [r.id for r in snap.robots] == ["A0"] and snap.queued == 1
    with pytest.raises(AllocationError, match="active-robot limit"):
        sim.step({"A1": ["T1"]})
    snap = sim.step({"A0": ["T0"]})  # A0 uses its only unit, retires, frees the slot
    assert [r.id for r in snap.robots] == ["A1"]
    assert "retire" in types(sim.events)
    assert sim.step({"A1": ["T1"]}) is None
    assert sim.end_reason == "all_tasks_done"


def test_horizon_ends_the_episode():
    inst = scenario([(0, 0, [9], 0.0, 0.0)], [(4, 0, [1], 5.0, 0.0), (8, 0, [1], 5.0, 0.0)], horizon=6.0)
    rec = simulate(inst, StaticPlanPolicy({"A0": ["T0", "T1"]}))
    assert rec.end_reason == "horizon" and rec.end_time == 6.0
    assert rec.tasks_completed == 1
    assert rec.distance == pytest.approx(8.0)  # the leg under way at the horizon is charged
    assert replay(inst, rec.events).return_ == pytest.approx(rec.return_)


def test_return_to_start_charges_the_way_home_when_leaving():
    inst = scenario([(0, 0, [9], 0.0, 0.0)], [(3, 4, [1], 20.0, 0.0)], return_to_start=True)
    rec = simulate(inst, StaticPlanPolicy({"A0": ["T0"]}))
    assert rec.distance == pytest.approx(10.0)
    assert "return" in types(rec.events)


def test_no_progress_when_the_policy_gives_nothing():
    inst = scenario([(0, 0, [9], 0.0, 0.0)], [(4, 0, [1], 5.0, 0.0)])
    rec = simulate(inst, StaticPlanPolicy({}))
    assert rec.end_reason == "no_progress" and rec.rounds == 1 and rec.return_ == 0.0


def _random_plan(inst, seed):
    rng = np.random.default_rng(seed)
    routes = [[] for _ in range(inst.m)]
    for j in rng.permutation(inst.n):
        i = int(rng.integers(inst.m))
        if fits(inst, i, routes[i] + [int(j)]):
            routes[i].append(int(j))
    return routes


def _solver_plan(inst, name):
    from mrta_opt.solvers.run import solve

    solver = registry.get(name)  # a built-in: unavailable is a failure, not a skip
    sol, _ = solve(solver, inst, time_limit=0.5, seed=0)
    return [[inst.task_index(t) for t in sol.routes.get(r, ())] for r in inst.robot_ids]


@pytest.mark.parametrize("return_to_start", [False, True], ids=["open", "closed"])
@pytest.mark.parametrize("rounding", ["none", "nint"])
@pytest.mark.parametrize("plan", ["random", "greedy", "ortools"])
def test_static_plan_simulates_to_the_evaluator_objective(make_instance, return_to_start, rounding, plan):
    inst = make_instance(18, 4, seed=5, return_to_start=return_to_start).replace(distance_rounding=rounding)
    routes = _random_plan(inst, 1) if plan == "random" else _solver_plan(inst, plan)
    ev = evaluate_indices(inst, routes)
    assert ev.feasible and ev.robots_used > 0
    named = {inst.robot_ids[i]: [inst.task_ids[j] for j in r] for i, r in enumerate(routes)}
    rec = simulate(inst, StaticPlanPolicy(named))
    assert rec.return_ == pytest.approx(ev.objective, rel=1e-12, abs=1e-9)
    assert rec.distance == pytest.approx(ev.distance, rel=1e-12, abs=1e-9)
    assert rec.tasks_completed == ev.tasks_served and rec.robots_deployed == ev.robots_used
    served = {}
    for e in rec.events:
        if e["type"] == "complete":
            served.setdefault(e["robot"], []).append(e["task"])
    assert evaluate(inst, served).objective == pytest.approx(ev.objective)


def test_deterministic_per_seed_with_noise(make_instance):
    inst = staggered_arrivals(make_instance(25, 6, seed=2), interval=5.0)
    a = simulate(inst, NearestPolicy(tasks_per_robot=3), seed=7, noise_std=0.3)
    b = simulate(inst, NearestPolicy(tasks_per_robot=3), seed=7, noise_std=0.3)
    strip = lambda r: [{k: v for k, v in e.items() if k != "latency_s"} for e in r.events]  # noqa: E731
    assert strip(a) == strip(b)  # everything but the measured wall times
    c = simulate(inst, NearestPolicy(tasks_per_robot=3), seed=8, noise_std=0.3)
    consumed = lambda r: [e["consumed"] for e in r.events if e["type"] == "complete"]  # noqa: E731
    assert consumed(a) != consumed(c)
    assert replay(inst, a.events, seed=7, noise_std=0.3).return_ == pytest.approx(a.return_)


def test_noise_can_exhaust_a_robot_mid_list(make_scenario):
    inst = make_scenario([(0, 0, [4], 0.0, 0.0)], [(1, 0, [2], 5.0, 0.0), (2, 0, [2], 5.0, 0.0)])
    outcomes = {
        simulate(inst, StaticPlanPolicy({"A0": ["T0", "T1"]}), seed=s, noise_std=0.5).tasks_completed for s in range(12)
    }
    assert outcomes >= {1, 2}  # over-consumption sometimes, not always
    with pytest.raises(InputError, match="noise_std"):
        Simulator(inst, noise_std=-1.0)


def test_static_upper_bound_dominates_policies(make_instance):
    from mrta_opt.dynamic.bound import trivial_bound, upper_bound
    from mrta_opt.dynamic.policies import AuctionPolicy

    inst = staggered_arrivals(make_instance(7, 3, seed=4), interval=3.0, batch=(1, 1))
    b = upper_bound(inst, time_limit=5.0)
    assert b.value <= trivial_bound(inst) + 1e-9
    for pol in (AuctionPolicy(), NearestPolicy(), NearestPolicy(tasks_per_robot=3)):
        assert simulate(inst, pol).return_ <= b.value + 1e-6
    # the bound is attained when arrivals do not matter: the static optimum's plan, played back
    if b.kind == "optimum":
        from mrta_opt.solvers.run import solve

        sol, _ = solve(b.source, inst.replace(arrival_time=np.zeros(inst.m)), time_limit=5.0)
        assert simulate(
            inst.replace(arrival_time=np.zeros(inst.m)), StaticPlanPolicy(sol.routes)
        ).return_ == pytest.approx(b.value)
    assert not math.isnan(b.value)


@pytest.mark.parametrize("seed", range(4))
def test_cheap_bounds_are_bounds(make_instance, seed):
    from mrta_opt.dynamic.bound import aggregate_lp_bound, trivial_bound
    from mrta_opt.solvers.run import solve

    exact = registry.get("brute-force")
    inst = make_instance(6, 2, seed=seed, return_to_start=bool(seed % 2))
    sol, _ = solve(exact, inst, time_limit=10.0)
    assert sol.optimal
    lp = aggregate_lp_bound(inst)
    assert sol.objective <= lp + 1e-6 <= trivial_bound(inst) + 2e-6


class _RandomPolicy:
    """Gives random lists, often beyond capacity, to exercise exhaustion and re-pooling."""

    name = "random"

    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)

    def allocate(self, snap):
        tasks = [t.id for t in snap.tasks]
        self.rng.shuffle(tasks)
        out = {}
        for r in snap.robots:
            k = int(self.rng.integers(0, 4))
            out[r.id], tasks = tasks[:k], tasks[k:]
        return {r: ts for r, ts in out.items() if ts}


@pytest.mark.parametrize("seed", range(12))
def test_random_scenarios_replay_and_stay_below_the_bound(make_instance, seed):
    from mrta_opt.dynamic.bound import aggregate_lp_bound, static_relaxation

    rng = np.random.default_rng(seed)
    inst = make_instance(15, 5, seed=seed, return_to_start=bool(seed % 2))
    inst = inst.replace(
        arrival_time=np.sort(rng.uniform(0, 20, 5)) * (seed % 3 != 0),
        release_time=rng.uniform(0, 20, 15) * (seed % 4 != 0),
        service_time=rng.uniform(0, 2, 15),
        speed=float(rng.uniform(0.5, 3)),
        horizon=None if seed % 5 else 25.0,
        max_active_robots=None if seed % 2 else 2,
        distance_rounding="nint" if seed % 6 == 1 else "none",
    )
    bound = aggregate_lp_bound(static_relaxation(inst))
    for noise in (0.0, 0.3):
        for pol in (_RandomPolicy(seed), NearestPolicy(tasks_per_robot=1 + seed % 3)):
            rec = simulate(inst, pol, seed=seed, noise_std=noise)
            res = replay(inst, rec.events, seed=seed, noise_std=noise)
            assert res.return_ == pytest.approx(rec.return_, abs=1e-9)
            assert rec.tasks_completed == len({e["task"] for e in rec.events if e["type"] == "complete"})
            if noise == 0.0 and inst.distance_rounding == "none":
                assert rec.return_ <= bound + 1e-6
            if inst.horizon is not None:
                assert all(e["time"] <= inst.horizon for e in rec.events)


def test_episode_ends_when_every_robot_has_left():
    # the only robot retires after its task while another task is released much later
    inst = scenario([(0, 0, [1], 0.0, 0.0)], [(1, 0, [1], 5.0, 0.0), (2, 0, [1], 5.0, 50.0)])
    rec = simulate(inst, StaticPlanPolicy({"A0": ["T0"]}))
    assert rec.end_reason == "no_robots" and rec.end_time == pytest.approx(1.0)


# ------------------------------------------------- behaviour kept through the speed-ups
class Overfill:
    """Hands each allocable robot the next six open tasks, fitting or not (forces exhaustion)."""

    name = "overfill"

    def reset(self, seed):
        pass

    def allocate(self, snap):
        out, left = {}, [t.id for t in snap.tasks]
        for r in snap.robots:
            if left:
                out[r.id], left = left[:6], left[6:]
        return out


def _golden_cases():
    from mrta_opt.dynamic.policies import AuctionPolicy
    from mrta_opt.dynamic.scenario import random_scenario
    from mrta_opt.generate import generate

    dyn = generate("paper-dynamic", n=30, m=9, seed=0)
    rnd = random_scenario(np.random.default_rng(1), n=30, m=8, max_active_robots=3)
    rnd = rnd.replace(
        release_time=np.sort(np.random.default_rng(8).uniform(0, 60, size=30)).round(2),
        service_time=np.full(30, 1.0),
        horizon=90.0,
    )
    return {
        "dynamic-auction": (dyn, AuctionPolicy(), 0, 0.0),
        "dynamic-nearest2-noise": (dyn, NearestPolicy(tasks_per_robot=2), 1, 0.2),
        "dynamic-overfill-closed": (dyn.replace(return_to_start=True), Overfill(), 2, 0.1),
        "releases-nearest2": (rnd, NearestPolicy(tasks_per_robot=2), 0, 0.0),
        "releases-auction-nint": (rnd.replace(distance_rounding="nint"), AuctionPolicy(), 0, 0.0),
        "releases-overfill-noise": (rnd, Overfill(), 3, 0.5),
        "queue-drop-nearest4": (
            generate("paper-dynamic", n=20, m=12, seed=1),
            NearestPolicy(tasks_per_robot=4),
            0,
            0.0,
        ),
    }


#: sha256 (first 16 hex digits) of each episode's scores and event log (decision latencies
#: left out), recorded with the simulator before its speed-up (commit 0005bc7): retirements,
#: exhaustions, returns home, a dropped standby robot, noise, nint legs, horizon and queue ends.
GOLDEN = {
    "dynamic-auction": "a5a90c4a5a2c2bbd",
    "dynamic-nearest2-noise": "0b1d14c2f1c03297",
    "dynamic-overfill-closed": "9bc1c24806268de6",
    "releases-nearest2": "c99bd527959ce96b",
    "releases-auction-nint": "4546df53549d350c",
    "releases-overfill-noise": "aad2253abb55165c",
    "queue-drop-nearest4": "0eb8bc7abea701a5",
}
SCORES = (
    "return_",
    "reward",
    "activation_cost",
    "distance_cost",
    "distance",
    "tasks_completed",
    "robots_deployed",
    "rounds",
    "end_reason",
    "end_time",
)


def _digest(rec) -> str:
    import hashlib
    import json

    events = [{k: v for k, v in e.items() if k != "latency_s"} for e in rec.events]
    body = {"scores": {k: getattr(rec, k) for k in SCORES}, "events": events}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()[:16]


@pytest.mark.parametrize("case", list(GOLDEN))
def test_episodes_match_the_recorded_ones(case):
    inst, policy, seed, noise = _golden_cases()[case]
    assert _digest(simulate(inst, policy, seed=seed, noise_std=noise)) == GOLDEN[case]


def test_fit_scans_answer_their_definition():
    """Whether a robot can still be useful (the retire and drop rule) against the rule's plain
    reading, in every round of noisy episodes: through the robot's kept witness (which must
    still fit it), a scan (no witness), and a fitting witness of any status."""
    from mrta_opt.dynamic.simulator import DONE, OPEN
    from mrta_opt.evaluator import CAPACITY_TOL

    rng = np.random.default_rng(0)
    checked = {False: 0, True: 0}
    for case in ("dynamic-nearest2-noise", "queue-drop-nearest4", "releases-overfill-noise"):
        inst, policy, seed, noise = _golden_cases()[case]
        sim = Simulator(inst, seed=seed, noise_std=noise)
        snap = sim.reset()
        while snap is not None:
            status = sim.t_status
            for i in range(inst.m):
                rem = np.array(sim.r_remaining[i])
                kept = sim._witness[i]
                fitting = np.flatnonzero((inst.demand <= rem + CAPACITY_TOL).all(1))
                assert kept < 0 or kept in fitting  # a kept witness always fits
                for held in (False, True):
                    allowed = status != DONE if held else status <= OPEN
                    want = [bool(allowed[fitting].any())]
                    # the kept witness, none, and one of any status (held, done, open, unreleased)
                    for witness in (kept, -1, int(rng.choice(fitting)) if fitting.size else -1):
                        sim._witness[i] = witness
                        assert sim._useful([i], held=held) == want
                    checked[want[0]] += 1
                sim._witness[i] = kept
            snap = sim.step(policy.allocate(snap))
    assert min(checked.values()) >= 50  # both answers, many times
    # the one task that fits A0 is held by A1 when A2's arrival opens a round
    inst = scenario(
        [(0, 0, [1], 0.0, 0.0), (0, 10, [9], 0.0, 0.0), (5, 5, [9], 0.0, 1.0)],
        [(10, 0, [1], 5.0, 0.0), (0, 1, [5], 5.0, 0.0)],
    )
    sim = Simulator(inst)
    sim.reset()
    assert sim.step({"A1": ["T0"]}).time == 1.0 and sim.t_status.tolist() == [2, 1]  # held, open
    for witness in (-1, 0):  # none, or the held task
        sim._witness[0] = witness
        assert sim._useful([0]) == [False] and sim._useful([0], held=True) == [True]


def test_views_are_ordinary_frozen_records():
    import dataclasses

    inst, policy, _, _ = _golden_cases()["releases-nearest2"]
    sim = Simulator(inst)
    snap, seen = sim.reset(), 0
    while snap is not None and seen < 30:
        for rec in (snap, *snap.robots, *snap.tasks, *snap.busy):
            names = [f.name for f in dataclasses.fields(rec)]
            assert set(vars(rec)) == set(names)  # every field set, nothing else
            twin = type(rec)(**{n: getattr(rec, n) for n in names})  # the regular constructor
            assert rec == twin and hash(rec) == hash(twin) and repr(rec) == repr(twin)
            with pytest.raises(dataclasses.FrozenInstanceError):
                setattr(rec, names[0], None)
        seen += len(snap.busy)
        snap = sim.step(policy.allocate(snap))


def test_task_status_array_follows_the_episode(make_scenario):
    inst = make_scenario([(0, 0, [5], 1.0, 0.0)], [(1, 0, [1], 5.0, 0.0), (2, 0, [1], 5.0, 9.0)])
    sim = Simulator(inst)
    sim.reset()
    assert sim.t_status.dtype == np.int8 and sim.t_status.tolist() == [1, 0]  # open, unreleased
    sim.step({"A0": ["T0"]})
    assert sim.t_status.tolist() == [3, 1]  # done; released at t = 9


def test_robot_state_is_the_public_read_model(make_instance):
    """What the gym env and the renderer read of a robot, through one public view."""
    from mrta_opt.dynamic.policies import AuctionPolicy
    from mrta_opt.dynamic.snapshot import RobotState

    inst = make_instance(8, 3, seed=5)
    sim = Simulator(inst)
    snap = sim.reset()
    assert not any(sim.robot_state(i).deployed for i in range(inst.m))
    alloc = AuctionPolicy().allocate(snap)
    sim.step(alloc)
    states = [sim.robot_state(i) for i in range(inst.m)]
    assert all(isinstance(s, RobotState) for s in states)
    assert alloc and all(states[inst.robot_index(r)].deployed for r in alloc)
    assert all(len(s.position) == 2 and len(s.remaining) == inst.k for s in states)
    with pytest.raises(AttributeError):
        states[0].status = 0  # frozen
