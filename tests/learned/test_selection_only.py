"""Individual Selection alone (ablation global_layer = false; learned.selection_only): robots
take turns over one shared pool, so no task reaches two robots, each robot's picks fit, and a
robot stops only when nothing left fits it."""

import numpy as np
import pytest
import torch

from mrta_opt.evaluator import evaluate_indices
from mrta_opt.generate import generate
from learned import checkpoint
from learned.config import TrainConfig
from learned.features import instance_features
from learned.selection_only import sequential_selection


@pytest.fixture(scope="module")
def selector():
    return checkpoint.build_networks(TrainConfig(hidden=16), seed=0)["selector"].eval()


def _features(inst):
    robots, tasks, _ = instance_features(inst, False)
    return torch.as_tensor(robots), torch.as_tensor(tasks)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_task_twice_each_robot_fits_and_stops_only_when_nothing_fits(selector, seed):
    inst = generate("limited-robots", n=30, m=4, k=3, seed=seed)  # demand well above the fleet's capacity
    robots, tasks = _features(inst)
    (selected,), _ = sequential_selection(selector, robots, tasks, 3, greedy=True)
    flat = [j for sel in selected for j in sel]
    assert len(flat) == len(set(flat))  # each task at most once
    assert evaluate_indices(inst, selected).feasible
    taken: set[int] = set()
    for i, sel in enumerate(selected):  # instance order: robot i saw every task robots < i left
        taken.update(sel)
        left = inst.capacity[i] - inst.demand[sel].sum(0)
        rest = [j for j in range(inst.n) if j not in taken]
        assert not any((inst.demand[j] <= left + 1e-6).all() for j in rest), f"robot {i} stopped early"


def test_turn_order_is_respected(selector):
    inst = generate("limited-robots", n=30, m=4, k=3, seed=3)
    robots, tasks = _features(inst)
    (fwd,), _ = sequential_selection(selector, robots, tasks, 3)
    (rev,), _ = sequential_selection(selector, robots, tasks, 3, order=[3, 2, 1, 0])
    # the first robot to choose sees the whole pool either way: its picks do not depend on the others
    (alone,), _ = sequential_selection(selector, robots[[3]], tasks, 3)
    assert rev[3] == alone[0]
    assert fwd[0] == sequential_selection(selector, robots[[0]], tasks, 3)[0][0][0]
    assert fwd != rev


def test_copies_are_independent_and_sampling_is_seeded(selector):
    inst = generate("paper-static", n=30, m=6, k=3, seed=4)
    robots, tasks = _features(inst)
    runs = [sequential_selection(selector, robots, tasks, 3, copies=5, greedy=False,
                                 generator=torch.Generator().manual_seed(7))[0] for _ in range(2)]
    assert runs[0] == runs[1]  # same seed, same samples
    for sel in runs[0]:
        flat = [j for s in sel for j in s]
        assert len(flat) == len(set(flat)) and evaluate_indices(inst, sel).feasible
    assert len({str(s) for s in runs[0]}) > 1  # the copies drew different plans


def test_records_one_transition_per_pick_or_stop(selector):
    inst = generate("paper-static", n=12, m=3, k=3, seed=5)
    robots, tasks = _features(inst)
    (selected,), trans = sequential_selection(selector, robots, tasks, 3, record=True)
    picks = sum(len(s) for s in selected)
    assert picks <= len(trans) <= picks + inst.m
    assert [int(t["action"]) for t in trans].count(-1) == len(trans) - picks
    assert all(np.isfinite(float(t["reward"])) for t in trans)
