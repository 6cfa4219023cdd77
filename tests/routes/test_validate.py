"""The one plan check (mrta_opt.routes.validate) and the runner's warm-start rule built on it."""

from __future__ import annotations

import pytest

from mrta_opt.errors import InputError
from mrta_opt.routes.validate import as_plan, feasible, warm_start
from mrta_opt.solvers.base import SolveResult
from mrta_opt.solvers.greedy import GreedyParams
from mrta_opt.solvers.run import solve


@pytest.mark.parametrize(
    "bad,field",
    [
        ([[0, 0]], "initial[0]"),  # a task twice
        ([[0], [0]], "initial[1]"),  # a task on two robots
        ([[99]], "initial[0]"),  # out of range
        ([[-1]], "initial[0]"),  # negative (would wrap around in numpy)
        ([[1.0]], "initial[0]"),  # not an integer
        ([[], [], [], []], "initial"),  # more routes than robots
    ],
)
def test_malformed_plans_are_one_input_error_naming_the_field(make_instance, bad, field):
    inst = make_instance(6, 3, seed=1)
    with pytest.raises(InputError) as err:
        as_plan(inst, bad)
    assert err.value.field == field
    assert not feasible(inst, bad)


def test_plans_are_padded_and_capacity_decides_feasibility(make_instance):
    inst = make_instance(6, 3, k=1, seed=2)
    assert as_plan(inst, [[1, 0]]) == ((1, 0), (), ())
    over = [list(range(6))]
    assert inst.demand.sum() > inst.capacity[0, 0]  # the fixture's loads: this one is over
    assert not feasible(inst, over) and warm_start(inst, over) is None
    assert warm_start(inst, [[0]]) == ((0,), (), ())


class Recorder:
    """A warm-start solver that records what it is handed."""

    name, description, params_type, warm_start, deterministic = "rec", "records", GreedyParams, True, True

    def __init__(self):
        self.seen = []

    def supports(self, instance, params=None):
        return None

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        self.seen.append(initial)
        return SolveResult(routes=tuple(() for _ in range(instance.m)))


def test_the_runner_checks_the_warm_start_once_for_every_solver(make_instance):
    inst = make_instance(6, 3, k=1, seed=2)
    rec = Recorder()
    solve(rec, inst, time_limit=1, initial=[[2, 1]])
    solve(rec, inst, time_limit=1, initial=[list(range(6))])  # over capacity: ignored
    assert rec.seen == [((2, 1), (), ()), None]
    for name in ("greedy", "ortools", "pyvrp", "ga"):  # once the same one-line error everywhere
        with pytest.raises(InputError, match="appears twice"):
            solve(name, inst, time_limit=1, initial=[[0, 0]])
