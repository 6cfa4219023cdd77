"""ThreeLayerPolicy: determinism, greedy decoding, the fallback sequencer, the dynamic
adapter and the solver plugin."""

import itertools

import numpy as np
import pytest
import torch

from mrta_opt.dynamic.simulator import simulate
from mrta_opt.errors import InputError
from mrta_opt.generate import generate
from mrta_opt.solvers.run import solve
from learned.three_layer import checkpoint
from learned.three_layer.config import TrainConfig
from learned.three_layer.global_allocation import greedy_decode
from learned.three_layer.plugin import ThreeLayerLSSolver, ThreeLayerSolver, load_policy
from learned.three_layer.sequencing import InsertionSequencer, Sequencer


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory):
    cfg = TrainConfig(hidden=16, allow_stop=False)
    path = tmp_path_factory.mktemp("ckpt") / "tiny.pt"
    checkpoint.save(path, cfg, checkpoint.build_networks(cfg, seed=0), episode=0)
    return path


def test_same_seed_same_plan(ckpt, make_instance):
    policy = load_policy(ckpt, sequencer="insertion")
    inst = make_instance(20, 4, seed=2)
    a = policy.plan(inst, mode="sample", n_samples=6, seed=11)
    b = policy.plan(inst, mode="sample", n_samples=6, seed=11)
    assert a.routes == b.routes and a.value == b.value
    g1, g2 = policy.plan(inst), policy.plan(inst)
    assert g1.routes == g2.routes
    assert a.value >= g1.value - 1e-9  # best-of-N includes the greedy candidate


def test_greedy_decode_spreads_by_capacity_and_respects_mask():
    probs = torch.tensor([[0.6, 0.4, 0.0]] * 4)  # every task prefers robot 0; robot 2 masked
    demand = torch.ones(4, 1)
    cap = torch.tensor([[2.0], [2.0], [9.0]])
    out = greedy_decode(probs, demand, cap)
    assert sorted(out.tolist()) == [0, 0, 1, 1]
    full = greedy_decode(probs, demand, torch.tensor([[1.0], [1.0], [9.0]]))
    assert 2 not in full.tolist()  # nothing fits: argmax, never the masked robot


def test_insertion_sequencer_is_a_good_permutation():
    seq = InsertionSequencer()
    assert isinstance(seq, Sequencer)
    rng = np.random.default_rng(0)
    for p in (0, 1, 2, 5, 6):
        start, pts = rng.uniform(0, 20, 2), rng.uniform(0, 20, (p, 2))
        order = seq.order(start, pts)
        assert sorted(order) == list(range(p))
        if p >= 2:

            def length(o, start=start, pts=pts):
                return float(np.linalg.norm(np.diff(np.vstack([start, pts[list(o)]]), axis=0), axis=1).sum())

            best = min(length(o) for o in itertools.permutations(range(p)))
            assert length(order) <= 1.15 * best + 1e-9


def test_dynamic_adapter_runs_an_episode(ckpt):
    policy = load_policy(ckpt, sequencer="insertion")
    inst = generate("paper-dynamic", n=12, m=5, seed=0)
    rec = simulate(inst, policy, seed=0)
    assert rec.rounds >= 1 and rec.tasks_completed > 0
    assert rec.end_reason != "running"


def test_plugin_solves_via_runner(ckpt, make_instance):
    inst = make_instance(12, 3, seed=4)
    sol, res = solve(ThreeLayerSolver(), inst, time_limit=5, seed=0, params={"checkpoint": str(ckpt)})
    assert sol.feasible and sol.solver == "three-layer" and sol.objective == pytest.approx(res.info["policy_objective"])
    sol_s, _ = solve(
        ThreeLayerSolver(),
        inst,
        time_limit=5,
        seed=0,
        params={"checkpoint": str(ckpt), "mode": "sample", "n_samples": 4},
    )
    assert sol_s.feasible and sol_s.objective >= sol.objective - 1e-9
    sol_ls, _ = solve(ThreeLayerLSSolver(), inst, time_limit=5, seed=0, params={"checkpoint": str(ckpt)})
    assert sol_ls.feasible and sol_ls.objective >= sol.objective - 1e-9


def test_plugin_missing_checkpoint_is_a_clear_error(tmp_path, make_instance):
    with pytest.raises(InputError, match="not found.*mrta train"):
        solve(
            ThreeLayerSolver(),
            make_instance(5, 2),
            time_limit=1,
            seed=0,
            params={"checkpoint": str(tmp_path / "missing.pt")},
        )


def test_plugin_refuses_other_k(ckpt, make_instance):
    with pytest.raises(InputError, match="K = 2"):
        solve(ThreeLayerSolver(), make_instance(5, 2, k=2), time_limit=1, seed=0, params={"checkpoint": str(ckpt)})


def test_dynamic_adapter_refuses_a_scenario_with_another_k(ckpt, tmp_path, capsys):
    # a K = 2 scenario under a K = 3 checkpoint was a torch shape traceback in mrta simulate
    import json

    from mrta_opt.cli import main

    inst = generate("paper-dynamic", n=8, m=3, k=2, seed=0)
    with pytest.raises(InputError, match="K = 2"):
        simulate(inst, load_policy(ckpt, sequencer="insertion"), seed=0)
    inst.dump(tmp_path / "k2.json")
    # three-layer reaches the K check; two-stage refuses a three-layer checkpoint before it
    for policy, says in (("three-layer", "K = 2"), ("two-stage", "not a two-stage checkpoint")):
        assert (
            main(
                [
                    "simulate",
                    "--policy",
                    policy,
                    "--params",
                    json.dumps({"checkpoint": str(ckpt)}),
                    str(tmp_path / "k2.json"),
                    "-o",
                    str(tmp_path / "rec.json"),
                ]
            )
            == 2
        )
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and says in err[0] and not (tmp_path / "rec.json").exists()


def test_batched_sequencer_hook_is_used(ckpt, make_instance):
    class Reverse:
        calls = 0

        def order(self, start_xy, task_xy, mode="greedy", n_samples=16):
            raise AssertionError("order_many should be used")

        def order_many(self, starts, task_xys):
            Reverse.calls += 1
            assert len(starts) == len(task_xys) and all(len(t) > 1 for t in task_xys)
            return [list(range(len(t)))[::-1] for t in task_xys]

    policy = load_policy(ckpt, sequencer="insertion")
    inst = make_instance(20, 4, seed=5)
    selected = policy.plan(inst).selected
    saved = policy.sequencer
    try:
        policy.sequencer = Reverse()
        plan = policy.plan(inst)
    finally:
        policy.sequencer = saved
    assert Reverse.calls == 1 and plan.selected == selected
    assert plan.routes == [list(s) if len(s) < 2 else list(s)[::-1] for s in selected]


def test_inference_thread_count_is_restored(ckpt, make_instance):
    policy = load_policy(ckpt, sequencer="insertion")
    torch.set_num_threads(2)
    policy.plan(make_instance(10, 3, seed=1))
    assert torch.get_num_threads() == 2


def test_sequence_layer_runs_under_the_policy_thread_count(ckpt, make_instance):
    seen = []

    class Probe(InsertionSequencer):
        def order(self, start_xy, task_xy, mode="greedy", n_samples=16, **kw):
            seen.append(torch.get_num_threads())
            return super().order(start_xy, task_xy, mode=mode, n_samples=n_samples, **kw)

    policy = load_policy(ckpt, sequencer="insertion")
    old = policy.sequencer
    policy.sequencer = Probe()
    try:
        torch.set_num_threads(2)
        policy.plan(make_instance(16, 3, seed=2))
        simulate(generate("paper-dynamic", n=12, m=4, seed=0), policy, seed=0)
    finally:
        policy.sequencer = old
    assert seen and set(seen) == {1} and torch.get_num_threads() == 2


def test_distance_variant_is_registered_with_its_own_checkpoints(make_instance):
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.solvers import registry
    from learned.three_layer.plugin import DISTANCE_CHECKPOINT, DYNAMIC_DISTANCE_CHECKPOINT, ThreeLayerDistanceSolver

    assert isinstance(registry.get("three-layer-distance"), ThreeLayerDistanceSolver)
    inst = make_instance(14, 3, seed=2)
    sol, res = solve("three-layer-distance", inst, time_limit=5, seed=0)
    assert sol.feasible and sol.objective == pytest.approx(res.info["policy_objective"])
    assert load_policy(DISTANCE_CHECKPOINT).selection_distance
    pol = make_policy("three-layer-distance", time_limit=1.0)
    assert pol.selection_distance and pol is load_policy(DYNAMIC_DISTANCE_CHECKPOINT)
    rec = simulate(generate("paper-dynamic", n=12, m=5, seed=0), pol, seed=0)
    assert rec.rounds >= 1 and rec.end_reason != "running"


def test_n_samples_is_bounded_and_sampling_stops_at_the_deadline(ckpt, make_instance):
    # issue 15 item 10: n_samples = 10^6 ran 56 s on a 1 s limit
    from learned.three_layer import plugin, policy as policy_mod

    with pytest.raises(InputError, match="params.n_samples"):
        solve(
            ThreeLayerSolver(),
            make_instance(5, 2),
            time_limit=1,
            seed=0,
            params={"checkpoint": str(ckpt), "mode": "sample", "n_samples": 10**6},
        )
    assert plugin.ThreeLayerParams(mode="sample", n_samples=plugin.MAX_SAMPLES).n_samples == plugin.MAX_SAMPLES
    pol = load_policy(ckpt, sequencer="insertion")
    inst = make_instance(20, 4, seed=2)
    greedy = pol.plan(inst)
    # past its deadline the policy draws no batch beyond the first and orders only the greedy candidate
    late = pol.plan(inst, mode="sample", n_samples=plugin.MAX_SAMPLES, seed=3, deadline=0.0)
    assert late.routes == greedy.routes
    # more samples than one batch: several batches, still deterministic, never below greedy
    n = 2 * policy_mod.SAMPLE_BATCH + 5
    a = pol.plan(inst, mode="sample", n_samples=n, seed=3)
    b = pol.plan(inst, mode="sample", n_samples=n, seed=3)
    assert a.routes == b.routes and a.value >= greedy.value - 1e-9
