"""The committed default checkpoints of the learned baselines (learned/checkpoints/sac-flat*.pt,
two-stage*.pt): each loads, its sidecar .json records the run that made it, and with it the
solvers solve a paper-static instance and the policies run a paper-dynamic episode (so
neither refuses every instance any more, and tests/solvers/test_contract.py covers them)."""

from __future__ import annotations

import json

import pytest

from mrta_opt.evaluator import evaluate
from mrta_opt.instance import Instance
from mrta_opt.solvers.run import solve
from tests.conftest import ROOT

torch = pytest.importorskip("torch")
pytestmark = pytest.mark.torch

CHECKPOINTS = ROOT / "learned" / "checkpoints"
DEFAULTS = {
    "sac-flat": "mrta-sac-flat/1",
    "sac-flat-dynamic": "mrta-sac-flat/1",
    "two-stage": "mrta-three-layer/1",
    "two-stage-dynamic": "mrta-three-layer/1",
}


@pytest.mark.parametrize("name", sorted(DEFAULTS))
def test_sidecar_describes_the_checkpoint(name):
    pt, side = CHECKPOINTS / f"{name}.pt", json.loads((CHECKPOINTS / f"{name}.json").read_text())
    data = torch.load(pt, map_location="cpu", weights_only=False)
    assert side["checkpoint"] == f"learned/checkpoints/{name}.pt"
    assert data["format"] == side["format"] == DEFAULTS[name]
    assert data["episode"] == side["episodes_done"] <= side["episodes_configured"]
    for key, value in side["config"].items():  # the config it was trained with, as stored in the file
        assert data["config"][key] == value, key
    assert data["config"]["family"] == ("paper-dynamic" if name.endswith("-dynamic") else "paper-static")
    assert pt.stat().st_size < 4_000_000


@pytest.mark.parametrize("solver", ["sac-flat", "two-stage"])
def test_default_checkpoint_solves_paper_static(solver):
    inst = Instance.load(ROOT / "instances" / "paper-static" / "paper-static-n40-m8-k3-s0.json")
    sol, _ = solve(solver, inst, time_limit=30.0, seed=0)  # no params: the default checkpoint
    ev = evaluate(inst, sol.routes)
    assert ev.feasible and ev.tasks_served > 0 and sol.objective == ev.objective


@pytest.mark.parametrize("policy", ["sac-flat", "two-stage"])
def test_default_checkpoint_runs_a_paper_dynamic_episode(policy):
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.simulator import simulate

    inst = Instance.load(ROOT / "instances" / "paper-dynamic" / "paper-dynamic-n50-m15-k3-s0.json")
    record = simulate(inst, make_policy(policy), seed=0, policy_name=policy)
    assert record.rounds >= 1 and record.tasks_completed > 0
