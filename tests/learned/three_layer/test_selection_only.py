"""Individual Selection alone (ablation global_layer = false; learned.three_layer.selection_only): robots
take turns over one shared pool, so no task reaches two robots, each robot's picks fit, and a
robot stops only when nothing left fits it."""

import numpy as np
import pytest
import torch

from mrta_opt.evaluator import evaluate_indices
from mrta_opt.generate import generate
from learned.three_layer import checkpoint
from learned.three_layer.config import TrainConfig
from learned.three_layer.features import instance_features
from learned.three_layer.acting import forward, single


def sequential_selection(selector, robots, tasks, k, *, copies=1, greedy=True, generator=None):
    """One decision's turns through the one forward (no Global layer): per copy, per robot."""
    return forward(
        None,
        selector,
        single(robots, tasks),
        k=k,
        allow_stop=False,
        global_layer=False,
        decode="greedy" if greedy else "sample",
        samples=copies,
        generator=generator,
    ).selected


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
    (selected,) = sequential_selection(selector, robots, tasks, 3, greedy=True)
    flat = [j for sel in selected for j in sel]
    assert len(flat) == len(set(flat))  # each task at most once
    assert evaluate_indices(inst, selected).feasible
    taken: set[int] = set()
    for i, sel in enumerate(selected):  # instance order: robot i saw every task robots < i left
        taken.update(sel)
        left = inst.capacity[i] - inst.demand[sel].sum(0)
        rest = [j for j in range(inst.n) if j not in taken]
        assert not any((inst.demand[j] <= left + 1e-6).all() for j in rest), f"robot {i} stopped early"


def test_robots_choose_in_instance_order(selector):
    inst = generate("limited-robots", n=30, m=4, k=3, seed=3)
    robots, tasks = _features(inst)
    (fwd,) = sequential_selection(selector, robots, tasks, 3)
    (rev,) = sequential_selection(selector, robots.flip(0), tasks, 3)
    # the first robot to choose sees the whole pool: its picks do not depend on the others
    assert fwd[0] == sequential_selection(selector, robots[:1], tasks, 3)[0][0]
    assert rev[0] == sequential_selection(selector, robots[-1:], tasks, 3)[0][0]
    assert fwd[1:] != rev[::-1][1:]  # later robots see what the earlier ones left


def test_copies_are_independent_and_sampling_is_seeded(selector):
    inst = generate("paper-static", n=30, m=6, k=3, seed=4)
    robots, tasks = _features(inst)
    runs = [
        sequential_selection(
            selector, robots, tasks, 3, copies=5, greedy=False, generator=torch.Generator().manual_seed(7)
        )
        for _ in range(2)
    ]
    assert runs[0] == runs[1]  # same seed, same samples
    for sel in runs[0]:
        flat = [j for s in sel for j in s]
        assert len(flat) == len(set(flat)) and evaluate_indices(inst, sel).feasible
    assert len({str(s) for s in runs[0]}) > 1  # the copies drew different plans


def test_batched_turns_match_one_decision_at_a_time_and_record_transitions(selector):
    from learned.three_layer.config import TrainConfig
    from learned.three_layer.episodes import stack, static_decision
    from learned.three_layer.selection_only import select_sequentially

    cfg = TrainConfig(hidden=16)
    insts = [generate("paper-static", n=n, m=m, k=3, seed=s) for s, (n, m) in enumerate([(12, 3), (9, 4), (15, 2)])]
    st = stack([static_decision(inst, cfg) for inst in insts])
    turns = select_sequentially(selector, st, 3, greedy=True, allow_stop=False, record=True)
    for b, inst in enumerate(insts):
        robots, tasks = _features(inst)
        assert turns.selected[b] == sequential_selection(selector, robots, tasks, 3)[0]
        expected = sum(
            inst.reward[sel].sum() - inst.activation_cost[i] for i, sel in enumerate(turns.selected[b]) if sel
        ) / max(inst.reward.max(), inst.activation_cost.max())
        assert float(turns.reward[b]) == pytest.approx(expected, rel=1e-5)
    tr = turns.transitions
    picks = sum(len(s) for sel in turns.selected for s in sel)
    assert len(tr["row"]) == picks  # without "stop", one transition per pick
    m_max = st.robots.shape[1]
    for row, avail in zip(tr["row"].tolist(), tr["available"]):
        b, i = divmod(row, m_max)
        assert i < insts[b].m
        assert int(avail.sum()) <= int(turns.pool_size[row]) <= insts[b].n
    assert np.isfinite(tr["reward"].numpy()).all()


@pytest.mark.parametrize(
    "env, family, critic", [("static", "paper-static", "bandit"), ("dynamic", "paper-dynamic", "td")]
)
def test_training_without_the_global_layer_trains_only_selection(tmp_path, tiny_config, env, family, critic):
    import csv

    from mrta_opt.cli import main
    from learned.three_layer.plugin import load_policy

    cfg_path = tiny_config(tmp_path / "tiny.toml", env=env, family=family, critic_mode=critic, global_layer=False)
    assert main(["train", "--config", str(cfg_path), "-o", str(tmp_path / "run"), "--quiet"]) == 0
    cfg, nets, _ = checkpoint.load(tmp_path / "run" / "checkpoint.pt")
    assert cfg.global_layer is False
    fresh = checkpoint.build_networks(cfg, seed=cfg.seed)
    for name in ("actor", "critic", "mixer"):  # no Global transitions, no Global updates
        a, b = nets[name].state_dict(), fresh[name].state_dict()
        assert all(torch.equal(a[k], b[k]) for k in a), name
    a, b = nets["selector"].state_dict(), fresh["selector"].state_dict()
    assert not all(torch.equal(a[k], b[k]) for k in a)  # the selection layer did learn
    with open(tmp_path / "run" / "metrics.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert all(r["losses/global_critic"] == "" for r in rows) and rows[-1]["losses/selection_critic"] != ""
    policy = load_policy(tmp_path / "run" / "checkpoint.pt")
    assert policy.global_layer is False
    inst = generate("paper-static", n=20, m=4, k=3, seed=9)
    for mode in ("greedy", "sample"):
        plan = policy.plan(inst, mode=mode, n_samples=4)
        flat = [j for s in plan.selected for j in s]
        assert len(flat) == len(set(flat)) and evaluate_indices(inst, plan.routes).feasible


def test_checkpoints_without_the_field_keep_the_global_layer():
    from learned.three_layer.plugin import DEFAULT_CHECKPOINT, load_policy

    assert "global_layer" not in checkpoint.read(DEFAULT_CHECKPOINT)["config"]
    assert load_policy(DEFAULT_CHECKPOINT).global_layer is True
