"""Integer scaling for the VRP engines and the float re-check of their plans."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from mrta_opt.evaluator import route_value
from mrta_opt.solvers.scaling import ScalingWarning, drop_unprofitable, scale_instance


def test_money_terms_scaled_and_rounded(make_instance):
    inst = make_instance(8, 3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ScalingWarning)
        sc = scale_instance(inst, 1000.0)
    assert sc.scale == 1000.0
    assert sc.start_task.dtype == np.int64 and sc.start_task.shape == (3, 8)
    assert np.abs(sc.task_task / 1000.0 - inst.task_task_dist).max() <= 0.0005 + 1e-12
    assert np.array_equal(sc.reward, np.rint(inst.reward * 1000).astype(np.int64))
    assert np.array_equal(sc.activation, np.rint(inst.activation_cost * 1000).astype(np.int64))
    assert sc.money_error < 1e-3 * inst.reward.sum()


def test_exact_terms_use_the_smallest_exact_factor(make_instance):
    inst = make_instance(6, 2).replace(
        distance_rounding="nint", reward=np.arange(6.0), activation_cost=np.array([1.0, 2.0])
    )
    sc = scale_instance(inst, 1000.0)
    assert sc.scale == 1.0 and sc.money_error == 0.0
    assert np.array_equal(sc.task_task, inst.task_task_dist.astype(np.int64))
    assert scale_instance(inst, 1000.0, exact=False).scale == 1000.0


def test_coarse_scale_warns(make_instance):
    inst = make_instance(8, 3)
    with pytest.warns(ScalingWarning, match="may change the best plan"):
        scale_instance(inst, 1.0)


def test_fractional_demands_get_their_own_factor(make_instance):
    inst = make_instance(4, 2, k=2)
    inst = inst.replace(
        demand=np.array([[0.5, 1], [0.25, 2], [1.0, 0], [0.0, 3]]), capacity=np.array([[1.5, 4], [0.75, 2]])
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", ScalingWarning)
        sc = scale_instance(inst)
    assert sc.demand_scale.tolist() == [100, 1]
    assert sc.demand[:, 0].tolist() == [50, 25, 100, 0]
    assert sc.capacity[:, 0].tolist() == [150, 75]


def test_unrepresentable_demands_round_up_capacities_down(make_instance):
    inst = make_instance(2, 1, k=1).replace(demand=np.array([[1 / 3], [2 / 3]]), capacity=np.array([[1.0]]))
    with pytest.warns(ScalingWarning, match="rounded up"):
        sc = scale_instance(inst)
    f = int(sc.demand_scale[0])
    assert sc.demand[:, 0].tolist() == [int(np.ceil(f / 3)), int(np.ceil(2 * f / 3))]
    assert sc.capacity[0, 0] == f
    # Conservative: the two tasks no longer fit together in integers (they do in floats).
    assert sc.demand[:, 0].sum() > sc.capacity[0, 0]


def test_drop_unprofitable_empties_only_losing_routes(make_instance):
    inst = make_instance(6, 3)
    reward = inst.reward.copy()
    reward[3] = 0.0  # robot 1's only task is worthless: its route can only lose money
    reward[[0, 1, 2]] = 100.0  # robot 0's route clearly pays
    inst = inst.replace(reward=reward)
    routes = [[0, 1, 2], [3], [4, 5]]
    out = drop_unprofitable(inst, routes)
    assert route_value(inst, 1, [3]) < 0
    assert out[0] == (0, 1, 2) and out[1] == ()
    assert out[2] == ((4, 5) if route_value(inst, 2, [4, 5]) >= 0 else ())
    # Short input is padded to one route per robot.
    assert drop_unprofitable(inst, [[0]]) == ((0,), (), ())


def _far(make_instance):
    """Valid (every number within the instance limit), yet a leg costs 1e12 x 1.4e12."""
    inst = make_instance(5, 2)
    return inst.replace(
        width=1e12,
        height=1e12,
        distance_cost=1e12,
        robot_pos=inst.robot_pos * 1e12 / max(inst.width, inst.height),
        task_pos=inst.task_pos * 1e12 / max(inst.width, inst.height),
    )


def test_terms_beyond_int64_are_refused_not_wrapped(make_instance):
    # issue 15 item 16: the int64 cast wrapped such terms round (OR-Tools then aborted with
    # SIGABRT, PyVRP ran past its limit); now one InputError naming the term
    from mrta_opt.errors import InputError

    with pytest.raises(InputError, match=r"^distance_cost x leg robots\[0\] - tasks\[0\]: .*beyond int64"):
        scale_instance(_far(make_instance))
    inst = make_instance(5, 2).replace(reward=np.full(5, 1e12), distance_rounding="nint")
    with pytest.raises(InputError, match=r"^tasks\[0\]\.reward: scaled by 1e\+08"):
        scale_instance(inst, 1e8, exact=False)
    # each reward fits, their sum over a plan does not
    many = make_instance(12, 2).replace(reward=np.full(12, 1e12))
    with pytest.raises(InputError, match="^instance: .*could sum"):
        scale_instance(many, 1e6, exact=False)
    # capacities scaled by 10**6 (a demand of 1e-7 is never integral): each fits, the demands' sum not
    big = make_instance(12, 2)
    demand = np.full((12, big.k), 1e12)
    demand[0] = 1e-7
    cap = np.full((2, big.k), 1e12)
    with pytest.raises(InputError, match=r"^resources\[0\]: .*sum past int64"), warnings.catch_warnings():
        warnings.simplefilter("ignore", ScalingWarning)
        scale_instance(big.replace(demand=demand, capacity=cap, reward=np.ones(12)))


@pytest.mark.parametrize("solver", ["ortools", "pyvrp"])
def test_integer_engines_refuse_an_instance_that_does_not_fit(make_instance, solver):
    from mrta_opt.errors import InputError
    from mrta_opt.solvers.run import solve

    with pytest.raises(InputError, match="beyond int64"):
        solve(solver, _far(make_instance), time_limit=2.0, seed=0)


def _fits_only_after_rounding():
    """One robot, capacity 1; three tasks of demand 0.3333334 (together 1.0000002 > 1, beyond the
    evaluator's 1e-9 slack, but 0.999999 once rounded to the nearest 1e-6; any two fit), rich
    enough that every solver wants all three."""
    from mrta_opt.instance import Instance

    return Instance(
        name="fractional",
        resources=("r",),
        width=10.0,
        height=10.0,
        robot_ids=("A0",),
        robot_pos=np.array([[0.0, 0.0]]),
        capacity=np.array([[1.0]]),
        activation_cost=np.array([1.0]),
        task_ids=("a", "b", "c"),
        task_pos=np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]),
        demand=np.full((3, 1), 0.3333334),
        reward=np.full(3, 10.0),
    )


@pytest.mark.parametrize("solver", ["cpsat", "ortools", "pyvrp"])
def test_integer_adapters_never_pack_what_fits_only_after_rounding(solver):
    from mrta_opt.solvers.run import solve

    inst = _fits_only_after_rounding()
    sc = scale_instance(inst)
    assert sc.demand[:, 0].sum() > sc.capacity[0, 0]  # rounded up: the three do not fit
    params = {"deterministic_time": 5.0} if solver == "cpsat" else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScalingWarning)  # lossy demands are expected here
        sol, res = solve(solver, inst, time_limit=5, seed=0, params=params)
    assert sol.feasible and sol.objective == pytest.approx(20.0 - 1.0 - 2.0)  # two tasks, path 2
    if res.optimal:
        assert res.bound >= sol.objective - 1e-9
