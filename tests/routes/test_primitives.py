"""Route primitives: the one distance rule, Held–Karp over every subset, a kit whose closed
routes end elsewhere than they start."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mrta_opt.routes import held_karp
from mrta_opt.distance import leg, legs, point_path
from mrta_opt.routes.exact_order import path_length
from mrta_opt.routes.kit import RouteKit


@pytest.mark.parametrize("rounding", ["none", "nint"])
def test_scalar_and_matrix_legs_agree_with_the_instance(make_instance, rounding):
    inst = make_instance(7, 3, seed=4).replace(distance_rounding=rounding)
    d = legs(inst.robot_pos, inst.task_pos, rounding)
    assert np.array_equal(d, inst.robot_task_dist)
    assert all(
        leg(inst.robot_pos[i], inst.task_pos[j], rounding) == d[i, j] for i in range(inst.m) for j in range(inst.n)
    )
    if rounding == "nint":
        assert np.array_equal(d, np.floor(d)) and leg((0, 0), (1.5, 0), "nint") == 2.0


@pytest.mark.parametrize("closed", [False, True])
def test_held_karp_gives_every_subsets_shortest_path(closed):
    rng = np.random.default_rng(3)
    pts, start = rng.uniform(0, 10, (6, 2)), rng.uniform(0, 10, 2)
    d, s, e = point_path(pts, start, start if closed else None)
    start_leg, dist = legs(start, pts)[0], legs(pts, pts)
    dp = held_karp.table(start_leg, dist)
    lengths = held_karp.lengths(dp, start_leg, closed)
    for mask in range(1 << 6):
        tasks = [j for j in range(6) if mask >> j & 1]
        best = min(path_length(d, s, e, list(p)) for p in itertools.permutations(tasks)) if tasks else 0.0
        order = held_karp.order(dp, dist, start_leg, mask, closed)
        assert sorted(order) == tasks
        assert lengths[mask] == pytest.approx(best) and path_length(d, s, e, order) == pytest.approx(best)


def test_closed_routes_can_end_at_another_point(make_instance):
    inst = make_instance(5, 2, seed=6, return_to_start=True)
    ends = np.array([[0.0, 0.0], inst.robot_pos[1]])
    kit, plain = RouteKit(inst, ends=ends), RouteKit(inst)
    route = [0, 3, 1]
    assert kit.length(1, route) == pytest.approx(plain.length(1, route))  # its end is its start
    back = legs(inst.task_pos[1], ends[0])[0, 0]
    out = inst.robot_task_dist[0, 0] + inst.task_task_dist[0, 3] + inst.task_task_dist[3, 1]
    assert kit.length(0, route) == pytest.approx(out + back)
    assert kit.best_insertion(0, [], 2)[0] == pytest.approx(
        inst.robot_task_dist[0, 2] + legs(inst.task_pos[2], ends[0])[0, 0] - legs(inst.robot_pos[0], ends[0])[0, 0]
    )
