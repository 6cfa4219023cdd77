"""Behaviour of the heuristic solvers: greedy, GA, PSO, auction and CBBA."""

from __future__ import annotations

import numpy as np
import pytest

from mrta_opt.evaluator import evaluate_indices, objective
from mrta_opt.instance import Instance
from mrta_opt.solvers.auction import AuctionSolver
from mrta_opt.solvers.cbba import CbbaSolver, decide, LEAVE, RESET, UPDATE
from mrta_opt.solvers.ga import GaSolver
from mrta_opt.solvers.greedy import GreedySolver
from mrta_opt.solvers.pso import PsoSolver
from mrta_opt.solvers.run import solve
from tests.solvers.instances import cluster_instance

SHORT_GA = {"generations": 40}
SHORT_PSO = {"iterations": 40}


# ------------------------------------------------------------------- greedy
def test_greedy_opens_an_idle_robot_with_a_seed_bundle():
    inst = cluster_instance()
    with_bundles = GreedySolver().solve(inst, time_limit=5, seed=0, params={"local_search": False})
    assert sorted(with_bundles.routes[1]) == [2, 3, 4]
    single = GreedySolver().solve(inst, time_limit=5, seed=0, params={"local_search": False, "bundles": False})
    assert single.routes[1] == ()  # one task at a time never pays A1's activation
    assert objective(inst, with_bundles.routes) > objective(inst, single.routes)


def test_greedy_local_search_does_not_worsen_the_construction(make_instance):
    inst = make_instance(30, 5, seed=3)
    res = GreedySolver().solve(inst, time_limit=5, seed=0)
    assert objective(inst, res.routes) >= res.info["constructed_value"] - 1e-9
    assert evaluate_indices(inst, res.routes).feasible


def test_greedy_warm_start_keeps_the_initial_plan_as_a_floor(make_instance):
    inst = make_instance(20, 4, seed=5)
    initial = AuctionSolver().solve(inst, time_limit=5, seed=0).routes
    res = GreedySolver().solve(inst, time_limit=5, seed=0, initial=initial, params={"local_search": False})
    assert objective(inst, res.routes) >= objective(inst, initial) - 1e-9
    for r0, r1 in zip(initial, res.routes):
        assert set(r0) <= set(r1)  # construction only adds to the initial plan


# ------------------------------------------------------------------ auction
def test_auction_follows_reward_order():
    # One robot with room for one task. T1 is near (net 9 - 1 = 8) and T0 far (net 10 - 5 = 5):
    # a net-profit greedy would take T1, the auction takes T0 because it is sold first.
    inst = Instance(
        name="order",
        resources=("r",),
        width=10.0,
        height=10.0,
        robot_ids=("A0",),
        robot_pos=np.array([[0.0, 0.0]]),
        capacity=np.array([[1.0]]),
        activation_cost=np.array([0.0]),
        task_ids=("T0", "T1"),
        task_pos=np.array([[5.0, 0.0], [1.0, 0.0]]),
        demand=np.ones((2, 1)),
        reward=np.array([10.0, 9.0]),
    )
    res = AuctionSolver().solve(inst, time_limit=5, seed=0)
    assert res.routes == ((0,),)
    assert [t for t, _ in res.info["awarded"]] == [0, 1]


def test_auction_sells_in_descending_reward_and_idle_bids_pay_activation(make_instance):
    inst = make_instance(25, 4, seed=9)
    res = AuctionSolver().solve(inst, time_limit=5, seed=0)
    sold = [t for t, _ in res.info["awarded"]]
    assert list(inst.reward[sold]) == sorted(inst.reward, reverse=True)
    assert evaluate_indices(inst, res.routes).feasible
    # an idle robot's bid includes its activation cost: a robot whose activation exceeds every
    # reward is never used
    rich = inst.replace(activation_cost=np.array([100.0, 3.0, 3.0, 3.0]))
    res = AuctionSolver().solve(rich, time_limit=5, seed=0)
    assert res.routes[0] == ()


# --------------------------------------------------------------------- CBBA
@pytest.mark.parametrize("graph", ["all", "ring"])
@pytest.mark.parametrize("activation", ["amortised", "first"])
def test_cbba_converges_conflict_free_and_reports_rounds(make_instance, graph, activation):
    inst = make_instance(30, 5, seed=11)
    res = CbbaSolver().solve(inst, time_limit=10, seed=0, params={"graph": graph, "activation": activation})
    assert res.info["converged"]
    assert res.info["rounds"] >= 2  # at least one round of bids plus one that confirms them
    assert res.info["conflicts"] == 0
    assert evaluate_indices(inst, res.routes).feasible
    winners = res.info["winners"]
    for i, r in enumerate(res.routes):
        for j in r:
            assert winners[j] == i  # every served task is served by its agreed winner
        if r:
            assert objective(inst, [r if x == i else () for x in range(inst.m)]) > 0


def test_cbba_ring_needs_more_rounds_than_all_to_all(make_instance):
    inst = make_instance(30, 6, seed=12)
    full = CbbaSolver().solve(inst, time_limit=10, seed=0, params={"graph": "all"})
    ring = CbbaSolver().solve(inst, time_limit=10, seed=0, params={"graph": "ring"})
    assert ring.info["rounds"] >= full.info["rounds"]


def test_cbba_decision_rules_sample():
    si, sk = np.zeros(4), np.zeros(4)
    # sender claims the task with a higher bid than the receiver's own: update
    assert decide(0, 1, 1, 5.0, 0, 3.0, sk, si) == UPDATE
    assert decide(0, 1, 1, 2.0, 0, 3.0, sk, si) == LEAVE
    # sender thinks the receiver wins, receiver thinks the sender does: reset
    assert decide(0, 1, 0, 3.0, 1, 3.0, sk, si) == RESET
    # sender has fresher news about a third robot 2
    assert decide(0, 1, 2, 4.0, -1, 0.0, np.array([0, 0, 5.0, 0]), si) == UPDATE
    assert decide(0, 1, 2, 4.0, -1, 0.0, sk, si) == LEAVE


# ----------------------------------------------------------------- GA / PSO
@pytest.mark.parametrize("cls,short", [(GaSolver, SHORT_GA), (PsoSolver, SHORT_PSO)])
def test_population_methods_improve_on_their_initial_population(make_instance, cls, short):
    inst = make_instance(20, 4, seed=2)
    res = cls().solve(inst, time_limit=30, seed=0, params=short)
    final = objective(inst, res.routes)
    assert final > res.info["initial_best"] + 1e-6
    assert evaluate_indices(inst, res.routes).feasible
    values = [v for _, v in res.trace]
    assert values == sorted(values) and values[-1] == pytest.approx(final)


@pytest.mark.parametrize("cls,short", [(GaSolver, SHORT_GA), (PsoSolver, SHORT_PSO)])
def test_population_methods_same_seed_same_routes(make_instance, cls, short):
    inst = make_instance(16, 3, seed=4)
    a = cls().solve(inst, time_limit=30, seed=7, params=short)
    b = cls().solve(inst, time_limit=30, seed=7, params=short)
    assert a.routes == b.routes and a.info["evaluations"] == b.info["evaluations"]


@pytest.mark.parametrize("name,short", [("ga", SHORT_GA), ("pso", SHORT_PSO)])
def test_population_methods_warm_start_never_lose_the_initial_plan(make_instance, name, short):
    inst = make_instance(24, 4, seed=6)
    initial = GreedySolver().solve(inst, time_limit=5, seed=0).routes
    sol, _ = solve(name, inst, time_limit=30, seed=1, params=short, initial=initial)
    assert sol.objective >= objective(inst, initial) - 1e-6


def test_ga_local_search_option_polishes(make_instance):
    inst = make_instance(20, 4, seed=8)
    plain = GaSolver().solve(inst, time_limit=30, seed=0, params=SHORT_GA)
    polished = GaSolver().solve(inst, time_limit=30, seed=0, params={**SHORT_GA, "local_search": True})
    assert objective(inst, polished.routes) >= objective(inst, plain.routes) - 1e-9


def test_bad_params_are_input_errors():
    from mrta_opt.errors import InputError

    inst = cluster_instance()
    with pytest.raises(InputError):
        GaSolver().solve(inst, time_limit=1, seed=0, params={"mutation": 2.0})
    with pytest.raises(InputError):
        PsoSolver().solve(inst, time_limit=1, seed=0, params={"nonsense": 1})
    with pytest.raises(InputError):
        CbbaSolver().solve(inst, time_limit=1, seed=0, params={"graph": "star"})


# ------------------------------------------------------------- all of them
ALL = ["greedy", "ga", "pso", "auction", "cbba"]
QUICK = {"ga": SHORT_GA, "pso": SHORT_PSO}


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n,m", [(0, 2), (3, 0), (1, 1)])
def test_degenerate_instances(make_instance, name, n, m):
    inst = make_instance(n, m, seed=1)
    sol, res = solve(name, inst, time_limit=5, seed=0, params=QUICK.get(name))
    assert sol.feasible and len(res.routes) == m


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("seed,k,closed", [(21, 1, False), (22, 2, True), (23, 3, False)])
def test_feasible_and_positive_on_random_instances(make_instance, name, seed, k, closed):
    inst = make_instance(25, 4, k=k, seed=seed, return_to_start=closed)
    sol, res = solve(name, inst, time_limit=10, seed=seed, params=QUICK.get(name))
    assert sol.feasible
    assert sol.objective > 0  # every fixture instance has profitable tasks
    for i, r in enumerate(res.routes):
        if r:  # no solver keeps a robot that loses money
            assert objective(inst, [r if x == i else () for x in range(inst.m)]) > 0
