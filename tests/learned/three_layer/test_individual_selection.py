"""Individual Selection layer: masks, state updates, capacity never exceeded."""

import torch

from mrta_opt.evaluator import evaluate_indices
from learned.three_layer.global_allocation import AllocationActor
from learned.three_layer.individual_selection import (
    SelectionActor,
    SelectionState,
    fitting,
    rollout,
    selection_mask,
    step,
)
from learned.three_layer.policy import ThreeLayerPolicy


def small_state():
    # K = 2; pool: task0 fits, task1 too big in resource 1, task2 fits, task3 padding
    pool = torch.tensor([[[0.2, 0.1, 0.5], [0.1, 0.9, 0.8], [0.3, 0.3, 0.4], [0.0, 0.0, 0.0]]])
    return SelectionState(
        remaining=torch.tensor([[0.5, 0.5]]),
        cost=torch.tensor([0.3]),
        active=torch.tensor([False]),
        pool=pool,
        available=torch.tensor([[True, True, True, False]]),
    )


def test_mask_is_a_function_of_state():
    s = small_state()
    assert fitting(s).tolist() == [[True, False, True, False]]
    assert selection_mask(s, allow_stop=True).tolist() == [[True, False, True, False, True]]
    assert selection_mask(s, allow_stop=False).tolist() == [[True, False, True, False, False]]


def test_step_updates_resources_and_pays_activation_once():
    s = small_state()
    s1, r1, d1 = step(s, torch.tensor([0]))
    assert torch.allclose(s1.remaining, torch.tensor([[0.3, 0.4]]))
    assert abs(float(r1) - (0.5 - 0.3)) < 1e-6 and bool(s1.active) and not bool(d1)
    s2, r2, d2 = step(s1, torch.tensor([2]))
    assert abs(float(r2) - 0.4) < 1e-6  # no second activation cost
    assert bool(d2)  # task2 took (0.3, 0.3): nothing else fits
    _, r3, d3 = step(s, torch.tensor([4]))  # stop
    assert float(r3) == 0 and bool(d3)
    assert s.available.tolist() == [[True, True, True, False]]  # step is pure


def test_rollout_never_exceeds_capacity():
    torch.manual_seed(0)
    actor = SelectionActor(4, 3, 16)
    g = torch.Generator().manual_seed(3)
    b, p = 20, 12
    pool = torch.rand(b, p, 3, generator=g) * 0.5
    s = SelectionState(
        torch.rand(b, 2, generator=g),
        torch.rand(b, generator=g),
        torch.zeros(b, dtype=torch.bool),
        pool,
        torch.rand(b, p, generator=g) > 0.2,
    )
    for allow_stop in (True, False):
        picks, trans = rollout(actor, s, greedy=False, allow_stop=allow_stop, generator=g, record=True)
        for i, pk in enumerate(picks):
            assert len(set(pk)) == len(pk) and all(bool(s.available[i, j]) for j in pk)
            assert torch.all(pool[i, pk, :2].sum(0) <= s.remaining[i] + 1e-6)
            if not allow_stop:  # without "stop" a robot keeps picking while something fits
                left = [j for j in range(p) if bool(s.available[i, j]) and j not in pk]
                used = pool[i, pk, :2].sum(0)
                assert not any(torch.all(pool[i, j, :2] <= s.remaining[i] - used + 1e-6) for j in left)
        assert len(trans) == sum(len(pk) for pk in picks) + (sum(1 for t in trans if int(t["action"]) == -1))


def test_plans_pass_the_evaluator(make_instance):
    torch.manual_seed(1)
    policy = ThreeLayerPolicy(
        AllocationActor(5, 4, 16), SelectionActor(5, 4, 16), k=3, use_position=False, allow_stop=False
    )
    for seed in range(3):
        inst = make_instance(25, 5, seed=seed)
        for mode in ("greedy", "sample"):
            plan = policy.plan(inst, mode=mode, n_samples=4, seed=seed)
            ev = evaluate_indices(inst, plan.routes)
            assert ev.feasible, ev.violations
            assert abs(ev.objective - plan.value) < 1e-6
            assert ev.tasks_served > 0
