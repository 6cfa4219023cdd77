"""The Fig. 10 target families: paper-static with its tasks, robots or both replaced."""

import numpy as np
import pytest

from mrta_opt.errors import InputError
from mrta_opt.generate import FAMILIES, generate

TARGETS = ("paper-static-new-tasks", "paper-static-new-robots", "paper-static-new-both")


def _task_shape(inst):
    top = inst.demand.max(1)
    off = np.sort(inst.demand, 1)[:, :-1]
    return top, off


@pytest.mark.parametrize("seed", range(3))
def test_targets_change_what_they_name_and_keep_the_rest(seed):
    src = generate("paper-static", seed=seed)
    tasks, robots, both = (generate(f, seed=seed) for f in TARGETS)
    for inst in (tasks, robots, both):
        assert (inst.n, inst.m, inst.k) == (src.n, src.m, src.k) and inst.is_static
    # source: dominant demand 3-6, off-type 0-2
    top, off = _task_shape(src)
    assert top.min() >= 3 and top.max() <= 6 and off.max() <= 2
    # replaced tasks: dominant 4-8, off-type up to 3, positions in 4 clusters (closer together)
    for inst in (tasks, both):
        top, off = _task_shape(inst)
        assert top.min() >= 4 and top.max() <= 8 and off.max() <= 3
        assert top.mean() > _task_shape(src)[0].mean()
    # replaced robots keep the source's task shape
    top, off = _task_shape(robots)
    assert top.min() >= 3 and top.max() <= 6 and off.max() <= 2


def test_replaced_robots_are_balanced_and_hold_less():
    spec_ratio, bal_ratio = [], []
    for seed in range(5):
        src, new = generate("paper-static", seed=seed), generate("paper-static-new-robots", seed=seed)
        spec_ratio.append(np.mean(src.capacity.max(1) / src.capacity.min(1)))
        bal_ratio.append(np.mean(new.capacity.max(1) / new.capacity.min(1)))
        # the fleet holds about 0.75 of the demand (0.9 in the source)
        assert new.capacity.sum() < 0.85 * new.demand.sum()
        assert src.capacity.sum() > 0.85 * src.demand.sum()
    assert np.mean(bal_ratio) < np.mean(spec_ratio) - 0.5


def test_replaced_tasks_are_clustered():
    def spread(inst):  # mean distance to the nearest other task
        d = np.linalg.norm(inst.task_pos[:, None] - inst.task_pos[None], axis=-1)
        np.fill_diagonal(d, np.inf)
        return d.min(1).mean()

    src = np.mean([spread(generate("paper-static", seed=s)) for s in range(5)])
    new = np.mean([spread(generate("paper-static-new-tasks", seed=s)) for s in range(5)])
    assert new < 0.8 * src


def test_targets_are_deterministic_and_take_options():
    for family in TARGETS:
        assert generate(family, seed=4).to_dict() == generate(family, seed=4).to_dict()
        assert FAMILIES[family].n == 40
    flat = generate("paper-static-new-tasks", seed=0, clusters=0, dominant_low=5, dominant_high=5, off_high=0)
    assert np.all(flat.demand.sum(1) == 5)
    with pytest.raises(InputError) as info:
        generate("paper-static-new-both", seed=0, dominant_low=9, dominant_high=8)
    assert info.value.field == "options.dominant_low"
    with pytest.raises(InputError) as info:
        generate("paper-static-new-robots", seed=0, clusters=-1)
    assert info.value.field == "options.clusters"


DYNAMIC_TARGETS = ("paper-dynamic-new-tasks", "paper-dynamic-new-robots", "paper-dynamic-new-both")


def _interval(inst):
    return float(np.diff(np.unique(inst.arrival_time)).min())


@pytest.mark.parametrize("seed", range(3))
def test_env_b_targets_change_tasks_resources_and_arrival_frequency(seed):
    """Fig. 10 in Env B: new tasks as in Env A; new robots are balanced, hold less, and appear twice
    as often (a group every 15 time units instead of 30); the source's other rules are kept."""
    src = generate("paper-dynamic", seed=seed)
    tasks, robots, both = (generate(f, seed=seed) for f in DYNAMIC_TARGETS)
    for inst in (tasks, robots, both):
        assert (inst.n, inst.m, inst.k) == (src.n, src.m, src.k) and not inst.is_static
        assert inst.max_active_robots == src.max_active_robots and inst.distance_cost == src.distance_cost
    assert _interval(src) == 30.0 and _interval(tasks) == 30.0
    assert _interval(robots) == 15.0 and _interval(both) == 15.0
    for inst in (tasks, both):
        top, off = _task_shape(inst)
        assert top.min() >= 4 and top.max() <= 8 and off.max() <= 3
    top, off = _task_shape(robots)
    assert top.max() <= 6 and off.max() <= 2  # the source's tasks
    # the source's robots are specialists (one rich resource); the new ones balanced
    spread = lambda inst: float(np.mean(inst.capacity.max(1) / np.maximum(inst.capacity.min(1), 1)))  # noqa: E731
    assert spread(robots) < spread(src)
    assert robots.capacity.sum() / robots.demand.sum() < src.capacity.sum() / src.demand.sum()
