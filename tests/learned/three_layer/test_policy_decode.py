"""Item 1 of issue 11: the Global layer's decode (argmax / sample / pack) in training and at
inference, per-episode Env B normalisers, and the reward scale the critics learn in."""

import json

import numpy as np
import pytest
import torch

from mrta_opt.dynamic.simulator import Simulator, simulate
from mrta_opt.errors import InputError
from mrta_opt.generate import generate
from mrta_opt.solvers.run import solve
from learned.three_layer import checkpoint
from learned.three_layer import train as train_mod
from learned.three_layer.config import TrainConfig
from learned.three_layer.features import instance_features
from learned.three_layer.global_allocation import decode, greedy_decode, pack_sample
from learned.three_layer.plugin import ThreeLayerSolver, load_policy
from learned.three_layer.policy import ThreeLayerPolicy, pools_of
from learned.three_layer.train import train

TINY = TrainConfig(
    episodes=4,
    n_tasks=(8, 10),
    n_robots=(3, 4),
    batch_size=4,
    buffer_size=20,
    selection_buffer_size=200,
    updates_per_episode=1,
    hidden=16,
    eval_every=0,
    eval_instances=1,
    checkpoint_every=4,
    envs_per_step=2,
)


def probs_demand_capacity(seed=0, n=12, m=4):
    g = torch.Generator().manual_seed(seed)
    probs = torch.softmax(torch.randn(n, m, generator=g) * 2, -1)
    return probs, torch.rand(n, 2, generator=g) * 0.5, torch.rand(m, 2, generator=g) + 0.5


def test_decode_modes():
    probs, dem, cap = probs_demand_capacity()
    assert torch.equal(decode(probs, "argmax", demand=dem, capacity=cap, sample=False), probs.argmax(-1))
    assert torch.equal(decode(probs, "pack", demand=dem, capacity=cap, sample=False), greedy_decode(probs, dem, cap))
    draws = [
        decode(probs, "sample", demand=dem, capacity=cap, sample=False, generator=torch.Generator().manual_seed(s))
        for s in range(6)
    ]
    assert torch.equal(
        draws[0],
        decode(probs, "argmax", demand=dem, capacity=cap, sample=True, generator=torch.Generator().manual_seed(0)),
    )  # same draw
    assert len({tuple(d.tolist()) for d in draws}) > 1
    with pytest.raises(ValueError, match="decode"):
        decode(probs, "bogus", demand=dem, capacity=cap, sample=False)


def test_pack_sample_fills_pools_within_capacity_and_varies():
    g = torch.Generator().manual_seed(1)
    probs = torch.softmax(torch.randn(10, 3, generator=g) + torch.tensor([3.0, 0.0, 0.0]), -1)  # robot 0 favoured
    demand, cap = torch.ones(10, 1), torch.tensor([[3.0], [3.0], [4.0]])  # exactly 10 slots
    outs = set()
    for s in range(20):
        a = pack_sample(probs, demand, cap, torch.Generator().manual_seed(s))
        assert torch.equal(a, pack_sample(probs, demand, cap, torch.Generator().manual_seed(s)))
        assert sorted(np.bincount(a.numpy(), minlength=3).tolist()) == [3, 3, 4]  # every pool within capacity
        outs.add(tuple(a.tolist()))
    assert len(outs) > 1  # a draw, not a fixed packing
    masked = probs.clone()
    masked[:, 2] = 0.0
    masked = masked / masked.sum(-1, keepdim=True)
    for s in range(10):  # a robot with probability 0 is never chosen, even when nothing else fits
        assert 2 not in pack_sample(masked, demand, cap, torch.Generator().manual_seed(s)).tolist()


def tiny_policy(decode_mode, cfg=None):
    cfg = cfg or TrainConfig(hidden=16, allow_stop=False)
    nets = checkpoint.build_networks(cfg, seed=0)
    return ThreeLayerPolicy(
        nets["actor"], nets["selector"], k=cfg.k, use_position=False, allow_stop=False, global_decode=decode_mode
    ), nets


def test_greedy_inference_uses_the_configured_decode(make_instance):
    inst = make_instance(16, 4, seed=3)
    rf, tf, _ = instance_features(inst, False)
    for mode in ("argmax", "pack"):
        pol, nets = tiny_policy(mode)
        logits = nets["actor"](
            torch.as_tensor(rf)[None],
            torch.as_tensor(tf)[None],
            torch.ones(1, 4, dtype=torch.bool),
            torch.ones(1, 16, dtype=torch.bool),
        )[0]
        probs = torch.softmax(logits, -1)
        want = (
            probs.argmax(-1)
            if mode == "argmax"
            else greedy_decode(probs, torch.as_tensor(tf)[:, :3], torch.as_tensor(rf)[:, :3])
        )
        pools = pools_of(want.numpy(), 4)
        sel = pol.select(rf, tf)[0]
        assert all(set(s) <= set(p) for s, p in zip(sel, pools))  # each robot picks from its decoded pool
    pol, _ = tiny_policy("sample")
    a, b = pol.plan(inst, seed=1), pol.plan(inst, seed=1)
    assert a.routes == b.routes  # one seeded draw: repeatable


def test_old_checkpoints_load_as_pack_and_round(tmp_path, make_instance):
    cfg = TrainConfig(hidden=16, allow_stop=False)
    nets = checkpoint.build_networks(cfg, seed=0)
    checkpoint.save(tmp_path / "new.pt", cfg, nets, 0)
    data = torch.load(tmp_path / "new.pt", weights_only=True)
    for key in ("global_decode", "dynamic_scale", "envs_per_step", "reward_scale"):
        data["config"].pop(key)  # as written before these fields existed
    torch.save(data, tmp_path / "old.pt")
    old, _, _ = checkpoint.load(tmp_path / "old.pt")
    assert (old.global_decode, old.dynamic_scale, old.envs_per_step, old.reward_scale) == (
        "pack",
        "round",
        1,
        "max_reward",
    )
    assert checkpoint.load(tmp_path / "new.pt")[0].global_decode == "argmax"
    assert load_policy(tmp_path / "old.pt").global_decode == "pack"
    assert load_policy(tmp_path / "old.pt", decode="argmax").global_decode == "argmax"
    inst = make_instance(14, 3, seed=1)
    sol, res = solve(ThreeLayerSolver(), inst, time_limit=5, seed=0, params={"checkpoint": str(tmp_path / "new.pt")})
    assert res.info["decode"] == "argmax" and sol.feasible
    _, res = solve(
        ThreeLayerSolver(),
        inst,
        time_limit=5,
        seed=0,
        params={"checkpoint": str(tmp_path / "new.pt"), "decode": "pack", "mode": "sample", "n_samples": 3},
    )
    assert res.info["decode"] == "pack"
    with pytest.raises(InputError, match="params.decode"):
        solve(
            ThreeLayerSolver(),
            inst,
            time_limit=5,
            seed=0,
            params={"checkpoint": str(tmp_path / "new.pt"), "decode": "greedy"},
        )


def test_pack_training_uses_the_packing_decode(tmp_path, monkeypatch):
    from learned.three_layer import acting

    calls, greedy = [], []
    real, real_greedy = acting.pack_sample, acting.global_decode_of
    monkeypatch.setattr(acting, "pack_sample", lambda *a, **kw: calls.append(kw) or real(*a, **kw))
    monkeypatch.setattr(acting, "global_decode_of", lambda *a, **kw: greedy.append(kw) or real_greedy(*a, **kw))
    train(TINY.replace(global_decode="pack"), tmp_path / "pack", progress=False)
    assert calls and not greedy  # the sampled packing, never the greedy decode (eval_every = 0)
    assert checkpoint.load(tmp_path / "pack" / "checkpoint.pt")[0].global_decode == "pack"
    calls.clear()
    train(TINY, tmp_path / "argmax", progress=False)
    assert not calls  # k ~ π per task, one multinomial for the batch


DYN = TINY.replace(
    env="dynamic", family="paper-dynamic", critic_mode="td", n_tasks=(12, 12), n_robots=(6, 6), episodes=2
)


@pytest.mark.parametrize("mode", ["episode", "round"])
def test_env_b_normalisers_are_per_episode(tmp_path, monkeypatch, mode):
    seen: list[tuple[int, float, tuple]] = []
    real = train_mod.snapshot_decision

    def spy(snap, cfg, scale=None):
        d = real(snap, cfg, scale)
        cap = tuple(scale.capacity.tolist()) if scale is not None else None
        seen.append((snap.instance_name, d.value_scale, cap))
        return d

    monkeypatch.setattr(train_mod, "snapshot_decision", spy)
    train(DYN.replace(dynamic_scale=mode), tmp_path / mode, progress=False)
    by_episode: dict[str, set] = {}
    for name, value, cap in seen:
        by_episode.setdefault(name, set()).add((value, cap))
    assert len(by_episode) == 2 and len(seen) > 2
    if mode == "episode":  # one scale for every round of an episode
        assert all(len(v) == 1 for v in by_episode.values()), by_episode
    else:  # the original: the normaliser moves between rounds
        assert any(len(v) > 1 for v in by_episode.values())


def test_dynamic_policy_keeps_the_first_rounds_scale():
    pol, _ = tiny_policy("argmax")
    scales = []
    real = pol.round_scale
    pol.round_scale = lambda snap: scales.append((snap.round, real(snap))) or scales[-1][1]
    inst = generate("paper-dynamic", n=14, m=6, seed=2)
    simulate(inst, pol, seed=0)
    assert len(scales) > 2 and all(s is scales[0][1] for _, s in scales)
    first = Simulator(inst, seed=0).reset()
    from learned.three_layer.episodes import episode_scale

    want = episode_scale(first, TrainConfig())
    assert np.array_equal(scales[0][1].capacity, want.capacity) and scales[0][1].value == want.value
    n_before = len(scales)
    simulate(generate("paper-dynamic", n=14, m=6, seed=3), pol, seed=0)  # a new episode: a new scale
    assert scales[n_before][1] is not scales[0][1]


@pytest.mark.parametrize("scale", ["max_reward", "none"])
def test_reward_scale_sets_the_units_the_critics_learn(tmp_path, scale):
    cfg = TINY.replace(reward_scale=scale, episodes=2, updates_per_episode=0)
    train(cfg, tmp_path / scale, progress=False)
    state = torch.load(tmp_path / scale / "resume.pt", weights_only=True)
    stored = state["global_buffer"]["data"]["reward"].double()
    import csv

    with open(tmp_path / scale / "metrics.csv", newline="") as fh:
        raw = torch.tensor([float(r["charts/global_reward"]) for r in csv.DictReader(fh)], dtype=torch.float64)
    rng = np.random.default_rng(cfg.seed)  # the instances of the two episodes, as train drew them
    from learned.three_layer.episodes import sample_instance, static_decision

    vs = torch.tensor(
        [static_decision(sample_instance(cfg, rng), cfg).value_scale for _ in range(2)], dtype=torch.float64
    )
    want = raw if scale == "none" else raw / vs
    assert torch.allclose(stored, want, rtol=1e-5, atol=1e-5)
    assert json.loads(state["config"])["reward_scale"] == scale
