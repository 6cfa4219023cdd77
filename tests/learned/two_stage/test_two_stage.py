"""The two-stage baseline (a three-layer configuration: positions in the Global layer,
distance-aware sequential selection, no Sequence layer) and the pick-order sequencer."""

import json
from pathlib import Path

import numpy as np
import pytest

from mrta_opt.cli import main
from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate_indices
from mrta_opt.generate import generate
from mrta_opt.solvers.base import Unsupported
from mrta_opt.solvers.run import solve
from learned.three_layer.config import TrainConfig
from learned.three_layer.plugin import load_policy
from learned.three_layer.sequencing import InsertionSequencer, PickOrderSequencer, default_sequencer, training_sequencer

CONFIGS = Path(__file__).resolve().parents[3] / "learned" / "configs"

TWO_STAGE = {
    "eval_every": 0,
    "global_reward": "eq4",
    "use_position": True,
    "allow_stop": True,
    "selection_distance": True,
    "sequencer": "none",
}


@pytest.fixture(scope="module")
def two_stage_run(tmp_path_factory, tiny_config):
    d = tmp_path_factory.mktemp("two_stage")
    cfg = tiny_config(d / "tiny.toml", **TWO_STAGE)
    assert main(["train", "--config", str(cfg), "-o", str(d / "run"), "--quiet"]) == 0
    return d / "run" / "checkpoint.pt"


def test_pick_order_sequencer_keeps_the_order():
    xy = np.random.default_rng(0).uniform(0, 20, size=(7, 2))
    assert PickOrderSequencer().order(np.zeros(2), xy) == list(range(7))
    assert isinstance(default_sequencer("none"), PickOrderSequencer)
    assert isinstance(training_sequencer("none"), PickOrderSequencer)
    assert isinstance(training_sequencer("auto"), InsertionSequencer)
    assert TrainConfig(sequencer="none").sequencer == "none"
    with pytest.raises(InputError, match="sequencer"):
        TrainConfig(sequencer="nearest")


@pytest.mark.parametrize("name, env", [("two-stage", "static"), ("two-stage-dynamic", "dynamic")])
def test_configs_are_the_two_stage_reading(name, env):
    cfg = TrainConfig.from_toml(CONFIGS / "two_stage" / f"{name}.toml")
    paper = TrainConfig.from_toml(
        CONFIGS / "three_layer" / ("paper-static.toml" if env == "static" else "paper-dynamic.toml")
    )
    assert (cfg.env, cfg.use_position, cfg.selection_distance, cfg.allow_stop, cfg.sequencer, cfg.global_reward) == (
        env,
        True,
        True,
        True,
        "none",
        "eq4",
    )
    assert cfg.global_layer
    # the same budget and Table 1 settings as the paper config of its environment
    same = (
        "episodes",
        "updates_per_episode",
        "envs_per_step",
        "batch_size",
        "buffer_size",
        "alpha",
        "gamma",
        "hidden",
        "family",
        "reward_scale",
        "global_decode",
        "dynamic_scale",
        "critic_mode",
    )
    assert all(getattr(cfg, f) == getattr(paper, f) for f in same)


def test_solver_without_a_checkpoint_names_the_command(make_instance, monkeypatch, tmp_path):
    from learned.two_stage.plugin import TwoStageSolver

    monkeypatch.setattr(TwoStageSolver, "default_checkpoint", tmp_path / "two-stage.pt")
    with pytest.raises(Unsupported, match="mrta train --config learned/configs/two_stage/two-stage.toml"):
        solve("two-stage", make_instance(n=6, m=2, seed=0), time_limit=1.0)
    from mrta_opt.dynamic.registry import make_policy

    monkeypatch.setattr("learned.two_stage.plugin.CHECKPOINTS", tmp_path)
    with pytest.raises(InputError, match="two-stage-dynamic.toml"):
        make_policy("two-stage")


def test_a_named_checkpoint_that_is_missing_names_params_checkpoint_and_the_two_stage_config(make_instance, tmp_path):
    # the message was the three-layer one: "checkpoint: ... not found; train one with
    # `mrta train --config learned/configs/three_layer/paper-static.toml`" (the wrong model to train)
    with pytest.raises(InputError) as exc:
        solve(
            "two-stage",
            make_instance(n=6, m=2, seed=0),
            time_limit=1.0,
            params={"checkpoint": str(tmp_path / "missing.pt")},
        )
    assert exc.value.field == "params.checkpoint" and "two-stage.toml" in str(exc.value)
    assert "paper-static.toml" not in str(exc.value)


def test_routes_run_in_pick_order(two_stage_run, make_instance):
    policy = load_policy(two_stage_run)  # sequencer "auto" follows the checkpoint's "none"
    assert isinstance(policy.sequencer, PickOrderSequencer) and policy.selection_distance and policy.use_position
    inst = make_instance(n=12, m=3, seed=3)
    plan = policy.plan(inst)
    assert plan.routes == plan.selected  # no reordering
    sol, res = solve("two-stage", inst, time_limit=1.0, seed=0, params={"checkpoint": str(two_stage_run)})
    assert [list(r) for r in res.routes] == plan.routes
    assert res.info["sequencer"] == "PickOrderSequencer"
    assert evaluate_indices(inst, res.routes).feasible and sol.objective == pytest.approx(plan.value)
    _, reordered = solve(
        "two-stage", inst, time_limit=1.0, seed=0, params={"checkpoint": str(two_stage_run), "sequencer": "insertion"}
    )
    assert sorted(map(sorted, reordered.routes)) == sorted(map(sorted, res.routes))  # same sets, maybe reordered


def test_cli_solve_and_simulate(two_stage_run, tmp_path, make_instance):
    inst = make_instance(n=10, m=3, seed=8)
    inst.dump(tmp_path / "inst.json")
    params = json.dumps({"checkpoint": str(two_stage_run)})
    assert (
        main(
            [
                "solve",
                "--solver",
                "two-stage",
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
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.simulator import simulate

    rec = simulate(
        generate("paper-dynamic", n=12, m=4, k=3, seed=0),
        make_policy("two-stage", params={"checkpoint": str(two_stage_run)}),
        seed=0,
    )
    assert rec.rounds >= 1


def test_training_scores_pick_order_when_there_is_no_sequence_layer():
    from learned.three_layer import checkpoint
    from learned.three_layer.train import make_policy

    cfg = TrainConfig(hidden=16, sequencer="none", selection_distance=True, use_position=True)
    nets = checkpoint.build_networks(cfg, seed=0)
    assert isinstance(make_policy(nets, cfg).sequencer, PickOrderSequencer)
    assert isinstance(make_policy(nets, cfg.replace(sequencer="auto")).sequencer, InsertionSequencer)


# one episode of each committed config (~3-4 s each: mostly the held-out evaluation at the end)
@pytest.mark.parametrize(
    "name, kind",
    [("two-stage", "solver"), ("two-stage-dynamic", "policy"), ("sac-flat", "solver"), ("sac-flat-dynamic", "policy")],
)
def test_committed_baseline_configs_train_and_run(tmp_path, name, kind):
    out = tmp_path / "run"
    folder = "sac_flat" if name.startswith("sac-flat") else "two_stage"
    assert (
        main(
            ["train", "--config", str(CONFIGS / folder / f"{name}.toml"), "-o", str(out), "--episodes", "1", "--quiet"]
        )
        == 0
    )
    params = {"checkpoint": str(out / "checkpoint.pt")}
    method = name.removesuffix("-dynamic")
    if kind == "solver":
        inst = generate("paper-static", k=3, seed=0)
        _, res = solve(method, inst, time_limit=5.0, seed=0, params=params)
        assert evaluate_indices(inst, res.routes).feasible
    else:
        from mrta_opt.dynamic.registry import make_policy
        from mrta_opt.dynamic.simulator import simulate

        assert simulate(generate("paper-dynamic", k=3, seed=0), make_policy(method, params=params), seed=0).rounds >= 1


def test_a_three_layer_checkpoint_is_not_run_as_two_stage(tmp_path, tiny_config, make_instance):
    # `two-stage` with a three-layer checkpoint solved silently with the three-layer policy
    from mrta_opt.dynamic.registry import make_policy

    cfg = tiny_config(tmp_path / "tiny.toml", episodes=1, eval_every=0, checkpoint_every=1)
    assert main(["train", "--config", str(cfg), "-o", str(tmp_path / "run"), "--quiet"]) == 0
    ck = str(tmp_path / "run" / "checkpoint.pt")
    with pytest.raises(InputError, match="not a two-stage checkpoint.*use_position = False") as exc:
        solve("two-stage", make_instance(n=6, m=2, seed=0), time_limit=1.0, params={"checkpoint": ck})
    assert exc.value.field == "params.checkpoint"
    with pytest.raises(InputError, match="two-stage-dynamic.toml") as exc:
        make_policy("two-stage", params={"checkpoint": ck})
    assert exc.value.field == "params.checkpoint"
    assert (
        solve("three-layer", make_instance(n=6, m=2, seed=0), time_limit=1.0, params={"checkpoint": ck})[0].objective
        is not None
    )


def test_the_two_stage_checkpoint_is_accepted(two_stage_run, make_instance):
    from learned.two_stage.plugin import not_two_stage

    assert not_two_stage(two_stage_run) is None
    solve("two-stage", make_instance(n=6, m=2, seed=0), time_limit=1.0, params={"checkpoint": str(two_stage_run)})
