"""The formats published as JSON Schema (schemas/*.schema.json) agree with the readers: every
committed instance and solution and a freshly written solution and episode record validate;
unknown fields fail and ``x-``/``x_`` extensions pass, in the schema as in the reader; each
schema names exactly the fields its reader knows."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from mrta_opt.dynamic.record import EpisodeRecord
from mrta_opt.errors import InputError
from mrta_opt.instance import FIELDS as INSTANCE_FIELDS, MAP_FIELDS, ROBOT_FIELDS, TASK_FIELDS, Instance
from mrta_opt.solution import FIELDS as SOLUTION_FIELDS, Solution

jsonschema = pytest.importorskip("jsonschema")

ROOT = Path(__file__).resolve().parents[1]
SCHEMAS = ROOT / "schemas"
DATA = Path(__file__).parent / "data"
TINY = DATA / "tiny.json"


def validator(name: str):
    schema = json.loads((SCHEMAS / f"{name}.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


INSTANCE, SOLUTION, EPISODE = (validator(n) for n in ("mrta-instance-1", "mrta-solution-1", "mrta-episode-1"))


def committed(fmt: str) -> list[Path]:
    files = [
        p
        for base in (ROOT / "instances", DATA)
        for p in sorted(base.rglob("*.json"))
        if "bad" not in p.relative_to(base).parts
    ]
    out = []
    for p in files:
        data = json.loads(p.read_text())
        if isinstance(data, dict) and data.get("format") == fmt:
            out.append(p)
    return out


def errors(v, doc) -> list[str]:
    return [e.message for e in v.iter_errors(doc)]


def test_every_committed_instance_validates():
    files = committed("mrta-instance/1")
    assert len(files) >= 50  # instances/ holds the sets; tests/data the hand-made ones
    for p in files:
        assert errors(INSTANCE, json.loads(p.read_text())) == [], p


def test_committed_and_written_solutions_validate(tmp_path):
    from mrta_opt import solve

    for p in committed("mrta-solution/1"):
        assert errors(SOLUTION, json.loads(p.read_text())) == [], p
    inst = Instance.load(TINY)
    for solver in ("greedy", "ga"):  # ga writes a seed and a trace too
        sol, _ = solve(solver, inst, time_limit=0.5, seed=1)
        out = tmp_path / f"{solver}.json"
        sol.dump(out)
        doc = json.loads(out.read_text())
        assert errors(SOLUTION, doc) == [], doc
    bounded = Solution.from_dict(
        {"format": "mrta-solution/1", "routes": {"A0": ["T0"]}, "objective": 5.0, "bound": 6.0, "optimal": False}
    ).to_dict()
    assert "gap" in bounded and errors(SOLUTION, bounded) == []


def test_written_episode_records_validate(tmp_path):
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.simulator import simulate

    inst = Instance.load(TINY)
    record = simulate(inst, make_policy("nearest"), seed=0, policy_name="nearest")
    inline, jsonl = tmp_path / "rec.json", tmp_path / "rec2.json"
    record.dump(inline)
    record.dump(jsonl, jsonl=True)
    for p in (inline, jsonl):
        doc = json.loads(p.read_text())
        assert errors(EPISODE, doc) == [], doc
        EpisodeRecord.load(p)
    assert json.loads(inline.read_text())["events"]


def test_schemas_name_exactly_the_fields_the_readers_know():
    s = INSTANCE.schema["properties"]
    assert set(s) == set(INSTANCE_FIELDS)
    assert set(s["map"]["properties"]) == set(MAP_FIELDS)
    assert set(s["robots"]["items"]["properties"]) == set(ROBOT_FIELDS)
    assert set(s["tasks"]["items"]["properties"]) == set(TASK_FIELDS)
    assert set(SOLUTION.schema["properties"]) == set(SOLUTION_FIELDS)
    rec = EpisodeRecord.from_dict(json.loads(json.dumps(_episode_doc())))
    assert set(EPISODE.schema["properties"]) == set(rec.to_dict()) | {"events_path"}


def _episode_doc() -> dict:
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.simulator import simulate

    return simulate(Instance.load(TINY), make_policy("nearest"), seed=0, policy_name="nearest").to_dict()


@pytest.mark.parametrize("path", [(), ("map",), ("robots", 0), ("tasks", 1)])
def test_unknown_fields_fail_and_extensions_pass_in_schema_and_reader(path):
    base = json.loads(TINY.read_text())

    def at(doc):
        obj = doc
        for key in path:
            obj = obj[key]
        return obj

    typo = copy.deepcopy(base)
    at(typo)["activation_cst"] = 1.0
    assert errors(INSTANCE, typo)
    with pytest.raises(InputError, match="activation_cst"):
        Instance.from_dict(typo)
    for key in ("x-generator", "x_note"):
        ext = copy.deepcopy(base)
        at(ext)[key] = {"tool": "t", "version": 2}
        assert errors(INSTANCE, ext) == []
        Instance.from_dict(ext)


def test_solution_unknown_field_and_extension():
    base = json.loads((DATA / "tiny_solution.json").read_text())
    assert errors(SOLUTION, {**base, "objectiv": 1.0})
    with pytest.raises(InputError, match="objectiv"):
        Solution.from_dict({**base, "objectiv": 1.0})
    assert errors(SOLUTION, {**base, "x-run": "abc"}) == []
    Solution.from_dict({**base, "x-run": "abc"})


@pytest.mark.parametrize(
    "file", ["wrong_format.json", "missing_format.json", "negative_capacity.json", "non_numeric_reward.json"]
)
def test_bad_files_the_schema_can_see_fail_both(file):
    doc = json.loads((DATA / "bad" / file).read_text())
    assert errors(INSTANCE, doc)
    with pytest.raises(InputError):
        Instance.from_dict(doc)
