"""Global Allocation layer: shapes, masks, padding, SATM invariances."""

import torch

from learned.three_layer.global_allocation import SATM, AllocationActor, AllocationCritic, allocation_mask

FR, FT, H = 5, 4, 16


def nets(seed=0):
    torch.manual_seed(seed)
    return AllocationActor(FR, FT, H), AllocationCritic(FR, FT, H), SATM(H)


def batch(b=3, m=6, n=9, seed=1):
    g = torch.Generator().manual_seed(seed)
    return torch.rand(b, m, FR, generator=g), torch.rand(b, n, FT, generator=g)


def test_shapes():
    actor, critic, mixer = nets()
    robots, tasks = batch()
    rm = torch.ones(3, 6, dtype=torch.bool)
    tm = torch.ones(3, 9, dtype=torch.bool)
    assert actor(robots, tasks, rm, tm).shape == (3, 9, 6)
    q, ctx = critic(robots, tasks)
    assert q.shape == (3, 9, 6) and ctx.shape == (3, 9, H)
    assert mixer(q[..., 0], ctx, tm).shape == (3,)


def test_never_assigns_to_non_allocable_robot():
    actor, _, _ = nets()
    robots, tasks = batch()
    rm = torch.tensor([[True, False, True, False, False, True]] * 3)
    tm = torch.ones(3, 9, dtype=torch.bool)
    probs = torch.softmax(actor(robots, tasks, rm, tm), -1)
    assert torch.all(probs[:, :, ~rm[0]] == 0)
    assert torch.allclose(probs.sum(-1), torch.ones(3, 9))
    g = torch.Generator().manual_seed(0)
    draws = torch.multinomial(probs.reshape(-1, 6), 200, replacement=True, generator=g)
    assert set(draws.unique().tolist()) <= {0, 2, 5}


def test_padding_is_ignored():
    actor, critic, mixer = nets()
    robots, tasks = batch(b=1, m=4, n=5)
    rm, tm = torch.ones(1, 4, dtype=torch.bool), torch.ones(1, 5, dtype=torch.bool)
    base = torch.softmax(actor(robots, tasks, rm, tm), -1)
    q, ctx = critic(robots, tasks)
    v = mixer(q[..., 1], ctx, tm)
    # pad 2 robots and 3 tasks with garbage values, masked out
    pr = torch.cat([robots, 9 * torch.ones(1, 2, FR)], 1)
    pt = torch.cat([tasks, -7 * torch.ones(1, 3, FT)], 1)
    prm = torch.cat([rm, torch.zeros(1, 2, dtype=torch.bool)], 1)
    ptm = torch.cat([tm, torch.zeros(1, 3, dtype=torch.bool)], 1)
    padded = torch.softmax(actor(pr, pt, prm, ptm), -1)
    assert torch.allclose(padded[:, :5, :4], base, atol=1e-6)
    assert torch.all(padded[:, :5, 4:] == 0)
    q2, ctx2 = critic(pr, pt)
    assert torch.allclose(mixer(q2[..., 1], ctx2, ptm), v, atol=1e-5)
    assert allocation_mask(prm, ptm)[0, 5:].sum() == 0


def test_satm_permutation_invariant_and_any_n():
    _, critic, mixer = nets()
    for n in (1, 7, 50):
        robots, tasks = batch(b=2, m=3, n=n, seed=n)
        q, ctx = critic(robots, tasks)
        tm = torch.ones(2, n, dtype=torch.bool)
        out = mixer(q[..., 0], ctx, tm)
        perm = torch.randperm(n, generator=torch.Generator().manual_seed(n))
        out_p = mixer(q[:, perm, 0], ctx[:, perm], tm)
        assert out.shape == (2,) and torch.isfinite(out).all()
        assert torch.allclose(out, out_p, atol=1e-5)


def test_satm_is_monotone_in_task_values():
    _, critic, mixer = nets()
    robots, tasks = batch(b=1, m=3, n=6)
    q, ctx = critic(robots, tasks)
    tm = torch.ones(1, 6, dtype=torch.bool)
    qs = q[..., 0].detach().requires_grad_(True)
    mixer(qs, ctx.detach(), tm).sum().backward()
    assert torch.all(qs.grad >= 0)


def test_all_padding_row_is_finite():
    _, critic, mixer = nets()
    robots, tasks = batch(b=2, m=3, n=4)
    q, ctx = critic(robots, tasks)
    tm = torch.tensor([[True, True, False, False], [False] * 4])
    out = mixer(q[..., 0], ctx, tm)
    assert torch.isfinite(out).all() and out[1] == 0
