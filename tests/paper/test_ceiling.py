"""The distance-blind ceiling (learned/experiments/ceiling.py): the eq.-13 MILP against brute
force, the ordered score against the evaluator, the distance-blind allocation against the exact
optimum, L(k), and the report rows built from ceiling.csv."""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrta_opt.evaluator import evaluate_indices, route_length
from mrta_opt.instance import Instance
from mrta_opt.solvers.run import solve
from paper import ceiling as C

ROOT = Path(__file__).resolve().parents[2]
TINY = sorted((ROOT / "instances" / "tiny").glob("uniform-n6-*.json"))[:3]
P = C.CeilingParams(samples=50, time_limit=30.0)


def _hand() -> Instance:
    """2 robots, 4 tasks, 1 resource: robot A (capacity 5, cost 3), robot B (capacity 4, cost 1);
    tasks t0..t3 demand 3, 2, 2, 4 with rewards 6, 5, 4, 9."""
    return Instance.from_dict(
        {
            "format": "mrta-instance/1",
            "name": "hand",
            "resources": ["r0"],
            "map": {"width": 10.0, "height": 10.0},
            "distance_cost": 1.0,
            "return_to_start": False,
            "robots": [
                {"id": "A", "position": [0, 0], "capacity": [5], "activation_cost": 3.0},
                {"id": "B", "position": [9, 9], "capacity": [4], "activation_cost": 1.0},
            ],
            "tasks": [
                {"id": f"t{j}", "position": pos, "demand": [d], "reward": r}
                for j, (pos, d, r) in enumerate(
                    [([1, 0], 3, 6.0), ([0, 1], 2, 5.0), ([8, 9], 2, 4.0), ([5, 5], 4, 9.0)]
                )
            ],
        }
    )


def _brute_eq13(inst: Instance) -> float:
    best = 0.0
    for assign in itertools.product(range(-1, inst.m), repeat=inst.n):
        sets = [[j for j in range(inst.n) if assign[j] == i] for i in range(inst.m)]
        if all(np.all(inst.demand[s].sum(0) <= inst.capacity[i] + 1e-9) for i, s in enumerate(sets) if s):
            best = max(best, C.eq13_value(inst, sets))
    return best


@pytest.mark.parametrize("name", ["hand", *[p.name for p in TINY]])
def test_eq13_milp_matches_brute_force(name):
    inst = _hand() if name == "hand" else Instance.load(ROOT / "instances" / "tiny" / name)
    a = C.eq13_optimal_allocation(inst, P)
    assert a.status == "Optimal"
    assert math.isclose(C.eq13_value(inst, a.sets), _brute_eq13(inst), abs_tol=1e-6)
    assert math.isclose(a.milp_value, _brute_eq13(inst), abs_tol=1e-6)


def test_hand_instance_eq13_value():
    # by hand: B (capacity 4, cost 1) takes t3 (9 − 1 = 8); A (capacity 5, cost 3) takes t0 + t1
    # (6 + 5 − 3 = 8): 16; t2 then fits neither. Any other split is lower (the brute force agrees).
    assert math.isclose(_brute_eq13(_hand()), 16.0)
    assert math.isclose(C.eq13_optimal_allocation(_hand(), P).milp_value, 16.0, abs_tol=1e-6)


@pytest.mark.parametrize("path", TINY, ids=lambda p: p.name)
def test_ordered_score_is_the_evaluators_with_the_shortest_order(path):
    inst = Instance.load(path)
    a = C.eq13_optimal_allocation(inst, P)
    routes = C.ordered_routes(inst, a.sets)
    assert [sorted(r) for r in routes] == [sorted(s) for s in a.sets]
    assert C.score(inst, a.sets) == evaluate_indices(inst, routes).objective
    for i, r in enumerate(routes):
        shortest = min((route_length(inst, i, perm) for perm in itertools.permutations(r)), default=0.0)
        assert math.isclose(route_length(inst, i, r), shortest, rel_tol=1e-9, abs_tol=1e-9)


@pytest.mark.parametrize("path", TINY, ids=lambda p: p.name)
def test_distance_blind_and_eq13_never_beat_the_optimum(path):
    inst = Instance.load(path)
    res, _ = solve("brute-force", inst, time_limit=30.0, seed=0)
    assert res.optimal
    blind = C.best_distance_blind_allocation(inst, params=P)
    a = C.eq13_optimal_allocation(inst, P)
    best = C.eq13_best_case(inst, a.milp_value, P)
    assert best is not None
    for sets in (blind.sets, a.sets, best.sets):
        assert C.score(inst, sets) <= res.objective + 1e-6
    # the best case keeps eq. 13's optimum and is at least the neutral tie-break's eq. 4
    assert math.isclose(C.eq13_value(inst, best.sets), a.milp_value, abs_tol=1e-5)
    assert C.score(inst, best.sets) >= C.score(inst, a.sets) - 1e-6


def test_distance_blind_objective_is_its_expected_value():
    inst = Instance.load(TINY[0])
    L = C.path_lengths_for(inst, P)
    b = C.best_distance_blind_allocation(inst, L, P)
    expected = sum(
        inst.reward[list(s)].sum() - inst.activation_cost[i] - inst.distance_cost * L(len(s))
        for i, s in enumerate(b.sets)
        if s
    )
    assert math.isclose(b.milp_value, expected, abs_tol=1e-6)


def test_path_lengths_increase_in_k_and_are_seeded():
    L = C.expected_path_lengths(20.0, 20.0, 6, samples=200, seed=3)
    assert L.mean[0] == 0.0 and np.all(np.diff(L.mean) > 0)
    assert np.all(L.se[1:] > 0) and L.samples == 200
    again = C.expected_path_lengths(20.0, 20.0, 6, samples=200, seed=3)
    assert np.array_equal(L.mean, again.mean)
    # one task: the mean distance between two uniform points of a 20 x 20 square is 0.5214 * 20
    assert abs(L.mean[1] - 0.5214 * 20) < 4 * L.se[1]
    closed = C.expected_path_lengths(20.0, 20.0, 6, samples=200, seed=3, closed=True)
    assert np.all(closed.mean[1:] > L.mean[1:])


def test_ceiling_module_does_not_import_torch():
    code = "import sys, paper.ceiling; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "False"


def _rows(blind: float) -> list[dict]:
    return [
        {
            "family": "paper-table2",
            "instance": f"i{s}",
            "n": 20,
            "m": 12,
            "eq13_reward": 500.0,
            "eq13_bound": 500.0,
            "eq13_status": "Optimal",
            "eq13_neutral": 60.0 + s,
            "eq13_best_case": 270.0 + s,
            "blind_expected": blind,
            "blind_status": "Optimal",
            "blind": blind + s,
            "reference_kind": "proven",
            "optimum": 280.0 + s,
            "best_known": 280.0 + s,
            "upper_bound": 280.0 + s,
        }
        for s in range(4)
    ]


@pytest.mark.parametrize("blind, verdict", [(100.0, "refuted"), (400.0, "reproduced"), (262.0, "inconclusive")])
def test_claim_row_and_markdown_from_ceiling_csv(tmp_path, blind, verdict):
    L = C.PathLengths(np.array([0.0, 10.0, 18.0]), np.array([0.0, 0.3, 0.4]), 100, False)
    C.write_csvs(tmp_path, _rows(blind), {"paper-table2": L}, P)
    row = C.claim_row(tmp_path)
    assert row is not None and row["verdict"] == verdict and row["id"] == "T2.ceiling"
    text = "\n".join(C.markdown(tmp_path))
    assert "## The distance-blind ceiling" in text and "L(2) = 18.00 ± 0.40" in text
    assert f"| exact optimum | 4 | {281.5:.1f} |" in text


def test_no_ceiling_csv_no_section(tmp_path):
    assert C.claim_row(tmp_path) is None and C.markdown(tmp_path) == []


def test_cli_bad_family_is_one_line(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "paper", "ceiling", "-o", str(tmp_path), "--family", "nope"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert out.returncode == 2
    assert out.stderr.strip() == "error: --family: unknown family 'nope' (known: paper-table2, paper-static)"


@pytest.mark.parametrize("path", TINY, ids=lambda p: p.name)
def test_task_set_models_match_the_assignment_models(path):
    inst = Instance.load(path)
    ts = C.task_sets(inst, P)
    assert ts is not None
    L = C.path_lengths_for(inst, P)
    a, a_sets = C.eq13_optimal_allocation(inst, P), C.eq13_optimal_allocation(inst, P, ts)
    assert math.isclose(a.milp_value, a_sets.milp_value, abs_tol=1e-5)
    b, b_sets = C.best_distance_blind_allocation(inst, L, P), C.best_distance_blind_allocation(inst, L, P, ts)
    assert math.isclose(b.milp_value, b_sets.milp_value, abs_tol=1e-5)
    worst, best = C.eq13_worst_case(inst, a.milp_value, P, ts), C.eq13_best_case(inst, a.milp_value, P, ts)
    assert worst is not None and best is not None
    assert C.score(inst, worst.sets) <= C.score(inst, a_sets.sets) + 1e-6 <= C.score(inst, best.sets) + 2e-6


def test_lengths_beyond_the_cap_are_the_last_estimate():
    L = C.expected_path_lengths(20.0, 20.0, 3, samples=20, seed=0)
    assert L(5) == L(3) and L(2) < L(3)


def test_a_highs_scheduler_sized_by_another_library_does_not_stop_the_milp():
    # HiGHS keeps one thread scheduler per process, sized by the first parallel solve: after cvxpy's
    # HiGHS (the relaxation bound) a model asking threads = 1 failed before it started ("Not Set"),
    # which is how these tests failed after the bench tests in one pytest process. A fresh process
    # fixes the order.
    code = (
        "from mrta_opt.generate import generate; from mrta_opt.instance import Instance; "
        "from mrta_opt.solvers.bound import upper_bound; from paper import ceiling as C; "
        "upper_bound(generate('uniform', n=12, m=3, k=3, seed=0)); "
        "inst = Instance.load('instances/tiny/uniform-n6-m2-k3-s0.json'); "
        "print(C.eq13_optimal_allocation(inst, C.CeilingParams(samples=50, time_limit=30.0)).status)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0 and out.stdout.strip() == "Optimal", out.stderr[-500:]
