"""Branch-and-price (``bnp``) certified against ``milp`` and brute force, a CVRPLIB optimum at
K = 1 with closed routes, warm starts, time-limited results and parameter checks."""

from __future__ import annotations

import json
import time

import pytest

from mrta_opt.budget import PROMISE
from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate_indices
from mrta_opt.instance import Instance
from mrta_opt.solvers import registry
from mrta_opt.solvers.colgen.bnp import BnpParams, BnpSolver
from mrta_opt.solvers.run import solve
from tests.conftest import ROOT, random_instance

LIMIT = 300.0  # generous: these runs prove optimality in seconds
NO_PYVRP = {"pyvrp": False}


def _bnp(inst, **params):
    sol, res = solve("bnp", inst, time_limit=LIMIT, params={**NO_PYVRP, **params})
    assert evaluate_indices(inst, res.routes).feasible
    return sol, res


#: (n, m, k, seed, return_to_start, identical robots); the ones marked need branching
#: (their root LP is fractional: a bound above the optimum)
CASES = [
    (10, 3, 2, 4, False, False),
    (10, 3, 2, 6, False, True),
    (10, 3, 2, 12, False, True),
    (10, 3, 2, 30, False, True),
    (11, 3, 2, 5, True, False),
    (12, 4, 3, 8, True, False),
]


@pytest.mark.parametrize("n,m,k,seed,rts,ident", CASES)
def test_bnp_matches_milp(n, m, k, seed, rts, ident):
    inst = random_instance(n, m, k=k, seed=seed, return_to_start=rts, identical_robots=ident)
    milp, mres = solve("milp", inst, time_limit=LIMIT)
    assert mres.optimal
    sol, res = _bnp(inst)
    assert res.optimal and sol.optimal
    assert sol.objective == pytest.approx(milp.objective, rel=1e-6, abs=1e-6)
    assert res.bound == pytest.approx(sol.objective, rel=1e-6, abs=1e-6)


def test_bnp_branches_when_the_root_is_fractional():
    inst = random_instance(10, 3, k=2, seed=12, identical_robots=True)
    sol, res = _bnp(inst)
    assert res.optimal and res.info["nodes"] > 1
    assert res.info["root_bound"] > sol.objective + 1e-3  # the root LP alone proves nothing


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bnp_matches_brute_force(seed):
    inst = random_instance(8, 3, k=3, seed=seed, return_to_start=seed == 1, identical_robots=seed == 2)
    bf, _ = solve("brute-force", inst, time_limit=LIMIT)
    sol, res = _bnp(inst)
    assert res.optimal and sol.objective == pytest.approx(bf.objective, rel=1e-6, abs=1e-6)


def test_cvrplib_p_n16_k8_published_optimum():
    path = ROOT / "instances" / "cvrplib" / "P-n16-k8.json"
    best = json.loads((path.parent / "best_known.json").read_text())["P-n16-k8"]
    inst = Instance.load(path)
    assert inst.k == 1 and inst.return_to_start
    sol, res = solve("bnp", inst, time_limit=LIMIT)  # with the PyVRP warm start
    assert res.optimal
    assert sol.objective == pytest.approx(best["objective"], abs=1e-6)
    assert sol.distance_cost == pytest.approx(best["distance"], abs=1e-6)


def test_warm_start_is_kept_and_time_limit_result_is_consistent():
    inst = random_instance(12, 3, k=2, seed=8, return_to_start=True)
    milp, _ = solve("milp", inst, time_limit=LIMIT)
    initial = [[int(inst.task_index(t)) for t in milp.routes[r]] for r in inst.robot_ids]
    sol, res = solve("bnp", inst, time_limit=LIMIT, params=NO_PYVRP, initial=initial)
    assert res.optimal and sol.objective == pytest.approx(milp.objective, abs=1e-6)
    assert res.trace[0][1] >= milp.objective - 1e-6  # the warm start is the first incumbent
    # cut short: a feasible incumbent, a bound above it, the gap between them
    sol, res = solve("bnp", random_instance(40, 6, k=3, seed=5), time_limit=0.3, params=NO_PYVRP)
    assert res.bound >= sol.objective - 1e-9
    if not res.optimal:
        assert res.info["gap"] == pytest.approx((res.bound - sol.objective) / abs(sol.objective))


def test_registered_and_params_checked():
    assert isinstance(registry.get("bnp"), BnpSolver)
    with pytest.raises(InputError, match="params.rel_gap"):
        solve("bnp", random_instance(4, 2), time_limit=1, params={"rel_gap": "x"})
    with pytest.raises(InputError):
        solve("bnp", random_instance(4, 2), time_limit=1, params={"rel_gap": 2.0})
    with pytest.raises(InputError, match="params.nope"):
        solve("bnp", random_instance(4, 2), time_limit=1, params={"nope": 1})
    assert BnpSolver().supports(random_instance(5, 2), BnpParams(max_tasks=4)) is not None


def test_empty_instances():
    inst = random_instance(0, 2)
    sol, res = _bnp(inst)
    assert res.optimal and sol.objective == 0.0


# --- a gap tolerance stops the search but never certifies it (tolerances.proven)


@pytest.mark.parametrize("params", [{"abs_gap": 1e300}, {"rel_gap": 0.5}, {"rel_gap": 0.05}])
def test_a_gap_tolerance_keeps_the_proven_bound(params):
    inst = random_instance(10, 3, k=2, seed=12, identical_robots=True)  # greedy 23.92, optimum 29.46
    milp, mres = solve("milp", inst, time_limit=LIMIT)
    assert mres.optimal
    sol, res = _bnp(inst, **params)
    assert res.bound >= milp.objective - 1e-6  # the proven bound, never the incumbent
    assert sol.objective < milp.objective - 1e-3  # the gap closed on a worse plan ...
    assert not res.optimal and not sol.optimal and res.info["status"] == "gap limit"  # ... which is no proof
    assert res.info["gap"] == pytest.approx((res.bound - sol.objective) / abs(sol.objective))


def test_tiny_n6_s0_with_an_unbounded_abs_gap():
    """The reported case: abs_gap = 1e300 marked greedy's 15.04 optimal; cpsat proves 20.49."""
    inst = Instance.load(ROOT / "instances" / "tiny" / "uniform-n6-m2-k3-s0.json")
    opt, ores = solve("brute-force", inst, time_limit=LIMIT)
    assert ores.optimal and opt.objective == pytest.approx(20.4895, abs=1e-4)
    sol, res = _bnp(inst, abs_gap=1e300)  # no PyVRP: greedy's 15.04 is the incumbent
    assert sol.objective == pytest.approx(15.0423, abs=1e-4)
    assert not sol.optimal and res.bound >= opt.objective - 1e-6


#: The optimum of paper-static s0, proved by bnp and milp (reports/bnp/table.md).
PAPER_S0 = 275.2317688671299


@pytest.mark.slow  # about 20 s on a loaded 2-core box
def test_paper_static_s0_with_a_5_percent_gap_reports_its_proven_bound():
    inst = Instance.load(ROOT / "instances" / "paper-static" / "paper-static-n40-m8-k3-s0.json")
    sol, res = solve("bnp", inst, time_limit=LIMIT, params={"rel_gap": 0.05})
    assert res.bound >= PAPER_S0 - 1e-6
    if sol.optimal:
        assert sol.objective == pytest.approx(PAPER_S0, abs=1e-6)
    else:
        assert res.bound > sol.objective + 1e-6 and res.info["status"] == "gap limit"


# --- the time limit holds at every size bnp accepts (issue: 8.8-10.8 s on 1-2 s at n = 200)


def test_time_limit_holds_at_n200():
    from mrta_opt.generate import generate

    inst = generate("uniform", n=200, m=20, k=3, seed=0)
    assert BnpSolver().supports(inst) is None  # within the default max_tasks
    limit = 2.0
    t0 = time.perf_counter()
    sol, res = solve("bnp", inst, time_limit=limit, seed=0)
    assert time.perf_counter() - t0 <= PROMISE.allowed(limit)  # the solver contract
    assert sol.feasible and not res.optimal and res.bound >= sol.objective


def test_supports_refuses_pricing_tables_too_large():
    from mrta_opt.generate import generate

    inst = generate("uniform", n=200, m=20, k=3, seed=0)
    reason = BnpSolver().supports(inst, BnpParams(max_table_mib=1.0))
    assert reason is not None and "params.max_table_mib" in reason and "MiB" in reason
    # n = 2 000 (max_tasks raised) took 40 s and 16 GB: refused at the default table budget
    big = generate("uniform", n=2000, m=20, k=3, seed=0)
    assert "max_table_mib" in BnpSolver().supports(big, BnpParams(max_tasks=5000))
    with pytest.raises(InputError, match="max_table_mib"):
        solve("bnp", random_instance(4, 2), time_limit=1, params={"max_table_mib": 0})
