"""The distance-aware Individual Selection variant (``selection_distance``): leg charges,
position updates, keys that depend on where the robot is, and the end-to-end wiring."""

import math

import pytest
import torch

from mrta_opt.cli import main
from mrta_opt.dynamic.simulator import simulate
from mrta_opt.evaluator import evaluate_indices
from mrta_opt.generate import generate
from learned.three_layer import checkpoint
from learned.three_layer.config import TrainConfig
from learned.three_layer.individual_selection import (
    SelectionActor,
    SelectionCritic,
    SelectionState,
    key_dim,
    key_inputs,
    rollout,
    step,
)
from learned.three_layer.policy import ThreeLayerPolicy, pools_of, selection_state
from learned.three_layer.sac import selection_actor_loss, selection_critic_loss
from learned.three_layer.train import buffers, round_reward
from learned.three_layer.episodes import static_decision


def spatial_state():
    # K = 1; pool columns: demand, reward, x, y. The robot stands at (0, 0); dist_weight 0.5.
    pool = torch.tensor([[[0.2, 0.6, 0.3, 0.4], [0.2, 0.9, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]]])
    return SelectionState(
        remaining=torch.tensor([[1.0]]),
        cost=torch.tensor([0.1]),
        active=torch.tensor([False]),
        pool=pool,
        available=torch.tensor([[True, True, False]]),
        position=torch.tensor([[0.0, 0.0]]),
        dist_weight=torch.tensor([0.5]),
    )


def test_each_pick_pays_its_leg_and_moves_the_robot():
    s = spatial_state()
    s1, r1, _ = step(s, torch.tensor([0]))  # leg (0,0) -> (0.3,0.4) = 0.5
    assert abs(float(r1) - (0.6 - 0.1 - 0.5 * 0.5)) < 1e-6
    assert torch.allclose(s1.position, torch.tensor([[0.3, 0.4]]))
    s2, r2, _ = step(s1, torch.tensor([1]))  # leg (0.3,0.4) -> (0,1): sqrt(0.09 + 0.36)
    assert abs(float(r2) - (0.9 - 0.5 * math.sqrt(0.45))) < 1e-6
    _, r3, d3 = step(s1, torch.tensor([3]))  # stop: no charge, position kept
    assert float(r3) == 0 and bool(d3)
    assert torch.equal(s.position, torch.tensor([[0.0, 0.0]]))  # step is pure


def test_keys_see_the_leg_from_the_current_position():
    s = spatial_state()
    x = key_inputs(s)
    assert x.shape == (1, 3, key_dim(1, True))
    assert abs(float(x[0, 0, 2]) - 0.5) < 1e-6 and abs(float(x[0, 0, 3]) - 0.25) < 1e-6
    torch.manual_seed(0)
    actor = SelectionActor(3, key_dim(1, True), 16)
    moved = s._replace(position=torch.tensor([[0.0, 1.0]]))
    assert not torch.allclose(actor(s, True), actor(moved, True))  # same pool, other place


def test_rollout_transitions_train_both_selection_networks():
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(1)
    b, p = 6, 5
    pool = torch.cat([torch.rand(b, p, 2, generator=g) * 0.5, torch.rand(b, p, 2, generator=g)], -1)
    s = SelectionState(
        torch.rand(b, 1, generator=g) + 0.2,
        torch.rand(b, generator=g) * 0.1,
        torch.zeros(b, dtype=torch.bool),
        pool,
        torch.ones(b, p, dtype=torch.bool),
        torch.rand(b, 2, generator=g),
        torch.full((b,), 0.3),
    )
    actor, critic, target = (
        SelectionActor(3, key_dim(1, True), 16),
        SelectionCritic(3, key_dim(1, True), 16),
        SelectionCritic(3, key_dim(1, True), 16),
    )
    picks, trans = rollout(actor, s, greedy=False, allow_stop=True, generator=g, record=True)
    assert trans and all("position" in t and "next_position" in t for t in trans)
    _, buf = buffers(TrainConfig(k=1, selection_distance=True, selection_buffer_size=100, n_tasks=(p, p)))
    for t in trans:
        buf.add_batch({k: v.unsqueeze(0) for k, v in t.items()}, {"P": p})
    import numpy as np

    batch = buf.sample(8, np.random.default_rng(0))
    before = [q.detach().clone() for q in critic.parameters()]
    loss = selection_critic_loss(critic, target, actor, batch, gamma=0.98, alpha=0.05, allow_stop=True)
    loss.backward()
    a_loss, _ = selection_actor_loss(actor, critic, batch, alpha=0.05, allow_stop=True)
    a_loss.backward()
    assert math.isfinite(loss.item()) and math.isfinite(a_loss.item())
    assert any(q.grad is not None and q.grad.abs().sum() > 0 for q in actor.parameters())
    assert all(torch.equal(a, b) for a, b in zip(before, critic.parameters()))  # no step taken here


def test_eq13_global_reward_ignores_leg_charges():
    inst = generate("paper-static", n=12, m=3, seed=4)
    cfg = TrainConfig(selection_distance=True, use_position=True, allow_stop=True, hidden=16)
    d = static_decision(inst, cfg)
    nets = checkpoint.build_networks(cfg, seed=0)
    pools = pools_of([j % 3 for j in range(12)], 3)
    state = selection_state(d.robots, d.tasks, pools, cfg.k, d.space)
    picks, trans = rollout(nets["selector"], state, greedy=True, allow_stop=False, record=True)
    selected = [[pools[i][s] for s in picks[i]] for i in range(3)]
    eq13 = sum(float(inst.reward[sel].sum()) - float(inst.activation_cost[i]) for i, sel in enumerate(selected) if sel)
    assert abs(round_reward(d, selected, cfg.k) * d.value_scale - eq13) < 1e-3
    legs = sum(float(t["reward"]) for t in trans) * d.value_scale
    assert legs < eq13  # the selection's own rewards also paid the legs


def test_policy_needs_positions_and_plans_are_feasible(make_instance):
    cfg = TrainConfig(selection_distance=True, use_position=True, allow_stop=True, hidden=16)
    nets = checkpoint.build_networks(cfg, seed=0)
    policy = ThreeLayerPolicy(
        nets["actor"], nets["selector"], k=3, use_position=True, allow_stop=True, selection_distance=True
    )
    with pytest.raises(ValueError, match="space"):
        policy.select(torch.zeros(2, 7).numpy(), torch.zeros(3, 6).numpy())
    for seed in range(2):
        inst = make_instance(20, 4, seed=seed)
        for mode in ("greedy", "sample"):
            plan = policy.plan(inst, mode=mode, n_samples=3, seed=seed)
            ev = evaluate_indices(inst, plan.routes)
            assert ev.feasible, ev.violations
            assert abs(ev.objective - plan.value) < 1e-6
    rec = simulate(generate("paper-dynamic", n=12, m=4, seed=1), policy, seed=0)
    assert rec.rounds >= 1 and rec.end_reason != "running" and math.isfinite(rec.return_)


def test_checkpoint_records_the_variant(tmp_path):
    cfg = TrainConfig(selection_distance=True, use_position=True, hidden=16)
    nets = checkpoint.build_networks(cfg, seed=0)
    checkpoint.save(tmp_path / "c.pt", cfg, nets, 3)
    got, _, ep = checkpoint.load(tmp_path / "c.pt")
    assert got.selection_distance and ep == 3
    with pytest.raises(checkpoint.CheckpointError, match="selection_distance"):
        checkpoint.load(tmp_path / "c.pt", expected=cfg.replace(selection_distance=False))


@pytest.mark.parametrize("env", ["static", "dynamic"])
def test_tiny_distance_run(tmp_path, env):
    extra = 'env = "dynamic"\nfamily = "paper-dynamic"\ncritic_mode = "td"\n' if env == "dynamic" else ""
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(
        extra + "episodes = 4\nn_tasks = [8, 10]\nn_robots = [3, 4]\nbatch_size = 4\nbuffer_size = 20\n"
        "selection_buffer_size = 200\nupdates_per_episode = 2\nhidden = 16\neval_every = 4\n"
        'eval_instances = 1\ncheckpoint_every = 4\nuse_position = true\nglobal_reward = "eq4"\n'
        "allow_stop = true\nselection_distance = true\n"
    )
    assert main(["train", "--config", str(cfg), "--out", str(tmp_path / "run"), "--quiet"]) == 0
    got, _, ep = checkpoint.load(tmp_path / "run" / "checkpoint.pt")
    assert got.selection_distance and ep == 4
