"""The learned solvers under a binding time limit (break-it pass, HIGH: nco and nco+ls were
still running at 150 s on n = 10 000 for a 2 s limit; three-layer took 3.3 s for 1 s at
n = 2 000 and ~47 s for 2 s at n = 10 000): nco's decoder stops at the deadline with feasible
partial routes; nco's encoder and three-layer's first candidate (which cannot stop half-way)
are not started when they would outrun the limit, and the solvers then return the cheap first
plan and say they stopped."""

import time

import numpy as np

from mrta_opt.evaluator import evaluate_indices
from mrta_opt.generate import generate
from mrta_opt.solvers.run import solve
from learned.nco.infer import decode, encode_many
from learned.nco.plugin import NcoParams, encode_estimate, load, plan
from learned.three_layer.plugin import select_estimate

SLACK = lambda limit: limit * 1.1 + 0.5  # noqa: E731


def test_decode_stops_at_the_deadline_with_feasible_routes():
    inst = generate("uniform", n=60, m=6, k=3, seed=2)
    model, weights = load("")
    enc, pre = encode_many(model, inst, [0])
    full = decode(enc, pre, weights, which=np.zeros(1, int), sample=np.zeros(1, bool))
    none = decode(
        enc, pre, weights, which=np.zeros(1, int), sample=np.zeros(1, bool), deadline=time.perf_counter() - 1.0
    )
    assert none == [[[] for _ in range(6)]]
    assert any(full[0]) and evaluate_indices(inst, full[0]).feasible
    again = decode(
        enc, pre, weights, which=np.zeros(1, int), sample=np.zeros(1, bool), deadline=time.perf_counter() + 3600
    )
    assert again == full  # a deadline that does not bind changes nothing


def test_plan_does_not_start_an_encoder_that_would_outrun_the_limit():
    inst = generate("uniform", n=2000, m=40, k=3, seed=0)
    p = NcoParams()
    assert encode_estimate(inst, p) > 2.0
    routes, info = plan(inst, p, 0, deadline=time.perf_counter() + 1.0)
    assert routes is None and info["stopped"] == "time_limit" and info["rollouts"] == 0


def test_nco_solvers_on_a_large_instance_return_a_plan_in_time():
    inst = generate("uniform", n=2000, m=40, k=3, seed=0)
    for name in ("nco", "nco+ls"):
        sol, res = solve(name, inst, time_limit=1.0, seed=0)
        assert sol.runtime_s <= SLACK(1.0), (name, sol.runtime_s)
        assert sol.feasible and sol.objective > 0 and res.info["stopped"] == "time_limit"


def test_nco_without_a_binding_limit_is_unchanged():
    inst = generate("uniform", n=20, m=4, k=3, seed=5)
    routes, info = plan(inst, NcoParams(), 0)
    sol, res = solve("nco", inst, time_limit=60.0, seed=0)
    assert [list(r) for r in res.routes] == routes and "stopped" not in res.info


def test_three_layer_solvers_on_a_large_instance_return_a_plan_in_time():
    inst = generate("uniform", n=2000, m=40, k=3, seed=0)
    assert select_estimate(inst) > 2.0
    for name in ("three-layer", "three-layer+ls", "three-layer-distance"):
        sol, res = solve(name, inst, time_limit=1.0, seed=0)
        assert sol.runtime_s <= SLACK(1.0), (name, sol.runtime_s)
        assert sol.feasible and sol.objective > 0 and res.info["stopped"] == "time_limit"


def test_three_layer_without_a_binding_limit_does_not_say_stopped():
    inst = generate("paper-static", n=20, m=5, seed=1)
    _, res = solve("three-layer", inst, time_limit=60.0, seed=0)
    assert "stopped" not in res.info and "skipped" not in res.info and any(res.routes)
