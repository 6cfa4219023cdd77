"""Size parameters have upper bounds, named in one line (issue 15 item 10): GA population = 1e9
was OOM-killed at 24 GB under a 1 s limit, PSO swarm = 1e9 raised MemoryError."""

from __future__ import annotations

import numpy as np
import pytest

from cli_checks import expect_bad_input
from mrta_opt.errors import InputError
from mrta_opt.solvers import decoder as decoder_mod
from mrta_opt.solvers.base import make_params
from mrta_opt.solvers.ga import MAX_POPULATION, GaParams
from mrta_opt.solvers.pso import PsoParams
from tests.conftest import ROOT, random_instance


@pytest.mark.parametrize(
    "params_type,field,value",
    [
        (GaParams, "population", 10**9),
        (GaParams, "population", 1),
        (GaParams, "generations", 10**12),
        (GaParams, "tournament", 10**9),
        (GaParams, "mutation", 1.5),
        (PsoParams, "swarm", 10**9),
        (PsoParams, "iterations", 10**12),
        (PsoParams, "vmax", 1e300),
        (PsoParams, "w", float("nan")),
    ],
)
def test_size_parameters_are_bounded(params_type, field, value):
    with pytest.raises(InputError) as err:
        make_params(params_type, {field: value})
    assert err.value.field == f"params.{field}"


def test_largest_population_is_accepted():
    assert make_params(GaParams, {"population": MAX_POPULATION}).population == MAX_POPULATION
    assert make_params(PsoParams, {"swarm": MAX_POPULATION}).swarm == MAX_POPULATION


@pytest.mark.parametrize(
    "solver,params,field",
    [
        ("ga", '{"population": 1000000000}', "params.population"),
        ("pso", '{"swarm": 1000000000}', "params.swarm"),
    ],
)
def test_cli_names_the_parameter(capsys, tmp_path, solver, params, field):
    inst = ROOT / "instances" / "tiny" / "uniform-n6-m2-k3-s0.json"
    expect_bad_input(
        capsys,
        "solve",
        inst,
        "--solver",
        solver,
        "--time-limit",
        "1",
        "--params",
        params,
        "-o",
        tmp_path / "s.json",
        words=(field,),
    )
    assert not (tmp_path / "s.json").exists()


def test_fitness_of_a_large_population_is_computed_in_bounded_chunks(monkeypatch):
    inst = random_instance(12, 3, seed=4)
    pop = np.random.default_rng(0).integers(0, 4, size=(50, 12), dtype=np.int16)
    whole = decoder_mod.Decoder(inst).fitness_many(pop)
    monkeypatch.setattr(decoder_mod, "ONEHOT_BYTES", 3 * 12 * 7)  # 7 rows a chunk
    seen = []
    real = np.packbits
    monkeypatch.setattr(decoder_mod.np, "packbits", lambda a, **kw: (seen.append(a.shape[0]), real(a, **kw))[1])
    chunked = decoder_mod.Decoder(inst).fitness_many(pop)
    assert np.array_equal(whole, chunked)
    assert max(seen) == 7 and sum(seen) == 50
