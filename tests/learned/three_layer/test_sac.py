"""Discrete SAC pieces: losses fall on a fixed batch, soft updates, replay buffer."""

import copy

import numpy as np
import pytest
import torch

from learned.three_layer.global_allocation import SATM, AllocationActor, AllocationCritic
from learned.three_layer.individual_selection import SelectionActor, SelectionCritic
from learned.three_layer.sac import (
    TensorBuffer,
    collate,
    global_actor_loss,
    global_critic_loss,
    selection_actor_loss,
    selection_critic_loss,
    soft_update,
)

FR, FT, H = 5, 4, 16


def global_batch(b=8, seed=0, terminal=True):
    g = torch.Generator().manual_seed(seed)
    items = []
    for i in range(b):
        m, n = 3 + i % 3, 4 + i % 4
        item = {
            "robots": torch.rand(m, FR, generator=g),
            "robot_mask": torch.ones(m, dtype=torch.bool),
            "tasks": torch.rand(n, FT, generator=g),
            "task_mask": torch.ones(n, dtype=torch.bool),
            "action": torch.randint(0, m, (n,), generator=g),
            "reward": torch.rand((), generator=g) * 5,
            "next_robots": torch.rand(m, FR, generator=g),
            "next_robot_mask": torch.ones(m, dtype=torch.bool),
            "next_tasks": torch.rand(2, FT, generator=g),
            "next_task_mask": torch.ones(2, dtype=torch.bool),
            "done": torch.tensor(1.0 if terminal else 0.0),
        }
        items.append(item)
    return collate(items)


def selection_batch(b=16, p=5, seed=0):
    g = torch.Generator().manual_seed(seed)
    avail = torch.rand(b, p, generator=g) > 0.3
    action = torch.randint(-1, p, (b,), generator=g)
    action = torch.where((action >= 0) & ~avail.gather(1, action.clamp(min=0)[:, None])[:, 0], -1, action)
    nxt = avail.clone()
    nxt[torch.arange(b)[action >= 0], action[action >= 0]] = False
    return {
        "remaining": torch.rand(b, 3, generator=g),
        "cost": torch.rand(b, generator=g),
        "active": torch.zeros(b, dtype=torch.bool),
        "pool": torch.rand(b, p, 4, generator=g) * 0.3,
        "available": avail,
        "action": action,
        "reward": torch.rand(b, generator=g),
        "next_remaining": torch.rand(b, 3, generator=g),
        "next_active": action >= 0,
        "next_available": nxt,
        "done": (action < 0).float(),
    }


def train_steps(loss_fn, params, steps=15, lr=1e-3):
    opt = torch.optim.Adam(params, lr=lr)
    first = loss_fn().item()
    for _ in range(steps):
        opt.zero_grad()
        loss_fn().backward()
        opt.step()
    return first, loss_fn().item()


def test_global_critic_loss_decreases_bandit_and_td():
    torch.manual_seed(0)
    actor, critic, mixer = AllocationActor(FR, FT, H), AllocationCritic(FR, FT, H), SATM(H)
    batch = global_batch()
    before, after = train_steps(
        lambda: global_critic_loss(critic, mixer, batch), list(critic.parameters()) + list(mixer.parameters())
    )
    assert after < before
    batch = global_batch(terminal=False)
    targets = (actor, copy.deepcopy(critic), copy.deepcopy(mixer))
    td = lambda: global_critic_loss(critic, mixer, batch, gamma=0.98, alpha=0.05, targets=targets)  # noqa: E731
    assert td().item() != pytest.approx(global_critic_loss(critic, mixer, batch).item())  # V(next) counts
    before, after = train_steps(td, list(critic.parameters()) + list(mixer.parameters()))
    assert after < before


def test_global_actor_loss_decreases_and_leaves_critic_alone():
    torch.manual_seed(0)
    actor, critic, mixer = AllocationActor(FR, FT, H), AllocationCritic(FR, FT, H), SATM(H)
    batch = global_batch()
    critic_before = copy.deepcopy(critic.state_dict())
    before, after = train_steps(
        lambda: global_actor_loss(actor, critic, mixer, batch, alpha=0.05)[0], actor.parameters()
    )
    assert after < before
    assert all(torch.equal(critic_before[k], v) for k, v in critic.state_dict().items())
    _, h = global_actor_loss(actor, critic, mixer, batch, alpha=0.05)
    assert 0 < h.item() <= np.log(5) + 1e-6  # at most log(#robots) per task


def test_selection_losses_decrease():
    torch.manual_seed(0)
    actor, critic = SelectionActor(5, 4, H), SelectionCritic(5, 4, H)
    target = copy.deepcopy(critic)
    batch = selection_batch()
    before, after = train_steps(
        lambda: selection_critic_loss(critic, target, actor, batch, gamma=0.98, alpha=0.05, allow_stop=True),
        critic.parameters(),
    )
    assert after < before
    before, after = train_steps(
        lambda: selection_actor_loss(actor, critic, batch, alpha=0.05, allow_stop=True)[0], actor.parameters()
    )
    assert after < before


def test_soft_update_moves_targets_by_tau():
    torch.manual_seed(0)
    src, tgt = AllocationCritic(FR, FT, H), AllocationCritic(FR, FT, H)
    old = [p.clone() for p in tgt.parameters()]
    soft_update(tgt, src, 0.005)
    moved = 0
    for o, t, s in zip(old, tgt.parameters(), src.parameters()):
        assert torch.allclose(t, 0.995 * o + 0.005 * s, atol=1e-7)
        moved += int(not torch.equal(t, o))
    assert moved > 0


SPEC = {
    "x": ((1,), torch.float32),
    "seq": (("L", 2), torch.float32),
    "mask": (("L",), torch.bool),
    "a": ((), torch.long),
}


def ragged_items(count, seed=0):
    g = torch.Generator().manual_seed(seed)
    out = []
    for i in range(count):
        n = 1 + i % 4
        out.append(
            {
                "x": torch.tensor([float(i)]),
                "seq": torch.rand(n, 2, generator=g),
                "mask": torch.ones(n, dtype=torch.bool),
                "a": torch.tensor(i % 3),
            }
        )
    return out


def add_items(buf, items):
    for it in items:  # one at a time and in a batch must store alike
        buf.add_batch({k: v.unsqueeze(0) for k, v in it.items()}, {"L": len(it["mask"])})


def test_tensor_buffer_capacity_and_fifo():
    buf = TensorBuffer(1000, {"x": ((1,), torch.float32)}, {})
    buf.add_batch({"x": torch.arange(700.0)[:, None]}, {})
    buf.add_batch({"x": torch.arange(700.0, 1100.0)[:, None]}, {})
    assert len(buf) == 1000
    values = sorted(buf.data["x"][:, 0].tolist())
    assert values[0] == 100.0 and values[-1] == 1099.0  # the oldest 100 were overwritten
    batch = buf.sample(64, np.random.default_rng(0))
    assert batch["x"].shape == (64, 1)
    assert torch.equal(batch["x"], buf.sample(64, np.random.default_rng(0))["x"])


def test_tensor_buffer_sample_equals_collate_of_the_same_rows():
    items = ragged_items(30)
    buf = TensorBuffer(20, SPEC, {"L": 4})
    add_items(buf, items[:10])
    padded = {k: collate([{k: it[k]} for it in items[10:]])[k] for k in SPEC}  # one batched add
    buf.add_batch(padded, {"L": torch.tensor([len(it["mask"]) for it in items[10:]])})
    # capacity 20: rows 0-9 were overwritten by rows 20-29; slot s holds the item numbered x
    assert sorted(buf.data["x"][:, 0].tolist()) == list(range(10, 30))
    by_slot = [items[int(x)] for x in buf.data["x"][:, 0].tolist()]
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    for _ in range(5):
        got = buf.sample(7, rng_a)
        want = collate([by_slot[s] for s in rng_b.integers(0, 20, size=7)])  # the list buffer's draw
        for k in SPEC:
            assert got[k].shape == want[k].shape and torch.equal(got[k], want[k]), k


def test_tensor_buffer_state_round_trip_and_list_buffer_state():
    items = ragged_items(12)
    buf = TensorBuffer(8, SPEC, {"L": 4})
    add_items(buf, items)
    other = TensorBuffer(8, SPEC, {"L": 4})
    other.load_state_dict(buf.state_dict())
    assert (len(other), other.next) == (len(buf), buf.next)
    assert torch.equal(
        other.sample(16, np.random.default_rng(1))["seq"], buf.sample(16, np.random.default_rng(1))["seq"]
    )
    # the list buffer's state (resume.pt written before the tensor buffer): same rows, same order
    old = TensorBuffer(8, SPEC, {"L": 4})
    old.load_state_dict({"capacity": 8, "next": 4, "items": items[8:] + items[4:8]})
    assert old.next == 4 and len(old) == 8
    assert torch.equal(
        old.gather(torch.arange(8))["x"], torch.tensor([[8.0], [9.0], [10.0], [11.0], [4.0], [5.0], [6.0], [7.0]])
    )
    with pytest.raises(ValueError, match="capacity"):
        TensorBuffer(9, SPEC, {"L": 4}).load_state_dict(buf.state_dict())


def test_tensor_buffer_memory_follows_what_it_stores():
    # the tensor buffer preallocated all `capacity` rows: buffer_size = 10**7 (which the list
    # buffer before it held at no cost until filled) asked ~25 GB up front on the paper sizes
    # and `mrta train` was killed; the rows now grow with the data, sampling unchanged
    items = ragged_items(30)
    big, small = TensorBuffer(10**7, SPEC, {"L": 4}), TensorBuffer(40, SPEC, {"L": 4})
    assert sum(v.numel() for v in big.data.values()) < 10**5
    for buf in (big, small):
        add_items(buf, items[:5])
        buf.add_batch(
            {k: collate([{k: it[k]} for it in items[5:]])[k] for k in SPEC},
            {"L": torch.tensor([len(it["mask"]) for it in items[5:]])},
        )
    assert sum(v.numel() for v in big.data.values()) < 10**5 and len(big) == len(small) == 30
    for _ in range(3):
        a, b = big.sample(9, np.random.default_rng(5)), small.sample(9, np.random.default_rng(5))
        assert all(torch.equal(a[k], b[k]) for k in SPEC)
    restored = TensorBuffer(10**7, SPEC, {"L": 4})
    restored.load_state_dict(big.state_dict())
    assert torch.equal(restored.gather(torch.arange(30))["seq"], small.gather(torch.arange(30))["seq"])
    full = TensorBuffer(6, SPEC, {"L": 4})  # growth stops at the capacity; FIFO as before
    add_items(full, items[:9])
    assert sorted(full.gather(torch.arange(6))["x"][:, 0].tolist()) == [3.0, 4.0, 5.0, 6.0, 7.0, 8.0]


def test_collate_pads_with_zeros_and_false():
    out = collate(
        [
            {"a": torch.ones(2, 3), "m": torch.ones(2, dtype=torch.bool)},
            {"a": torch.ones(4, 3), "m": torch.ones(4, dtype=torch.bool)},
        ]
    )
    assert out["a"].shape == (2, 4, 3) and out["a"][0, 2:].abs().sum() == 0
    assert out["m"].tolist() == [[True, True, False, False], [True] * 4]
