"""mrta_opt.dynamic.bound: the episode upper bound (static relaxation) and its choice of bound."""

from __future__ import annotations

import warnings

import pytest

import mrta_opt.solvers.bound as relaxation
from mrta_opt.dynamic.bound import feasible_value, static_relaxation, trivial_bound, upper_bound
from mrta_opt.dynamic.policies import AuctionPolicy, NearestPolicy
from mrta_opt.dynamic.scenario import staggered_arrivals
from mrta_opt.dynamic.simulator import simulate
from mrta_opt.solvers.run import solve
from tests.conftest import random_instance


def _scenario(seed=3, n=14, m=4):
    return staggered_arrivals(random_instance(n, m, seed=seed), interval=20.0, batch=(1, 2), seed=seed)


def test_colgen_bound_of_the_static_relaxation_is_used_above_the_exact_sizes():
    inst = _scenario()
    b = upper_bound(inst, time_limit=60.0, exact_max_tasks=0)
    assert b.kind == "colgen" and b.source == "column generation"
    opt = solve("milp", static_relaxation(inst), time_limit=120)[0].objective
    assert opt - 1e-6 <= b.value <= trivial_bound(inst) + 1e-9
    for pol in (AuctionPolicy(), NearestPolicy()):
        assert simulate(inst, pol).return_ <= b.value + 1e-6


def test_a_wrong_bound_is_ignored_even_when_it_is_the_first(monkeypatch):
    # regression: ``credible and best is None or value < best.value`` raised on best = None and
    # adopted a bound below a feasible value whenever one was already there
    inst = _scenario(seed=5)
    floor = feasible_value(static_relaxation(inst))
    assert floor > 1.0
    monkeypatch.setattr(relaxation, "upper_bound", lambda _inst: floor - 1.0)
    for colgen in (False, True):
        with pytest.warns(RuntimeWarning, match="below a feasible value"):
            b = upper_bound(inst, exact=(), colgen=colgen, time_limit=60.0)
        assert b.kind != "relaxation" and b.value >= floor


def test_exact_optimum_first_when_small():
    inst = _scenario(seed=2, n=7, m=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        b = upper_bound(inst, time_limit=30.0)
    assert b.kind == "optimum" and b.source == "brute-force"
    assert b.value <= upper_bound(inst, exact=(), time_limit=60.0).value + 1e-6  # bounds bound the optimum
