"""The batched training loop: E episodes acted on in one batch mean the same as E single
episodes; steps respect checkpoint boundaries; resume equals an uninterrupted run."""

import csv

import pytest
import torch

from mrta_opt.generate import generate
from learned.three_layer import checkpoint
from learned.three_layer.config import TrainConfig
from learned.three_layer.episodes import stack, static_decision
from learned.three_layer.individual_selection import picks_of, rollout, run_selection
from learned.three_layer.policy import batch_pools, batch_selection_state, pools_of, selection_state
from learned.three_layer.train import act, round_reward, steps, train

TINY = TrainConfig(
    episodes=6,
    n_tasks=(8, 10),
    n_robots=(3, 4),
    batch_size=4,
    buffer_size=20,
    selection_buffer_size=200,
    updates_per_episode=2,
    hidden=16,
    eval_every=0,
    eval_instances=1,
    checkpoint_every=3,
    envs_per_step=2,
)


def decisions(cfg, sizes=((9, 3), (6, 4), (10, 2))):
    return [static_decision(generate("paper-static", n=n, m=m, k=cfg.k, seed=s), cfg) for s, (n, m) in enumerate(sizes)]


def test_batch_pools_are_pools_of_each_decision():
    g = torch.Generator().manual_seed(0)
    n, m = torch.tensor([5, 3, 7]), torch.tensor([2, 4, 3])
    assign = torch.stack([torch.randint(0, int(m.max()), (7,), generator=g) % mi for mi in m])
    mask = torch.arange(7)[None] < n[:, None]
    pools = batch_pools(assign, mask, int(m.max()))
    for e in range(3):
        want = pools_of(assign[e, : n[e]].numpy(), int(m.max()))
        got = [[t for t in row if t >= 0] for row in pools.task[e * 4 : (e + 1) * 4].tolist()]
        assert got == want and pools.size[e * 4 : (e + 1) * 4].tolist() == [len(p) for p in want]


@pytest.mark.parametrize("distance", [False, True])
def test_one_batch_selects_what_each_decision_selects_alone(distance):
    cfg = TINY.replace(selection_distance=distance, use_position=distance, allow_stop=distance)
    nets = checkpoint.build_networks(cfg, seed=1)
    ds = decisions(cfg)
    st = stack(ds)
    g = torch.Generator().manual_seed(2)
    assign = torch.stack([torch.randint(0, len(d.robots), (int(st.n.max()),), generator=g) for d in ds])
    m = int(st.m.max())
    pools = batch_pools(assign, st.task_mask, m)
    state = batch_selection_state(st.robots, st.tasks, pools, cfg.k, st.robot_xy, st.task_xy, st.dist_weight)
    actions, running, _ = run_selection(nets["selector"], state, greedy=True, allow_stop=cfg.allow_stop)
    slots = picks_of(actions, running, state.available.shape[1])
    table = pools.task.tolist()
    for e, d in enumerate(ds):
        alone = pools_of(assign[e, : len(d.tasks)].numpy(), len(d.robots))
        picks, _ = rollout(
            nets["selector"],
            selection_state(d.robots, d.tasks, alone, cfg.k, d.space),
            greedy=True,
            allow_stop=cfg.allow_stop,
        )
        want = [[alone[i][s] for s in picks[i]] for i in range(len(d.robots))]
        got = [[table[e * m + i][s] for s in slots[e * m + i]] for i in range(len(d.robots))]
        assert got == want


def test_act_rewards_are_eq13_and_transitions_cover_every_pick():
    cfg = TINY
    nets = checkpoint.build_networks(cfg, seed=0)
    ds = decisions(cfg)
    st, acted = act(nets, ds, cfg, torch.Generator().manual_seed(5))
    assert acted.reward.shape == (3,)
    for e, d in enumerate(ds):
        assert float(acted.reward[e]) == pytest.approx(round_reward(d, acted.selected[e], cfg.k), abs=1e-5)
        assert sorted(t for sel in acted.selected[e] for t in sel) == sorted(
            set(t for sel in acted.selected[e] for t in sel)
        )
    tr = acted.transitions
    picks = int((tr["action"] >= 0).sum())
    assert picks == sum(len(sel) for sel_e in acted.selected for sel in sel_e)
    assert tr["reward"].shape == tr["row"].shape and torch.all(tr["done"][tr["action"] < 0] == 1)


def test_steps_never_cross_a_checkpoint_or_evaluation():
    cfg = TINY.replace(episodes=20, envs_per_step=4, checkpoint_every=6, eval_every=5)
    got = list(steps(0, cfg))
    assert sum(c for _, c in got) == 20 and all(c <= 4 for _, c in got)
    ends = [e + c for e, c in got]
    assert {6, 12, 18, 5, 10, 15, 20} <= set(ends)
    assert list(steps(12, cfg)) == [s for s in got if s[0] >= 12]  # a resume takes the same steps


def metrics(path):
    with open(path, newline="") as fh:
        return [{k: v for k, v in r.items() if k != "charts/wall_s"} for r in csv.DictReader(fh)]


@pytest.mark.parametrize("env", ["static", "dynamic"])
def test_resume_equals_an_uninterrupted_run(tmp_path, env):
    cfg = (
        TINY
        if env == "static"
        else TINY.replace(env="dynamic", family="paper-dynamic", critic_mode="td", n_tasks=(8, 8), n_robots=(4, 4))
    )
    train(cfg, tmp_path / "straight", progress=False)
    train(cfg.replace(episodes=3), tmp_path / "resumed", progress=False)
    train(cfg, tmp_path / "resumed", resume=True, progress=False)
    _, a, ea = checkpoint.load(tmp_path / "straight" / "checkpoint.pt")
    _, b, eb = checkpoint.load(tmp_path / "resumed" / "checkpoint.pt")
    assert ea == eb == 6
    for name in a:
        sa, sb = a[name].state_dict(), b[name].state_dict()
        assert all(torch.equal(sa[k], sb[k]) for k in sa), name
    assert metrics(tmp_path / "straight" / "metrics.csv") == metrics(tmp_path / "resumed" / "metrics.csv")


def test_envs_per_step_keeps_the_replay_of_one_episode_steps(monkeypatch):
    from learned.three_layer import train as train_mod

    seen = []
    real = train_mod.update
    monkeypatch.setattr(train_mod, "update", lambda *a: seen.append(len(a[2])) or real(*a))
    cfg = TINY.replace(episodes=5, envs_per_step=4, checkpoint_every=100)
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        train(cfg, d, progress=False)
    # steps of 4 and 1 episodes: updates_per_episode x episodes gradient steps after each
    assert len(seen) == cfg.updates_per_episode * cfg.episodes
    assert seen[:8] == [4] * 8 and seen[8:] == [5] * 2  # global buffer size when they ran


def test_resume_may_change_envs_per_step_only(tmp_path):
    from mrta_opt.errors import InputError

    train(TINY.replace(episodes=3), tmp_path / "r", progress=False)
    train(TINY.replace(envs_per_step=1), tmp_path / "r", resume=True, progress=False)
    assert checkpoint.load(tmp_path / "r" / "checkpoint.pt")[2] == 6
    with pytest.raises(InputError, match="envs_per_step"):
        train(TINY.replace(episodes=9, global_decode="pack"), tmp_path / "r", resume=True, progress=False)
