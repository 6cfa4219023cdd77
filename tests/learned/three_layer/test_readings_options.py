"""The training options behind issue 21's readings (paper/readings.py): α tuned to a target
entropy, SATM tokens that carry the robot each task went to, per-instance training, and
best-of-N per round in Env B."""

import copy
import math

import numpy as np
import pytest
import torch

from mrta_opt.dynamic.simulator import Simulator, simulate
from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate_indices
from mrta_opt.generate import generate
from learned.three_layer import checkpoint
from learned.three_layer.config import TrainConfig
from learned.three_layer.episodes import sample_instance
from learned.three_layer.global_allocation import SATM, AllocationCritic, robot_context
from learned.three_layer.policy import round_value
from learned.three_layer.sac import collate, global_actor_loss, global_critic_loss, temperature_loss
from learned.three_layer.train import train

SMALL = dict(
    n_tasks=(8, 8),
    n_robots=(3, 3),
    batch_size=4,
    buffer_size=32,
    selection_buffer_size=200,
    hidden=16,
    updates_per_episode=2,
    eval_every=0,
    checkpoint_every=4,
    envs_per_step=2,
)


def _batch(seed=0):
    g = torch.Generator().manual_seed(seed)
    items = []
    for i in range(4):
        m, n = 3 + i % 2, 5
        items.append(
            {
                "robots": torch.rand(m, 5, generator=g),
                "robot_mask": torch.ones(m, dtype=torch.bool),
                "tasks": torch.rand(n, 4, generator=g),
                "task_mask": torch.ones(n, dtype=torch.bool),
                "action": torch.randint(0, m, (n,), generator=g),
                "reward": torch.rand((), generator=g),
            }
        )
    return collate(items)


def test_temperature_loss_raises_alpha_below_the_target_and_lowers_it_above():
    batch = _batch()
    log_m = torch.log(batch["robot_mask"].sum(-1).float())
    goal = 0.5 * float((log_m * batch["task_mask"].sum(-1)).sum() / batch["task_mask"].sum())
    for h, sign in ((goal - 0.3, -1.0), (goal + 0.3, 1.0)):  # d loss / d log α has the sign of H − H̄
        log_alpha = torch.zeros((), requires_grad=True)
        temperature_loss(log_alpha, torch.tensor(h), batch, 0.5).backward()
        assert math.copysign(1.0, float(log_alpha.grad)) == sign
        assert float(log_alpha.grad) == pytest.approx(h - goal, rel=1e-5)


def test_robot_context_adds_the_assigned_robot_and_its_expectation():
    e_p = torch.randn(2, 3, 4)
    e_o = torch.randn(2, 5, 4)
    action = torch.tensor([[0, 4, 2], [1, 1, 3]])
    got = robot_context(e_p, e_o, action=action)
    for b in range(2):
        for j in range(3):
            assert torch.allclose(got[b, j], e_p[b, j] + e_o[b, action[b, j]])
    one_hot = torch.nn.functional.one_hot(action, 5).float()
    assert torch.allclose(robot_context(e_p, e_o, probs=one_hot), got)


def test_robot_tokens_let_the_mixer_see_who_got_each_task():
    """With robot tokens, the same per-task Q values under two allocations can mix to different
    totals (SATM's weights see the assignment); without them they cannot."""
    torch.manual_seed(0)
    critic, mixer = AllocationCritic(5, 4, 16), SATM(16)
    batch = _batch()
    other = dict(batch)
    other["action"] = (batch["action"] + 1) % batch["robot_mask"].sum(-1, keepdim=True)
    q, ctx, e_o = critic.embed(batch["robots"], batch["tasks"])
    same_q = torch.zeros(batch["action"].shape)
    plain = [mixer(same_q, ctx, batch["task_mask"]) for _ in (batch, other)]
    assert torch.allclose(plain[0], plain[1])
    tok = [mixer(same_q, robot_context(ctx, e_o, action=b["action"]), batch["task_mask"]) for b in (batch, other)]
    assert not torch.allclose(tok[0], tok[1])
    # the losses run with the tokens, and the actor's gradient still reaches only the actor
    loss = global_critic_loss(critic, mixer, batch, robot_tokens=True)
    assert torch.isfinite(loss)
    from learned.three_layer.global_allocation import AllocationActor

    actor = AllocationActor(5, 4, 16)
    a_loss, h = global_actor_loss(actor, critic, mixer, batch, alpha=0.05, robot_tokens=True)
    a_loss.backward()
    assert all(p.grad is None for p in critic.parameters())
    assert any(p.grad is not None for p in actor.parameters())


def test_target_entropy_trains_alpha_and_the_checkpoint_holds_it(tmp_path):
    cfg = TrainConfig(**SMALL, episodes=8, target_entropy=0.2, alpha=0.05, alpha_lr=0.05, seed=1)
    train(cfg, tmp_path / "run", progress=False)
    loaded, nets, _ = checkpoint.load(tmp_path / "run" / "checkpoint.pt")
    assert loaded.target_entropy == 0.2 and "temperature" in nets
    alpha = float(nets["temperature"]().item())
    assert alpha != pytest.approx(0.05, rel=1e-3)  # it moved
    import csv

    rows = list(csv.DictReader(open(tmp_path / "run" / "metrics.csv")))
    logged = [float(r["charts/global_alpha"]) for r in rows if r["charts/global_alpha"]]
    # π starts near uniform, above the target entropy: α falls from its start of 0.05
    assert logged and logged[0] <= 0.05 + 1e-9 and logged[-1] < logged[0]
    # fixed α: no temperature network, α logged constant
    train(TrainConfig(**SMALL, episodes=4, seed=1), tmp_path / "fixed", progress=False)
    assert "temperature" not in checkpoint.load(tmp_path / "fixed" / "checkpoint.pt")[1]


def test_robot_tokens_run_resumes_exactly(tmp_path):
    cfg = TrainConfig(**SMALL, episodes=8, mixer_robot_tokens=True, target_entropy=0.3, seed=2)
    train(cfg, tmp_path / "a", progress=False)
    train(cfg.replace(episodes=4), tmp_path / "b", progress=False)
    train(cfg, tmp_path / "b", progress=False, resume=True)
    a = (tmp_path / "a" / "metrics.csv").read_text().splitlines()
    b = (tmp_path / "b" / "metrics.csv").read_text().splitlines()
    cut = lambda lines: [",".join(x.split(",")[:-1]) for x in lines]  # noqa: E731 (wall time last)
    assert cut(a) == cut(b)


def test_instance_seed_trains_on_one_instance():
    cfg = TrainConfig(family="paper-table2", n_tasks=(20, 20), n_robots=(12, 12), instance_seed=4)
    rng = np.random.default_rng(0)
    target = generate("paper-table2", seed=4).to_dict()
    for _ in range(3):
        assert sample_instance(cfg, rng).to_dict() == target
    fresh = TrainConfig(family="paper-table2", n_tasks=(20, 20), n_robots=(12, 12))
    assert sample_instance(fresh, rng).to_dict() != target
    for bad in (-2, 1.5, True):
        with pytest.raises(InputError) as e:
            TrainConfig(instance_seed=bad)
        assert e.value.field == "instance_seed"
    for name, bad in (("target_entropy", 1.5), ("target_entropy", -0.1), ("alpha_lr", 0.0), ("mixer_robot_tokens", 1)):
        with pytest.raises(InputError) as e:
            TrainConfig(**{name: bad})
        assert e.value.field == name


def test_round_value_is_the_evaluators_objective_on_a_first_round():
    inst = generate("paper-table2", seed=1)
    snap = Simulator(inst, seed=0).reset()
    routes = [list(range(i, inst.n, inst.m))[:2] for i in range(inst.m)]
    # snapshot rows are the allocable robots / open tasks: at t = 0, all of them, in order
    assert [r.id for r in snap.robots] == list(inst.robot_ids) and [t.id for t in snap.tasks] == list(inst.task_ids)
    ev = evaluate_indices(inst, routes)
    assert round_value(snap, routes) == pytest.approx(ev.objective, rel=1e-9)


def test_best_of_n_per_round_never_scores_a_round_below_its_greedy_candidate(tmp_path):
    cfg = TrainConfig(
        **{**SMALL, "n_tasks": (10, 10), "n_robots": (4, 4)},
        env="dynamic",
        family="paper-table2",
        critic_mode="td",
        episodes=4,
        seed=0,
    )
    train(cfg, tmp_path / "run", progress=False)
    from learned.three_layer.plugin import load_policy

    greedy = load_policy(tmp_path / "run" / "checkpoint.pt", decode="argmax")
    best = copy.copy(greedy)
    best.round_samples = 8
    inst = generate("paper-table2", n=10, m=4, seed=7)
    snap = Simulator(inst, seed=0).reset()
    ids = lambda alloc: [  # noqa: E731
        [{t.id: j for j, t in enumerate(snap.tasks)}[x] for x in alloc.get(r.id, [])] for r in snap.robots
    ]
    greedy.reset(0)
    best.reset(0)
    v_greedy = round_value(snap, ids(greedy.allocate(snap)))
    v_best = round_value(snap, ids(best.allocate(snap)))
    assert v_best >= v_greedy - 1e-9
    # a whole episode runs, and the same seed repeats it
    assert simulate(inst, best, seed=3).return_ == simulate(inst, best, seed=3).return_


def test_round_value_with_return_to_start_counts_only_the_change_of_the_way_home():
    """A deployed robot away from its start pays its way home whether or not it is routed (the
    simulator charges it when the robot leaves), so a route is charged only the extra distance."""
    import dataclasses

    from mrta_opt.distance import leg

    inst = generate("paper-table2", n=6, m=2, seed=1)
    snap = Simulator(inst, seed=0).reset()
    r0 = dataclasses.replace(snap.robots[0], deployed=True, position=(3.0, 4.0), start=(10.0, 10.0))
    snap = dataclasses.replace(snap, robots=(r0, *snap.robots[1:]), return_to_start=True, source=None)
    task = snap.tasks[2]
    home = leg(r0.position, r0.start)
    extra = leg(r0.position, task.position) + leg(task.position, r0.start) - home
    assert round_value(snap, [[2], []]) == pytest.approx(task.reward - snap.distance_cost * extra)
    assert round_value(snap, [[], []]) == 0.0
