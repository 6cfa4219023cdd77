"""Held–Karp equals brute force; its edge cases (no torch needed)."""

import itertools

import numpy as np
import pytest

from learned.three_layer.sequence.held_karp import held_karp, path_length
from mrta_opt.errors import InputError


@pytest.mark.parametrize("closed", [False, True])
@pytest.mark.parametrize("n", range(1, 8))
def test_matches_brute_force(n, closed):
    rng = np.random.default_rng([n, closed])
    for _ in range(3 if n < 7 else 1):
        start, tasks = rng.random(2) * 20, rng.random((n, 2)) * 20
        length, order = held_karp(start, tasks, closed)
        best = min(path_length(start, tasks, p, closed) for p in itertools.permutations(range(n)))
        assert sorted(order) == list(range(n))
        assert length == pytest.approx(best, abs=1e-9)
        assert path_length(start, tasks, order, closed) == pytest.approx(length, abs=1e-12)


def test_float32_table_still_optimal_order():
    # n = 17 uses the float32 table; the returned length is recomputed in float64 and must not
    # be beaten by any local 2-swap of the returned order.
    rng = np.random.default_rng(3)
    start, tasks = rng.random(2) * 20, rng.random((17, 2)) * 20
    length, order = held_karp(start, tasks)
    for i, j in itertools.combinations(range(17), 2):
        other = list(order)
        other[i], other[j] = other[j], other[i]
        assert path_length(start, tasks, other) >= length - 1e-4


def test_collinear_open_path_goes_one_way():
    start = [0.0, 0.0]
    tasks = np.array([[3.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    assert held_karp(start, tasks) == (pytest.approx(3.0), [1, 2, 0])
    assert held_karp(start, tasks, closed=True)[0] == pytest.approx(6.0)


def test_edge_cases():
    assert held_karp([1.0, 1.0], np.zeros((0, 2))) == (0.0, [])
    assert held_karp([0.0, 0.0], [[3.0, 4.0]]) == (pytest.approx(5.0), [0])
    with pytest.raises(InputError, match="task_xy"):
        held_karp([0.0, 0.0], np.zeros((21, 2)))


def test_baselines_are_permutations_and_never_beat_the_optimum():
    from learned.three_layer.sequence.evaluate import evaluate, markdown, nearest_neighbour, two_opt

    rng = np.random.default_rng(5)
    for closed in (False, True):
        start, tasks = rng.random(2) * 20, rng.random((9, 2)) * 20
        nn = nearest_neighbour(start, tasks)
        polished = two_opt(start, tasks, nn, closed)
        assert sorted(polished) == list(range(9))
        assert path_length(start, tasks, polished, closed) <= path_length(start, tasks, nn, closed) + 1e-12
        assert path_length(start, tasks, polished, closed) >= held_karp(start, tasks, closed)[0] - 1e-9
    rows = evaluate(None, [4, 6], count=5, closed=False)
    assert [r["n"] for r in rows] == [4, 6]
    assert all(0 <= r["NN + 2-opt"] <= r["nearest neighbour"] for r in rows)
    assert "| 6 | 5 |" in markdown(rows, "cmd")
