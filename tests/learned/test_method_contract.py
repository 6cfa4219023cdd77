"""The contract every registered learned method keeps (learned/methods.py), as
tests/solvers/test_contract.py is the one of every solver: its tiny config trains a few
episodes through its ``mrta train`` function; a run stopped part-way and resumed writes the
same metrics.csv rows (wall-clock columns aside) and eval.csv (nco: validation.csv) as one never interrupted, and
the same checkpoint; each of its solvers passes the solver contract on the checkpoint it made
(feasible, timely, traced, same routes for the same seed, never above the enumerated
optimum); each of its simulator policies runs an episode on it. The registry agrees with the
entry points of pyproject.toml."""

from __future__ import annotations

import math
import time
import tomllib
from pathlib import Path

import pytest

import tests.solvers.test_contract as contract
from learned.kit.config import config_path
from learned.kit.runfolder import read_rows
from learned.methods import METHODS, Method, load
from mrta_opt.solvers import registry
from mrta_opt.solvers.base import make_params, refusal
from mrta_opt.solvers.run import solve

ROOT = Path(__file__).resolve().parents[2]
WALL = ("charts/wall_s", "charts/elapsed_s", "wall_s", "instances_per_s")  # (wall-clock columns)


def toml_text(data: dict) -> str:
    import json

    flat = "".join(f"{k} = {json.dumps(v)}\n" for k, v in data.items() if not isinstance(v, dict))
    tables = "".join(
        f"\n[{k}]\n" + "".join(f"{kk} = {json.dumps(vv)}\n" for kk, vv in v.items())
        for k, v in data.items()
        if isinstance(v, dict)
    )
    return flat + tables


def train(method: Method, out: Path, total: int, *, resume: bool) -> str:
    cfg = out.parent / f"{out.name}.toml"
    cfg.write_text(toml_text(dict(method.tiny)))
    res = load(method.trainer)(
        config=str(cfg), out=str(out), resume=resume, steps=total, seed=None, progress=False, command="test"
    )
    assert isinstance(res, str), res
    return res


def rows(path: Path, key: str) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in WALL} for r in read_rows(path, key)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """name -> (run straight through, run stopped at ``split`` and resumed)."""
    out = {}
    for name, m in METHODS.items():
        d = tmp_path_factory.mktemp(name)
        total = int(m.tiny[m.total_field])
        train(m, d / "straight", total, resume=False)
        train(m, d / "chunked", m.split, resume=False)
        train(m, d / "chunked", total, resume=True)
        out[name] = (d / "straight", d / "chunked")
    return out


def test_the_registry_names_real_objects_and_configs():
    for m in METHODS.values():
        assert m.description and m.tiny and m.split < int(m.tiny[m.total_field])
        assert hasattr(load(m.config), "from_dict") and callable(load(m.trainer))
        if m.loop is not None:
            from learned.kit.loop import Loop

            assert issubclass(load(m.loop), Loop)
        for stem in m.configs:
            data = tomllib.loads(config_path(stem).read_text())
            load(m.config).from_dict(data, source=stem)  # every config of the method reads as its config


def test_the_registry_agrees_with_the_entry_points():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]
    solvers, policies = project["mrta_opt.solvers"], project["mrta_opt.policies"]
    trainers = project["mrta_opt.trainers"]
    learned = {n for n, t in solvers.items() if t.startswith("learned.")}
    assert learned == {s for m in METHODS.values() for s in m.solvers}
    assert {n for n, t in policies.items() if t.startswith("learned.")} == {
        p for m in METHODS.values() for p in m.policies
    }
    for m in METHODS.values():
        if m.name in trainers:
            assert trainers[m.name] == m.trainer


@pytest.mark.parametrize("name", list(METHODS))
def test_trains_and_resumes_exactly(runs, name):
    m = METHODS[name]
    straight, chunked = runs[name]
    key = "step" if m.total_field == "steps" else "episode"
    a, b = rows(straight / m.metrics, key), rows(chunked / m.metrics, key)
    assert len(a) >= 2 and a == b, "a resumed run logged other rows than one never interrupted"
    assert rows(straight / m.evals, key) == rows(chunked / m.evals, key)
    for r in a:  # logged numbers are finite (empty cells: not measured at that row; words: labels)
        for k, v in r.items():
            try:
                x = float(v)
            except ValueError:
                continue
            assert math.isfinite(x), (k, v)


@pytest.mark.parametrize("case", [*contract.TINY, *contract.SMALL])
@pytest.mark.parametrize("solver", [s for m in METHODS.values() for s in m.solvers])
def test_its_solvers_keep_the_solver_contract_on_its_checkpoint(runs, make_instance, solver, case):
    from learned.methods import method_of_solver

    m = method_of_solver(solver)
    ckpt = runs[m.name][0] / "checkpoint.pt"
    if not ckpt.is_file() and (runs[m.name][0] / "last.pt").is_file():
        ckpt = runs[m.name][0] / "last.pt"
    inst = make_instance(**{**contract.TINY, **contract.SMALL}[case])
    limit = 5.0 if solver.endswith("+ls") else contract.LIMIT  # (+ls: a limit its local optimum comes first)
    # the policy's load (checkpoint read, torch's and numba's first calls of the process: ~1 s on
    # the shared box) is supports()'s, before the clock, as tests/solvers/test_contract.py's _run has it
    s = registry.get(solver)
    assert refusal(s, inst, make_params(s.params_type, {"checkpoint": str(ckpt)})) is None
    got = []
    for seed in (0, 0, 3):
        t0 = time.perf_counter()
        sol, res = solve(solver, inst, time_limit=limit, seed=seed, params={"checkpoint": str(ckpt)})
        contract._check_common(inst, sol, res, time.perf_counter() - t0, limit)
        got.append(res.routes)
    assert got[0] == got[1]  # same seed, same routes
    if case in contract.TINY:
        assert sol.objective <= contract._optimum(inst) + 1e-6


@pytest.mark.parametrize("policy", [p for m in METHODS.values() for p in m.policies])
def test_its_policies_run_a_simulator_episode_on_its_checkpoint(runs, policy):
    from learned.methods import method_of_solver
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.simulator import simulate
    from mrta_opt.generate import generate

    m = method_of_solver(policy)
    ckpt = runs[m.name][0] / "checkpoint.pt"
    if not ckpt.is_file() and (runs[m.name][0] / "last.pt").is_file():
        ckpt = runs[m.name][0] / "last.pt"
    inst = generate("paper-dynamic", n=10, m=4, k=3, seed=0)
    a = simulate(inst, make_policy(policy, params={"checkpoint": str(ckpt)}), seed=0)
    b = simulate(inst, make_policy(policy, params={"checkpoint": str(ckpt)}), seed=0)
    assert a.rounds >= 1 and a.return_ == b.return_


def test_configs_live_in_one_folder_per_method_and_old_paths_still_train(tmp_path, capsys):
    """learned/configs/<method>/: every registered config is found by its stem (one file of that
    name), every file belongs to a method, and `mrta train --config learned/configs/NAME.toml`
    (the path before the folders) trains the moved file, saying where it went."""
    from learned.kit.config import CONFIGS
    from mrta_opt.cli import main

    stems = {s for m in METHODS.values() for s in m.configs}
    files = sorted(CONFIGS.glob("*/*.toml"))
    assert not list(CONFIGS.glob("*.toml"))
    assert {f.stem for f in files} == stems and len(files) == len(stems)
    for stem in stems:
        assert config_path(stem).parent.parent == CONFIGS
    old = ROOT / "learned" / "configs" / "paper-static.toml"
    assert not old.exists()
    out = tmp_path / "run"
    assert (
        main(
            [
                "train",
                "--config",
                str(old),
                "-o",
                str(out),
                "--episodes",
                "1",
                "--quiet",
                "--set",
                "hidden=8",
                "--set",
                "n_tasks=[6, 6]",
                "--set",
                "n_robots=[2, 2]",
                "--set",
                "batch_size=2",
                "--set",
                "eval_every=0",
                "--set",
                "envs_per_step=1",
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert "moved to" in err and "three_layer/paper-static.toml" in err
    assert (out / "checkpoint.pt").is_file()
