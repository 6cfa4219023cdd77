"""The solution format: unknown fields, extensions, and the optional fields the toolkit writes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate
from mrta_opt.instance import Instance
from mrta_opt.io import dumps, loads
from mrta_opt.solution import Solution

DATA = Path(__file__).parent / "data"


@pytest.fixture
def written() -> dict:
    """A solution as the toolkit writes it, every optional field present."""
    inst = Instance.load(DATA / "tiny.json")
    routes = {"A0": ["T0", "T1"], "A1": []}
    sol = Solution.from_evaluation(
        instance=inst.name,
        solver="hand",
        routes=routes,
        evaluation=evaluate(inst, routes),
        runtime_s=0.5,
        bound=100.0,
        seed=3,
        trace=[(0.1, 5.0)],
    )
    data = loads(dumps(sol.to_dict()))
    assert {"feasible", "seed", "gap", "trace"} <= set(data)
    return data


def test_written_solutions_load_back(written):
    again = Solution.from_dict(written)
    assert dumps(again.to_dict()) == dumps(written)


@pytest.mark.parametrize("key, hint", [("objectve", "objective"), ("runtime", "runtime_s"), ("notes", None)])
def test_unknown_solution_fields_are_errors(written, key, hint):
    # issue 15 item 15: a misspelt field was silently ignored (read as its default)
    written[key] = 1.0
    with pytest.raises(InputError) as info:
        Solution.from_dict(written)
    assert info.value.field == key and "unknown field" in str(info.value)
    assert (f"did you mean {hint!r}" in str(info.value)) == (hint is not None)


def test_solution_extensions_are_ignored(written):
    plain = dumps(Solution.from_dict(json.loads(json.dumps(written))).to_dict())
    written.update({"x-host": "lab-3", "x_params": {"population": [1, "x"]}})
    assert dumps(Solution.from_dict(written).to_dict()) == plain


def test_gap_is_type_checked(written):
    written["gap"] = "small"
    with pytest.raises(InputError) as info:
        Solution.from_dict(written)
    assert info.value.field == "gap"
