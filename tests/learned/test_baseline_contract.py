"""The solver contract (tests/solvers/test_contract.py) for the learned baselines, which ship no
checkpoint (so the contract test itself sees them refuse): here each runs on a checkpoint of a
tiny training run — feasible, timely, traced, same routes for the same seed, never above the
enumerated optimum."""

import time

import pytest

import tests.solvers.test_contract as contract
from mrta_opt.cli import main
from mrta_opt.solvers.run import solve

FIELDS = {
    "sac-flat": {"method": "sac-flat", "n_max": 40, "m_max": 6, "envs_per_step": 4, "episodes": 8},
    "two-stage": {
        "global_reward": "eq4",
        "use_position": True,
        "allow_stop": True,
        "selection_distance": True,
        "sequencer": "none",
    },
}
CASES = {**contract.TINY, **contract.SMALL, "medium": contract.MEDIUM}


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory, tiny_config):
    out = {}
    for name, fields in FIELDS.items():
        d = tmp_path_factory.mktemp(name)
        cfg = tiny_config(d / "tiny.toml", **{"eval_every": 0, **fields})
        assert main(["train", "--config", str(cfg), "-o", str(d / "run"), "--quiet"]) == 0
        out[name] = {"checkpoint": str(d / "run" / "checkpoint.pt")}
    return out


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("name", list(FIELDS))
def test_contract_on_a_trained_checkpoint(checkpoints, make_instance, name, case):
    inst = make_instance(**CASES[case])
    runs = []
    for seed in (0, 0, 3):
        t0 = time.perf_counter()
        sol, res = solve(name, inst, time_limit=contract.LIMIT, seed=seed, params=checkpoints[name])
        contract._check_common(inst, sol, res, time.perf_counter() - t0, contract.LIMIT)
        runs.append(res.routes)
    assert runs[0] == runs[1]  # same seed, same routes (greedy decode: any seed, in fact)
    if case in contract.TINY:
        assert sol.objective <= contract._optimum(inst) + 1e-6
