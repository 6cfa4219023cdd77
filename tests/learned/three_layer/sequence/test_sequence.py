"""Sequence Optimization layer: masking, path lengths, training, resume, checkpoints, quality."""

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from learned.three_layer.sequence.pointer import (  # noqa: E402
    PointerConfig,
    PointerNetwork,
    SequencePolicy,
    build,
    path_length,
    save_policy,
)
from learned.three_layer.sequence.train import TrainConfig, train  # noqa: E402
from mrta_opt.errors import InputError  # noqa: E402

pytestmark = pytest.mark.torch
COMMITTED = Path(__file__).resolve().parents[4] / "learned" / "checkpoints" / "sequence.pt"
TINY = TrainConfig(
    network=PointerConfig(hidden=16, critic_process=1),
    steps=4,
    batch=8,
    n_min=2,
    n_max=6,
    log_every=1,
    val_every=2,
    val_instances=4,
    checkpoint_every=2,
    actor_lr=1e-3,
    critic_lr=1e-3,
)


def params(module):
    return torch.cat([p.detach().flatten() for p in module.parameters()])


@pytest.mark.parametrize("decode", ["greedy", "sample"])
def test_padded_batch_decodes_permutations_of_real_tasks(decode):
    actor, _ = build(PointerConfig(hidden=16), seed=1)
    gen = torch.Generator().manual_seed(0)
    lengths = torch.tensor([1, 5, 3, 7, 2])
    start, locs = torch.rand(5, 2, generator=gen), torch.rand(5, 7, 2, generator=gen)
    # Padding far away with attractive coordinates would be picked if it were not masked.
    locs[torch.arange(7)[None] >= lengths[:, None]] = start.repeat_interleave(7 - lengths, 0)
    with torch.no_grad():
        actions, log_prob = actor(start, locs, lengths, decode=decode, generator=gen)
    assert actions.shape == (5, 7) and log_prob.shape == (5,)
    assert torch.isfinite(log_prob).all() and (log_prob <= 0).all()
    for row, n in zip(actions.tolist(), lengths.tolist()):
        assert sorted(row[:n]) == list(range(n))
        assert row[n:] == [-1] * (7 - n)


def test_sampled_log_prob_matches_probabilities():
    # exp(log_prob) over all orders of 3 tasks must sum to 1 (masking renormalises properly).
    actor, _ = build(PointerConfig(hidden=16), seed=2)
    start, locs = torch.rand(1, 2), torch.rand(1, 3, 2)
    gen = torch.Generator().manual_seed(0)
    with torch.no_grad():
        acts, logp = actor(start.expand(4000, 2), locs.expand(4000, 3, 2), generator=gen)
    seen = {tuple(a): float(lp) for a, lp in zip(acts.tolist(), logp.exp())}
    assert len(seen) == 6 and sum(seen.values()) == pytest.approx(1.0, abs=1e-5)


def test_path_length_open_closed_and_padding():
    start = torch.tensor([[0.0, 0.0]])
    locs = torch.tensor([[[3.0, 0.0], [3.0, 4.0], [9.0, 9.0]]])
    actions = torch.tensor([[0, 1, -1]])
    assert float(path_length(start, locs, actions)) == pytest.approx(7.0)
    assert float(path_length(start, locs, actions, closed=True)) == pytest.approx(12.0)


def test_tiny_training_writes_outputs_and_is_deterministic(tmp_path):
    rng_before = torch.get_rng_state()
    a = train(TINY, tmp_path / "a", export=tmp_path / "a.pt", progress=False)
    assert torch.equal(rng_before, torch.get_rng_state())  # global RNG untouched
    train(TINY, tmp_path / "b", export=tmp_path / "b.pt", progress=False, plot=False)
    train(dataclasses.replace(TINY, seed=1), tmp_path / "c", export=tmp_path / "c.pt", progress=False, plot=False)
    assert a["step"] == 4
    for name in ("checkpoint.pt", "scalars.csv", "curve.png"):
        assert (tmp_path / "a" / name).stat().st_size > 0
    with open(tmp_path / "a" / "scalars.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["step"]) for r in rows] == [1, 2, 3, 4]
    assert {"charts/avg_length", "losses/actor", "losses/critic"} <= set(rows[0])
    pa, pb, pc = (SequencePolicy.load(tmp_path / f"{k}.pt") for k in "abc")
    assert torch.equal(params(pa.network), params(pb.network))
    assert not torch.equal(params(pa.network), params(pc.network))
    start, tasks = np.array([3.0, 4.0]), np.random.default_rng(0).random((8, 2)) * 20
    for mode in ("greedy", "sample"):
        assert pa.order(start, tasks, mode=mode, seed=5) == pb.order(start, tasks, mode=mode, seed=5)
    assert (tmp_path / "a.json").is_file()


def test_resume_continues_exactly(tmp_path):
    straight = train(
        dataclasses.replace(TINY, steps=6), tmp_path / "s", export=tmp_path / "s.pt", progress=False, plot=False
    )
    train(TINY, tmp_path / "r", progress=False, plot=False)
    resumed = train(
        dataclasses.replace(TINY, steps=6),
        tmp_path / "r",
        resume=True,
        export=tmp_path / "r.pt",
        progress=False,
        plot=False,
    )
    assert straight["step"] == resumed["step"] == 6
    with open(tmp_path / "r" / "scalars.csv") as fh:
        assert [int(r["step"]) for r in csv.DictReader(fh)] == [1, 2, 3, 4, 5, 6]
    p_s, p_r = SequencePolicy.load(tmp_path / "s.pt"), SequencePolicy.load(tmp_path / "r.pt")
    assert torch.equal(params(p_s.network), params(p_r.network))


def test_greedy_baseline_with_entropy_bonus_trains_actor_only(tmp_path):
    # entropy_coef > 0 on batches of different n: masked entries must not turn gradients NaN.
    cfg = dataclasses.replace(TINY, baseline="greedy", steps=2, entropy_coef=0.05)
    train(cfg, tmp_path / "g", export=tmp_path / "g.pt", progress=False, plot=False)
    with open(tmp_path / "g" / "scalars.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["losses/critic"] for r in rows] == ["", ""] and all(r["losses/actor"] for r in rows)
    assert all(float(r["charts/entropy"]) > 0 for r in rows)
    fresh, _ = build(cfg.network, cfg.seed)
    trained = params(SequencePolicy.load(tmp_path / "g.pt").network)
    assert torch.isfinite(trained).all() and not torch.equal(params(fresh), trained)


def test_entropy_is_that_of_the_masked_choices():
    # With a uniform pointer (all logits equal) the summed entropy is log(n!) for n real tasks.
    actor, _ = build(PointerConfig(hidden=8, n_glimpses=0), seed=0)
    with torch.no_grad():
        actor.pointer.v.zero_()
        _, _, ent = actor(torch.rand(2, 2), torch.rand(2, 4, 2), torch.tensor([4, 2]), return_entropy=True)
    assert ent.tolist() == pytest.approx([np.log(24.0), np.log(2.0)], abs=1e-5)


def test_mismatched_checkpoints_are_rejected(tmp_path):
    train(TINY, tmp_path / "run", export=tmp_path / "p.pt", progress=False, plot=False)
    with pytest.raises(InputError, match="hidden"):
        SequencePolicy.load(tmp_path / "p.pt", expected=PointerConfig(hidden=32, critic_process=1))
    bigger = dataclasses.replace(TINY, network=PointerConfig(hidden=32, critic_process=1), steps=6)
    with pytest.raises(InputError, match="network"):
        train(bigger, tmp_path / "run", resume=True, progress=False, plot=False)
    # A file whose weights do not fit its own stated config names the offending tensor.
    actor = PointerNetwork(PointerConfig(hidden=16))
    save_policy(tmp_path / "bad.pt", actor, map_size=20.0, return_to_start=False)
    data = torch.load(tmp_path / "bad.pt", weights_only=True)
    data["actor"]["pointer.v"] = torch.zeros(17)
    torch.save(data, tmp_path / "bad.pt")
    with pytest.raises(InputError, match=r"actor\.pointer\.v: shape \(17,\)"):
        SequencePolicy.load(tmp_path / "bad.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="junk.pt"):
        SequencePolicy.load(tmp_path / "junk.pt")


@pytest.mark.parametrize("config", [PointerConfig(hidden=16), PointerConfig(hidden=16, n_glimpses=2, tanh_clip=0.0)])
def test_single_instance_greedy_matches_batched_decoder(config):
    actor, _ = build(config, seed=3)
    policy = SequencePolicy(actor)
    rng = np.random.default_rng(4)
    for n in (2, 3, 7, 20):
        start, tasks = rng.random(2) * 20, rng.random((n, 2)) * 20
        with torch.no_grad():
            batched, _ = actor(
                torch.tensor(start, dtype=torch.float32)[None] / 20,
                torch.tensor(tasks, dtype=torch.float32)[None] / 20,
                decode="greedy",
            )
        assert policy.order(start, tasks) == batched[0].tolist()


@pytest.mark.parametrize("config", [PointerConfig(hidden=16), PointerConfig(hidden=16, n_glimpses=1, tanh_clip=10.0)])
def test_one_round_batched_over_robots_matches_per_robot_orders(config):
    actor, _ = build(config, seed=5)
    policy = SequencePolicy(actor)
    rng = np.random.default_rng(6)
    for _ in range(20):  # robots with 0, 1 or many tasks side by side (padding in the batch)
        r = int(rng.integers(1, 8))
        starts = rng.random((r, 2)) * 20
        xys = [rng.random((int(rng.integers(0, 9)), 2)) * 20 for _ in range(r)]
        assert policy.order_many(starts, xys) == [policy.order(starts[i], xys[i]) for i in range(r)]


def test_order_edge_cases_and_best_of_n(tmp_path):
    actor, _ = build(PointerConfig(hidden=16), seed=0)
    policy = SequencePolicy(actor)
    assert policy.order([1.0, 1.0], np.zeros((0, 2))) == []
    assert policy.order([1.0, 1.0], [[2.0, 2.0]], mode="sample") == [0]
    rng = np.random.default_rng(1)
    start, tasks = rng.random(2) * 20, rng.random((9, 2)) * 20
    greedy = policy.order(start, tasks)
    best = policy.order(start, tasks, mode="sample", n_samples=16, generator=torch.Generator().manual_seed(3))
    assert sorted(best) == list(range(9))
    assert policy.length(start, tasks, best) <= policy.length(start, tasks, greedy)
    with pytest.raises(InputError, match="mode"):
        policy.order(start, tasks, mode="beam")


@pytest.mark.skipif(not COMMITTED.is_file(), reason="no committed sequence checkpoint")
def test_committed_checkpoint_beats_random_order():
    # Random order is ~110 % above the optimum at n = 10 (reports/learned/sequence_eval.md); a
    # trained policy must be far below it. (The committed one is still above nearest
    # neighbour, so that stronger bar is reported, not asserted.)
    from learned.three_layer.sequence.evaluate import instances

    policy = SequencePolicy.load(COMMITTED)
    assert policy.network.config.hidden >= 128
    starts, tasks = instances(10, 40, seed=7)
    rng = np.random.default_rng(7)
    learned = np.mean([policy.length(s, t, policy.order(s, t)) for s, t in zip(starts, tasks)])
    rand = np.mean([policy.length(s, t, rng.permutation(10)) for s, t in zip(starts, tasks)])
    assert learned < 0.7 * rand


def test_leave_one_out_baseline_and_fine_tuning_start(tmp_path):
    cfg = dataclasses.replace(TINY, baseline="samples", samples=4, steps=2)
    train(cfg, tmp_path / "s", export=tmp_path / "s.pt", progress=False, plot=False)
    with open(tmp_path / "s" / "scalars.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["losses/critic"] for r in rows] == ["", ""] and all(r["losses/actor"] for r in rows)
    first = params(SequencePolicy.load(tmp_path / "s.pt").network)
    # --init: a fresh run (step 0) starting from those weights, not from the seed's
    summary = train(
        dataclasses.replace(cfg, steps=1, seed=7),
        tmp_path / "f",
        export=tmp_path / "f.pt",
        progress=False,
        plot=False,
        init=tmp_path / "s.pt",
    )
    assert summary["step"] == 1 and summary["init"]["step"] == 2
    tuned = params(SequencePolicy.load(tmp_path / "f.pt").network)
    seeded, _ = build(cfg.network, 7)
    assert (tuned - first).abs().max() < (tuned - params(seeded)).abs().max()
    with pytest.raises(InputError, match="samples"):
        dataclasses.replace(cfg, samples=1)
    with pytest.raises(InputError):  # another network shape cannot be a starting point
        train(
            dataclasses.replace(cfg, network=PointerConfig(hidden=8, critic_process=1)),
            tmp_path / "g",
            progress=False,
            plot=False,
            init=tmp_path / "s.pt",
        )


def test_resume_redoes_the_rows_after_its_checkpoint_once(tmp_path):
    # rows logged after the last checkpoint (a run killed between checkpoints, here after
    # step 3's row and part-way through step 4's) were kept and logged again by the resumed
    # run: scalars.csv held steps 1 2 3 3 4 with a merged half row
    cfg = dataclasses.replace(TINY, checkpoint_every=2)
    run = tmp_path / "k"
    train(dataclasses.replace(cfg, steps=2), run, progress=False, plot=False)  # checkpoint at step 2
    with open(run / "scalars.csv", "a", newline="") as fh:
        fh.write("3,999,1.0,,0.1,,1,0.001,1,0.1\r\n4,9,1.")
    train(cfg, run, resume=True, progress=False, plot=False)
    with open(run / "scalars.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["step"]) for r in rows] == [1, 2, 3, 4] and rows[2]["n"] != "999"


def test_a_fresh_run_never_replaces_one(tmp_path, capsys):
    # a fresh run in a folder holding one deleted its scalars.csv and trained over its checkpoint
    from learned.three_layer.sequence.train import main

    train(TINY, tmp_path / "r", progress=False, plot=False)
    before = (tmp_path / "r" / "checkpoint.pt").read_bytes()
    with pytest.raises(InputError, match="already holds a run"):
        train(TINY, tmp_path / "r", progress=False, plot=False)
    cfg = tmp_path / "s.toml"
    cfg.write_text("steps = 2\nbatch = 4\nn_max = 4\n[network]\nhidden = 8\n")
    assert main(["--config", str(cfg), "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "-o" in err and "--resume" in err
    assert (tmp_path / "r" / "checkpoint.pt").read_bytes() == before
