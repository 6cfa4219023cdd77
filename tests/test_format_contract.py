"""One contract: the published JSON Schemas (schemas/*.schema.json) and the loaders
(:meth:`Instance.load`, :meth:`Solution.load`, :meth:`EpisodeRecord.load`) give the same verdict
on every document of the corpus in tests/data/contract/ (written by its make_corpus.py).

``good/`` documents pass both, ``bad/`` ones fail both; ``reader-only/`` ones pass the schema
and fail the loader, for the checks JSON Schema cannot express and each schema's description
names (one value per resource, unique ids, positions on the map, the events_path file). The
schema side reads a file as FORMATS.md defines JSON: UTF-8, no NaN/Infinity literals, no
repeated keys (a text that is not such JSON fails before any schema)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mrta_opt.dynamic.record import END_REASONS, EVENT_TYPES, FIELDS as EPISODE_FIELDS, EpisodeRecord
from mrta_opt.errors import InputError
from mrta_opt.instance import Instance
from mrta_opt.limits import MAX_RESOURCES, MAX_ROBOTS, MAX_TASKS
from mrta_opt.solution import Solution

jsonschema = pytest.importorskip("jsonschema")

ROOT = Path(__file__).resolve().parents[1]
CORPUS = Path(__file__).parent / "data" / "contract"
FORMATS = {
    "instance": ("mrta-instance-1", Instance.load),
    "solution": ("mrta-solution-1", Solution.load),
    "episode": ("mrta-episode-1", EpisodeRecord.load),
}
VERDICTS = {"good": (True, True), "bad": (False, False), "reader-only": (True, False)}


def _schema(name: str):
    schema = json.loads((ROOT / "schemas" / f"{name}.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


SCHEMAS = {fmt: _schema(name) for fmt, (name, _) in FORMATS.items()}


def _strict_json(text: str):
    def constant(name):
        raise ValueError(f"{name} is not JSON")

    def unique(pairs):
        keys = [k for k, _ in pairs]
        if len(set(keys)) != len(keys):
            raise ValueError("repeated key")
        return dict(pairs)

    return json.loads(text, parse_constant=constant, object_pairs_hook=unique)


def schema_accepts(fmt: str, path: Path) -> bool:
    try:
        doc = _strict_json(path.read_text(encoding="utf-8"))
    except ValueError:
        return False
    return SCHEMAS[fmt].is_valid(doc)


def loader_accepts(fmt: str, path: Path) -> bool:
    try:
        FORMATS[fmt][1](path)  # anything but InputError (OverflowError, UnicodeError, ...) fails the test
    except InputError as exc:
        assert "\n" not in str(exc), str(exc)  # one line
        return False
    return True


CASES = sorted(
    (fmt, verdict, p.name) for fmt in FORMATS for verdict in VERDICTS for p in (CORPUS / fmt / verdict).glob("*.json")
)


def test_the_corpus_is_there():
    count = {(fmt, v): sum(1 for c in CASES if c[:2] == (fmt, v)) for fmt in FORMATS for v in VERDICTS}
    assert all(count[(fmt, v)] >= 5 for fmt in FORMATS for v in ("good", "bad")), count
    assert len(CASES) >= 150


@pytest.mark.parametrize("fmt, verdict, name", CASES)
def test_schema_and_loader_agree(fmt, verdict, name):
    path = CORPUS / fmt / verdict / name
    want_schema, want_loader = VERDICTS[verdict]
    assert (schema_accepts(fmt, path), loader_accepts(fmt, path)) == (want_schema, want_loader)


def test_reader_only_checks_are_the_ones_the_schemas_name():
    names = {p.stem for p in (CORPUS / "instance" / "reader-only").glob("*.json")}
    described = SCHEMAS["instance"].schema["description"]
    for words, prefix in (
        ("one value per resource", ("capacity-length", "demand-length")),
        ("ids are unique", ("robot-ids-duplicate", "task-ids-duplicate")),
        ("positions lie on the map", ("position-off-the-map",)),
    ):
        assert words in described
        assert any(n.startswith(prefix) for n in names)
    assert not list((CORPUS / "solution" / "reader-only").glob("*.json"))  # none: the schema says it all


def test_schema_enums_and_limits_are_the_loaders():
    episode = SCHEMAS["episode"].schema["properties"]
    assert set(episode) == set(EPISODE_FIELDS)
    assert episode["end_reason"]["enum"] == list(END_REASONS)
    assert episode["events"]["items"]["properties"]["type"]["enum"] == list(EVENT_TYPES)
    inst = SCHEMAS["instance"].schema["properties"]
    assert (inst["resources"]["maxItems"], inst["robots"]["maxItems"], inst["tasks"]["maxItems"]) == (
        MAX_RESOURCES,
        MAX_ROBOTS,
        MAX_TASKS,
    )


def test_the_simulator_logs_only_known_event_types_and_end_reasons():
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.scenario import random_scenario
    from mrta_opt.dynamic.simulator import simulate

    import numpy as np

    seen, reasons = set(), set()
    for seed in range(4):
        inst = random_scenario(np.random.default_rng(seed), n=12, m=4, k=2)
        rec = simulate(inst, make_policy("auction"), seed=seed, noise_std=0.3)
        seen |= {e["type"] for e in rec.events}
        reasons.add(rec.end_reason)
    assert seen <= set(EVENT_TYPES) and reasons <= set(END_REASONS)
    assert {"round", "assign", "complete", "end"} <= seen
