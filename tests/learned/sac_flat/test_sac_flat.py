"""The flat discrete SAC baseline (learned.sac_flat): state and masks, the repair rule, losses,
`mrta train` on a tiny budget, and the `sac-flat` solver and policy on its checkpoint."""

import json

import numpy as np
import pytest
import torch

from mrta_opt.cli import main
from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate_indices
from mrta_opt.generate import generate
from mrta_opt.solvers.base import Unsupported
from mrta_opt.solvers.run import solve
from learned.sac_flat import sac as fs
from learned.sac_flat.train import make_buffer, static_batch
from learned.three_layer.sequencing import InsertionSequencer

FLAT = {
    "method": "sac-flat",
    "n_max": 16,
    "m_max": 5,
    "envs_per_step": 4,
    "buffer_size": 40,
    "selection_buffer_size": None,
}


def tiny_cfg(**kw) -> fs.FlatConfig:
    base = dict(
        n_tasks=(8, 10), n_robots=(3, 4), n_max=16, m_max=5, hidden=16, batch_size=8, buffer_size=64, envs_per_step=4
    )
    return fs.FlatConfig(**{**base, **kw})


@pytest.fixture(scope="module")
def static_run(tmp_path_factory, tiny_config):
    """A tiny sac-flat training run through `mrta train` (shared by the solver tests)."""
    d = tmp_path_factory.mktemp("sac_flat")
    cfg = tiny_config(d / "tiny.toml", episodes=8, **FLAT)
    assert main(["train", "--config", str(cfg), "-o", str(d / "run"), "--quiet"]) == 0
    return d / "run"


def test_state_layout_and_masks():
    cfg = tiny_cfg()
    inst = generate("paper-static", n=9, m=3, k=3, seed=1)
    d = fs.instance_decision(inst)
    state, valid = fs.flat_state(cfg, d)
    assert state.shape == (cfg.state_dim,) and cfg.state_dim == 5 * 8 + 16 * 7
    robots = state[: 5 * 8].view(5, 8)
    tasks = state[5 * 8 :].view(16, 7)
    assert robots[:3, -1].tolist() == [1, 1, 1] and robots[3:].abs().sum() == 0  # availability, padding
    assert tasks[:9, -1].sum() == 9 and tasks[9:].abs().sum() == 0
    assert torch.allclose(tasks[:9, 3], torch.as_tensor(inst.reward / inst.reward.max(), dtype=torch.float32))
    assert valid[:, 0].all()  # "no allocation" is always possible
    assert not valid[9:, 1:].any() and not valid[:, 4:].any()  # padding tasks / robot slots
    fits = (inst.demand[:, None, :] <= inst.capacity[None, :, :]).all(-1)
    assert valid[:9, 1:4].numpy().tolist() == fits.tolist()
    # sampled actions never leave the mask
    nets = fs.build_networks(cfg, seed=0)
    acts = fs.act(
        nets["actor"],
        state.expand(200, -1),
        valid.expand(200, -1, -1),
        greedy=False,
        generator=torch.Generator().manual_seed(0),
    )
    assert valid.expand(200, -1, -1).gather(-1, acts.unsqueeze(-1)).all()


def test_repair_keeps_only_what_fits_in_reward_order():
    inst = generate("paper-static", n=10, m=3, k=3, seed=2)
    d = fs.instance_decision(inst)
    rng = np.random.default_rng(0)
    for _ in range(20):
        action = rng.integers(0, 4, size=10)
        kept = fs.repair(d, action)
        ev = evaluate_indices(inst, kept)
        assert ev.feasible, ev.violations
        for i, sel in enumerate(kept):
            assert all(action[j] == i + 1 for j in sel)
            assert [inst.reward[j] for j in sel] == sorted((inst.reward[j] for j in sel), reverse=True)
            # every task allocated to i but dropped did not fit on top of the ones kept before it
            for j in np.flatnonzero(action == i + 1):
                if j not in sel:
                    before = [x for x in sel if (-inst.reward[x], x) < (-inst.reward[j], j)]
                    assert not (inst.demand[before].sum(0) + inst.demand[j] <= inst.capacity[i] + 1e-9).all()
    everything_to_robot_0 = np.ones(10, int)
    assert sum(map(len, fs.repair(d, everything_to_robot_0)[1:])) == 0


def test_reward_is_eq13_in_value_units_and_eq4_subtracts_distance():
    inst = generate("paper-static", n=10, m=3, k=3, seed=3)
    d = fs.instance_decision(inst)
    routes = fs.sequence(InsertionSequencer(), d, fs.repair(d, np.arange(10) % 4))
    ev = evaluate_indices(inst, routes)
    eq13 = fs.reward_of(tiny_cfg(), d, routes) * d.value_scale
    assert eq13 == pytest.approx(ev.objective + ev.distance_cost, rel=1e-5)
    eq4 = fs.reward_of(tiny_cfg(global_reward="eq4"), d, routes) * d.value_scale
    assert eq4 == pytest.approx(ev.objective, rel=1e-5)
    raw = fs.reward_of(tiny_cfg(reward_scale="none"), d, routes)
    assert raw == pytest.approx(eq13, rel=1e-5)


@pytest.mark.parametrize("critic_mode", ["bandit", "td"])
def test_losses_finite_and_decreasing_on_a_fixed_batch(critic_mode):
    torch.manual_seed(0)
    cfg = tiny_cfg(critic_mode=critic_mode, critic_lr=3e-3, mixer_lr=3e-3, actor_lr=3e-3)
    nets = fs.build_networks(cfg, seed=0)
    buf = make_buffer(cfg)
    rng = np.random.default_rng(0)
    static_batch(nets, cfg, rng, torch.Generator().manual_seed(0), buf, InsertionSequencer(), 16)
    batch = buf.sample(16, rng)
    opt_c = torch.optim.Adam([*nets["critic"].parameters(), *nets["mixer"].parameters()], lr=3e-3)
    losses = []
    for _ in range(40):
        loss = fs.critic_loss(nets, batch, cfg)
        opt_c.zero_grad()
        loss.backward()
        opt_c.step()
        losses.append(loss.item())
    assert all(np.isfinite(losses)) and losses[-1] < 0.5 * losses[0]
    opt_a = torch.optim.Adam(nets["actor"].parameters(), lr=3e-3)
    a_losses = []
    for _ in range(40):
        a_loss, h = fs.actor_loss(nets, batch, cfg)
        opt_a.zero_grad()
        a_loss.backward()
        opt_a.step()
        a_losses.append(a_loss.item())
        assert torch.isfinite(h)
    assert all(np.isfinite(a_losses)) and a_losses[-1] < a_losses[0]


def test_config_checks_sizes_and_method():
    with pytest.raises(InputError, match="n_max"):
        tiny_cfg(n_tasks=(8, 20))
    with pytest.raises(InputError, match="method"):
        tiny_cfg(method="three-layer")
    with pytest.raises(InputError, match="unknown setting"):
        fs.FlatConfig.from_dict({"n_maxx": 3})


def test_config_refuses_a_flat_state_too_large_to_build():
    # n_max = 10**8 passed and `mrta train` was killed for memory building the networks
    for kw in ({"n_max": 10**8}, {"m_max": 10**6}, {"n_max": 10_000, "m_max": 1_000}):
        with pytest.raises(InputError) as exc:
            tiny_cfg(**kw)
        assert exc.value.field == "n_max" and "weights" in str(exc.value)
    assert tiny_cfg(n_max=50, m_max=15, hidden=128).state_dim > 0  # the paper-dynamic sizes still fit


def test_policy_refuses_a_scenario_with_another_k(static_run, tmp_path, capsys):
    # a K = 2 scenario under a K = 3 checkpoint was a numpy broadcast traceback in mrta simulate
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.simulator import simulate

    params = {"checkpoint": str(static_run / "checkpoint.pt")}
    inst = generate("paper-dynamic", n=8, m=3, k=2, seed=0)
    with pytest.raises(InputError, match="K = 2"):
        simulate(inst, make_policy("sac-flat", params=params), seed=0)
    with pytest.raises(InputError, match="K = 2"):
        fs.FlatPolicy(fs.load(static_run / "checkpoint.pt")[1]["actor"], fs.load(static_run / "checkpoint.pt")[0]).plan(
            generate("paper-static", n=8, m=3, k=2, seed=0)
        )
    inst.dump(tmp_path / "k2.json")
    assert (
        main(
            [
                "simulate",
                "--policy",
                "sac-flat",
                "--params",
                json.dumps(params),
                str(tmp_path / "k2.json"),
                "-o",
                str(tmp_path / "rec.json"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "K = 2" in err[0] and not (tmp_path / "rec.json").exists()


def test_tiny_train_writes_outputs_resumes_and_repeats(static_run, tmp_path, capsys, tiny_config):
    for name in ("checkpoint.pt", "resume.pt", "metrics.csv", "eval.csv", "curve.png", "run.json"):
        assert (static_run / name).is_file(), name
    cfg, nets, episode = fs.load(static_run / "checkpoint.pt")
    assert episode == 8 and cfg.n_max == 16 and set(nets) == set(fs.NETWORKS)
    rows = (static_run / "metrics.csv").read_text().splitlines()
    assert len(rows) == 9 and rows[-1].split(",")[8] != ""  # losses logged once updates ran
    assert json.loads((static_run / "run.json").read_text())["method"] == "sac-flat"
    cfg_path = tiny_config(tmp_path / "tiny.toml", episodes=8, **FLAT)
    assert main(["train", "--config", str(cfg_path), "-o", str(tmp_path / "a"), "--quiet", "--episodes", "4"]) == 0
    assert main(["train", "--config", str(cfg_path), "-o", str(tmp_path / "a"), "--quiet", "--resume"]) == 0
    assert "(4 -> 8)" in capsys.readouterr().out
    _, resumed, _ = fs.load(tmp_path / "a" / "checkpoint.pt")
    for name in ("actor", "critic"):  # resuming gives the same networks as one run (same seed)
        a, b = resumed[name].state_dict(), nets[name].state_dict()
        assert all(torch.equal(a[k], b[k]) for k in a), name


def test_chunked_training_equals_one_run_when_chunks_are_not_multiples_of_envs_per_step(tmp_path, tiny_config):
    # steps of envs_per_step episodes ran across checkpoint/eval boundaries, so a run trained
    # in chunks (the paper harness, paper/runs.py) differed from one trained straight through, and its
    # evaluations fell at episode 4 instead of 3; now steps stop at every boundary, as the
    # three-layer trainer's (learned.three_layer.train.steps)
    cfg = tiny_config(tmp_path / "c.toml", episodes=6, checkpoint_every=3, eval_every=3, **FLAT)  # E = 4
    assert main(["train", "--config", str(cfg), "-o", str(tmp_path / "one"), "--quiet"]) == 0
    assert main(["train", "--config", str(cfg), "-o", str(tmp_path / "two"), "--quiet", "--episodes", "3"]) == 0
    assert main(["train", "--config", str(cfg), "-o", str(tmp_path / "two"), "--quiet", "--resume"]) == 0
    _, one, _ = fs.load(tmp_path / "one" / "checkpoint.pt")
    _, two, _ = fs.load(tmp_path / "two" / "checkpoint.pt")
    for name in fs.NETWORKS:
        a, b = one[name].state_dict(), two[name].state_dict()
        assert all(torch.equal(a[k], b[k]) for k in a), name
    evals = (tmp_path / "one" / "eval.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in evals] == [3, 6]


def test_resuming_a_finished_run_says_so(tmp_path, capsys, tiny_config):
    # the summary line formatted the held-out objective read back from eval.csv (a string): traceback
    cfg = tiny_config(tmp_path / "f.toml", episodes=4, **FLAT)
    out = tmp_path / "run"
    assert main(["train", "--config", str(cfg), "-o", str(out), "--quiet"]) == 0
    capsys.readouterr()
    for episodes in ("4", "2"):
        assert main(["train", "--config", str(cfg), "-o", str(out), "--quiet", "--resume", "--episodes", episodes]) == 0
        line = capsys.readouterr().out
        assert "trained sac-flat 0 episodes (4 -> 4)" in line and "held-out greedy objective" in line


def test_solver_plans_feasibly_and_repeats(static_run, make_instance):
    params = {"checkpoint": str(static_run / "checkpoint.pt")}
    for case in (
        dict(n=6, m=2, seed=1),
        dict(n=7, m=2, seed=2, return_to_start=True),
        dict(n=12, m=3, seed=3),
        dict(n=16, m=4, seed=4),
    ):
        inst = make_instance(**case)
        sol, res = solve("sac-flat", inst, time_limit=1.0, seed=0, params=params)
        ev = evaluate_indices(inst, res.routes)
        assert ev.feasible and sol.objective == pytest.approx(ev.objective)
        assert res.trace and res.trace[-1][1] == pytest.approx(sol.objective)
        _, again = solve("sac-flat", inst, time_limit=1.0, seed=5, params=params)
        assert again.routes == res.routes  # argmax decode: the seed plays no part
    _, pick = solve("sac-flat", inst, time_limit=1.0, seed=0, params={**params, "sequencer": "none"})
    assert pick.info["sequencer"] == "PickOrderSequencer"


def test_solver_refuses_what_it_cannot_hold(static_run, make_instance, tmp_path, capsys):
    params = {"checkpoint": str(static_run / "checkpoint.pt")}
    with pytest.raises(Unsupported, match="n_max = 16"):
        solve("sac-flat", make_instance(n=17, m=2, seed=0), time_limit=1.0, params=params)
    with pytest.raises(Unsupported, match="m_max = 5"):
        solve("sac-flat", make_instance(n=8, m=6, seed=0), time_limit=1.0, params=params)
    with pytest.raises(Unsupported, match="K = 3"):
        solve("sac-flat", make_instance(n=8, m=2, k=2, seed=0), time_limit=1.0, params=params)
    big = make_instance(n=17, m=2, seed=0)
    path = tmp_path / "big.json"
    big.dump(path)
    assert (
        main(
            [
                "solve",
                "--solver",
                "sac-flat",
                "--params",
                json.dumps(params),
                str(path),
                "-o",
                str(tmp_path / "sol.json"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "n_max = 16" in err[0] and not (tmp_path / "sol.json").exists()


def test_solver_without_a_checkpoint_names_the_command(make_instance, monkeypatch, tmp_path):
    from learned.sac_flat.plugin import SacFlatSolver

    monkeypatch.setattr(SacFlatSolver, "default_checkpoint", tmp_path / "none.pt")
    with pytest.raises(Unsupported, match="mrta train --config learned/configs/sac_flat/sac-flat.toml"):
        solve("sac-flat", make_instance(n=6, m=2, seed=0), time_limit=1.0)
    with pytest.raises(InputError, match="params.checkpoint"):
        solve(
            "sac-flat",
            make_instance(n=6, m=2, seed=0),
            time_limit=1.0,
            params={"checkpoint": str(tmp_path / "missing.pt")},
        )


def test_cli_solve_with_the_trained_checkpoint(static_run, make_instance, tmp_path):
    inst = make_instance(n=10, m=3, seed=7)
    inst.dump(tmp_path / "inst.json")
    params = json.dumps({"checkpoint": str(static_run / "checkpoint.pt")})
    assert (
        main(
            [
                "solve",
                "--solver",
                "sac-flat",
                "--params",
                params,
                str(tmp_path / "inst.json"),
                "-o",
                str(tmp_path / "sol.json"),
            ]
        )
        == 0
    )
    assert main(["evaluate", str(tmp_path / "inst.json"), str(tmp_path / "sol.json")]) == 0


def test_dynamic_train_and_policy(tmp_path, tiny_config):
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.simulator import simulate

    cfg = tiny_config(tmp_path / "dyn.toml", env="dynamic", family="paper-dynamic", critic_mode="td", **FLAT)
    assert main(["train", "--config", str(cfg), "-o", str(tmp_path / "run"), "--quiet"]) == 0
    rows = (tmp_path / "run" / "metrics.csv").read_text().splitlines()
    assert len(rows) == 5
    policy = make_policy("sac-flat", params={"checkpoint": str(tmp_path / "run" / "checkpoint.pt")})
    inst = generate("paper-dynamic", n=10, m=4, k=3, seed=0)
    rec = simulate(inst, policy, seed=0)
    assert rec.tasks_completed >= 0 and rec.rounds >= 1
    # a round larger than the flat state is cut to it, not refused
    big = generate("paper-dynamic", n=30, m=4, k=3, seed=1)
    assert simulate(big, policy, seed=0).rounds >= 1
    with pytest.raises(InputError, match="params.checkpoint"):
        make_policy("sac-flat", params={"checkpoint": str(tmp_path / "missing.pt")})


@pytest.mark.parametrize("name, paper", [("sac-flat", "paper-static"), ("sac-flat-dynamic", "paper-dynamic")])
def test_configs_share_the_three_layer_budget_and_settings(name, paper):
    from pathlib import Path

    from learned.three_layer.config import TrainConfig, read_toml

    configs = Path(__file__).resolve().parents[3] / "learned" / "configs"
    cfg = fs.FlatConfig.from_dict(read_toml(configs / "sac_flat" / f"{name}.toml"))
    ref = TrainConfig.from_toml(configs / "three_layer" / f"{paper}.toml")
    same = (
        "env",
        "family",
        "n_tasks",
        "n_robots",
        "k",
        "episodes",
        "updates_per_episode",
        "envs_per_step",
        "batch_size",
        "buffer_size",
        "alpha",
        "tau",
        "gamma",
        "hidden",
        "actor_lr",
        "critic_lr",
        "mixer_lr",
        "critic_mode",
        "global_reward",
        "reward_scale",
        "dynamic_scale",
        "seed",
    )
    assert {f: getattr(cfg, f) for f in same} == {f: getattr(ref, f) for f in same}
    assert cfg.n_max >= cfg.n_tasks[1] and cfg.m_max >= cfg.n_robots[1]


def test_wrong_checkpoints_and_resume_states_are_one_line_errors(static_run, make_instance, tmp_path, tiny_config):
    from learned.three_layer.checkpoint import CheckpointError
    from learned.three_layer.plugin import DEFAULT_CHECKPOINT

    with pytest.raises(CheckpointError, match="sac-flat checkpoint"):
        solve(
            "sac-flat", make_instance(n=6, m=2, seed=0), time_limit=1.0, params={"checkpoint": str(DEFAULT_CHECKPOINT)}
        )  # a three-layer checkpoint
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="not a readable torch checkpoint"):
        fs.load(tmp_path / "junk.pt")
    other = tiny_config(tmp_path / "other.toml", episodes=8, alpha=0.2, **FLAT)
    with pytest.raises(CheckpointError, match="different config"):
        from learned.sac_flat.train import train
        from learned.three_layer.config import read_toml

        train(fs.FlatConfig.from_dict(read_toml(other)), static_run, resume=True, progress=False)
