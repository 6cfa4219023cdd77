"""Writes the contract corpus beside this file (run from the repository root:
``python tests/data/contract/make_corpus.py``); tests/test_format_contract.py reads the files.

``{instance,solution,episode}/{good,bad,reader-only}/NAME.json``: ``good`` documents must pass
both the JSON Schema and the loader, ``bad`` ones must fail both, and ``reader-only`` ones
pass the schema but fail the loader, for the few checks JSON Schema cannot express (named in
each schema's description). A document's name says what it holds. Numbers beyond the float
range and lone surrogates are written as JSON text (``1e400``, ``"\\udc80"``), which is the
point: they are what a file may hold.
"""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
DATA = HERE.parent
BIG_FLOAT, BIG_INT = "__1e400__", "__BIGINT__"  # placeholders for numbers no Python float can hold


def text_of(doc: Any, indent: int | None = 1) -> str:
    text = json.dumps(doc, indent=indent)  # ensure_ascii: a lone surrogate is written as a \\udXXX escape
    return text.replace(f'"{BIG_FLOAT}"', "1e400").replace(f'"{BIG_INT}"', "1" + "0" * 400) + "\n"


def edit(base: dict, path: tuple, value: Any = None, *, delete: bool = False) -> dict:
    doc = copy.deepcopy(base)
    obj = doc
    for key in path[:-1]:
        obj = obj[key]
    if delete:
        del obj[path[-1]]
    else:
        obj[path[-1]] = value
    return doc


def instance_docs(base: dict) -> dict[str, dict[str, Any]]:
    minimal = {
        "format": "mrta-instance/1",
        "resources": ["r0"],
        "map": {"width": 1, "height": 1},
        "robots": [{"id": "A", "position": [0, 0], "capacity": [1]}],
        "tasks": [{"id": "T", "position": [1, 1], "demand": [1], "reward": 1}],
    }
    nulls = edit(base, ("name",), None)
    for key in ("distance_cost", "distance_rounding", "return_to_start", "speed", "horizon", "max_active_robots"):
        nulls[key] = None
    nulls["robots"][0].update(activation_cost=None, arrival_time=None)
    nulls["tasks"][0].update(release_time=None, service_time=None)
    good = {
        "tiny": base,
        "minimal": minimal,
        "nulls": nulls,
        "no-robots-no-tasks": {**minimal, "robots": [], "tasks": []},
        "extensions": {
            **edit(base, ("map", "x-unit"), "m"),
            "x-generator": {"tool": "t", "version": 2},
            "x_note": "\udc80 in an extension is never read",
        },
        "unicode-names": edit(edit(base, ("name",), "Zürich ☃ \U0001f600"), ("tasks", 0, "id"), "T\U0001f600"),
        "max-active-robots-2.0": edit(base, ("max_active_robots",), 2.0),
        "magnitude-at-limit": edit(edit(base, ("map", "width"), 1e12), ("tasks", 0, "reward"), 1e12),
        "dynamic": edit(edit(base, ("horizon",), 50.0), ("robots", 1, "arrival_time"), 5),
        "nint": edit(base, ("distance_rounding",), "nint"),
        "resources-64": {
            **minimal,
            "resources": [f"r{i}" for i in range(64)],
            "robots": [{"id": "A", "position": [0, 0], "capacity": [1] * 64}],
            "tasks": [{"id": "T", "position": [1, 1], "demand": [1] * 64, "reward": 1}],
        },
    }
    bad = {
        "not-an-object": [base],
        "format-wrong": edit(base, ("format",), "mrta-instance/2"),
        "format-missing": edit(base, ("format",), delete=True),
        "resources-missing": edit(base, ("resources",), delete=True),
        "map-missing": edit(base, ("map",), delete=True),
        "robots-missing": edit(base, ("robots",), delete=True),
        "tasks-missing": edit(base, ("tasks",), delete=True),
        "map-width-missing": edit(base, ("map", "width"), delete=True),
        "robot-id-missing": edit(base, ("robots", 0, "id"), delete=True),
        "robot-position-missing": edit(base, ("robots", 0, "position"), delete=True),
        "robot-capacity-missing": edit(base, ("robots", 0, "capacity"), delete=True),
        "task-reward-missing": edit(base, ("tasks", 0, "reward"), delete=True),
        "task-reward-null": edit(base, ("tasks", 0, "reward"), None),
        "unknown-top": edit(base, ("nmae",), "x"),
        "unknown-map": edit(base, ("map", "depth"), 1),
        "unknown-robot": edit(base, ("robots", 0, "activation_cst"), 1),
        "unknown-task": edit(base, ("tasks", 0, "rewrd"), 1),
        "name-number": edit(base, ("name",), 3),
        "name-lone-surrogate": edit(base, ("name",), "bad\udc80"),
        "robot-id-lone-surrogate": edit(base, ("robots", 0, "id"), "A\ud800"),
        "task-id-lone-surrogate": edit(base, ("tasks", 1, "id"), "\udfffT"),
        "resource-lone-surrogate": edit(base, ("resources", 0), "r\udc80"),
        "resources-duplicate": edit(base, ("resources",), ["r0", "r0"]),
        "resources-not-strings": edit(base, ("resources",), ["r0", 1]),
        "resources-65": {**good["resources-64"], "resources": [f"r{i}" for i in range(65)]},
        "width-zero": edit(base, ("map", "width"), 0),
        "width-negative": edit(base, ("map", "width"), -1),
        "width-string": edit(base, ("map", "width"), "10"),
        "width-bool": edit(base, ("map", "width"), True),
        "width-beyond-limit": edit(base, ("map", "width"), 1e13),
        "width-1e400": edit(base, ("map", "width"), BIG_FLOAT),
        "speed-zero": edit(base, ("speed",), 0),
        "speed-below-minimum": edit(base, ("speed",), 1e-13),
        "distance-cost-negative": edit(base, ("distance_cost",), -1),
        "distance-rounding-unknown": edit(base, ("distance_rounding",), "round"),
        "return-to-start-string": edit(base, ("return_to_start",), "yes"),
        "horizon-negative": edit(base, ("horizon",), -1),
        "max-active-robots-zero": edit(base, ("max_active_robots",), 0),
        "max-active-robots-1.5": edit(base, ("max_active_robots",), 1.5),
        "max-active-robots-bool": edit(base, ("max_active_robots",), True),
        "max-active-robots-huge-int": edit(base, ("max_active_robots",), BIG_INT),
        "position-three-values": edit(base, ("tasks", 0, "position"), [1, 2, 3]),
        "position-one-value": edit(base, ("tasks", 0, "position"), [1]),
        "position-negative": edit(base, ("robots", 0, "position"), [-1, 0]),
        "position-string": edit(base, ("robots", 0, "position"), ["0", 0]),
        "position-1e300": edit(base, ("tasks", 0, "position"), [1e300, 1]),
        "capacity-negative": edit(base, ("robots", 0, "capacity"), [-1, 3]),
        "capacity-bool": edit(base, ("robots", 0, "capacity"), [True, 3]),
        "capacity-not-a-list": edit(base, ("robots", 0, "capacity"), 5),
        "demand-string": edit(base, ("tasks", 0, "demand"), ["2", 1]),
        "reward-negative": edit(base, ("tasks", 0, "reward"), -1),
        "reward-bool": edit(base, ("tasks", 0, "reward"), True),
        "reward-1e400": edit(base, ("tasks", 0, "reward"), BIG_FLOAT),
        "reward-huge-int": edit(base, ("tasks", 0, "reward"), BIG_INT),
        "reward-beyond-limit": edit(base, ("tasks", 0, "reward"), 1e308),
        "service-time-negative": edit(base, ("tasks", 0, "service_time"), -0.5),
        "activation-cost-string": edit(base, ("robots", 0, "activation_cost"), "2"),
        "id-empty": edit(base, ("robots", 0, "id"), ""),
        "id-number": edit(base, ("tasks", 0, "id"), 7),
        "robots-not-a-list": edit(base, ("robots",), {"A0": {}}),
        "robot-not-an-object": edit(base, ("robots", 0), "A0"),
    }
    reader_only = {
        "capacity-length-not-k": edit(base, ("robots", 0, "capacity"), [5]),
        "demand-length-not-k": edit(base, ("tasks", 0, "demand"), [2, 1, 0]),
        "robot-ids-duplicate": edit(base, ("robots", 1, "id"), "A0"),
        "task-ids-duplicate": edit(base, ("tasks", 1, "id"), "T0"),
        "position-off-the-map": edit(base, ("tasks", 0, "position"), [11, 1]),
    }
    return {"good": good, "bad": bad, "reader-only": reader_only}


def solution_docs(base: dict) -> dict[str, dict[str, Any]]:
    good = {
        "tiny": base,
        "minimal": {"format": "mrta-solution/1", "routes": {}},
        "seeded-with-trace": {**base, "seed": 3, "trace": [[0.1, 5], [0.5, 7.0]], "feasible": True},
        "seed-2.0": {**base, "seed": 2.0},
        "seed-null": {**base, "seed": None},
        "bound-and-gap": {**base, "bound": 8.0, "gap": 0.125},
        "nulls": {**base, "objective": None, "reward": None, "bound": None, "feasible": None, "gap": None},
        "extension": {**base, "x-run": {"host": "h", "note": "\udc80 in an extension is never read"}},
        "largest-float": {**base, "objective": 1.7976931348623157e308},
        "unicode-ids": {**base, "routes": {"A\U0001f600": ["T☃"]}, "instance": "Zürich"},
    }
    bad = {
        "format-wrong": {**base, "format": "mrta-instance/1"},
        "routes-missing": {k: v for k, v in base.items() if k != "routes"},
        "routes-not-object": {**base, "routes": [["T0"]]},
        "route-not-list": {**base, "routes": {"A0": "T0"}},
        "route-task-number": {**base, "routes": {"A0": [0]}},
        "route-robot-lone-surrogate": {**base, "routes": {"A\udc80": ["T0"]}},
        "route-task-lone-surrogate": {**base, "routes": {"A0": ["T\udc80"]}},
        "instance-lone-surrogate": {**base, "instance": "tiny\udc80"},
        "solver-lone-surrogate": {**base, "solver": "\ud800"},
        "solver-number": {**base, "solver": 1},
        "instance-null": {**base, "instance": None},
        "seed-negative": {**base, "seed": -1},
        "seed-1.5": {**base, "seed": 1.5},
        "seed-string": {**base, "seed": "3"},
        "seed-bool": {**base, "seed": True},
        "seed-huge-int": {**base, "seed": BIG_INT},
        "objective-string": {**base, "objective": "7"},
        "objective-1e400": {**base, "objective": BIG_FLOAT},
        "objective-huge-int": {**base, "objective": BIG_INT},
        "bound-1e400": {**base, "bound": BIG_FLOAT},
        "runtime-string": {**base, "runtime_s": "0"},
        "optimal-string": {**base, "optimal": "yes"},
        "optimal-null": {**base, "optimal": None},
        "feasible-string": {**base, "feasible": "yes"},
        "gap-string": {**base, "gap": "x"},
        "trace-pair-short": {**base, "trace": [[1]]},
        "trace-pair-long": {**base, "trace": [[1, 2, 3]]},
        "trace-string": {**base, "trace": [["a", 1]]},
        "trace-bool": {**base, "trace": [[True, 1]]},
        "trace-1e400": {**base, "trace": [[0, BIG_FLOAT]]},
        "trace-huge-int": {**base, "trace": [[0, BIG_INT]]},
        "trace-not-list": {**base, "trace": {"0": 1}},
        "unknown-field": {**base, "objectiv": 1.0},
    }
    return {"good": good, "bad": bad, "reader-only": {}}


def episode_docs(full: dict) -> dict[str, dict[str, Any]]:
    # the variants carry the log's first events only: loading checks each event, replay
    # (not loading) checks the log against the scenario
    base = {**full, "events": full["events"][:6]}
    no_events = {k: v for k, v in base.items() if k != "events"}
    good = {
        "nearest-tiny": full,
        "no-events": no_events,
        "events-path": {**no_events, "events_path": "events-path.events.jsonl"},
        "seed-2.0": {**base, "seed": 2.0},
        "counts-whole-floats": {**base, "rounds": float(base["rounds"])},
        "bound-and-gap": {**base, "bound": base["return"] + 1.0, "gap": 0.5},
        "latency-nulls": {**base, "latency_s": {"p50": None, "p95": None, "max": None, "mean": None}},
        "extensions": {**base, "x-host": "h", "latency_s": {**base["latency_s"], "x_unit": "s"}},
        "no-latency-summary": {k: v for k, v in base.items() if k != "latency_s"},
    }
    bad = {
        "format-wrong": {**base, "format": "mrta-episode/2"},
        "unknown-field": {**base, "retrun": 1.0},
        "policy-missing": {k: v for k, v in base.items() if k != "policy"},
        "end-reason-unknown": {**base, "end_reason": "done"},
        "end-reason-running": {**base, "end_reason": "running"},
        "end-reason-number": {**base, "end_reason": 1},
        "seed-negative": {**base, "seed": -1},
        "seed-1.5": {**base, "seed": 1.5},
        "rounds-negative": {**base, "rounds": -1},
        "rounds-1.5": {**base, "rounds": 1.5},
        "tasks-completed-string": {**base, "tasks_completed": "1"},
        "noise-std-string": {**base, "noise_std": "0"},
        "return-1e400": {**base, "return": BIG_FLOAT},
        "return-huge-int": {**base, "return": BIG_INT},
        "end-time-bool": {**base, "end_time": True},
        "instance-lone-surrogate": {**base, "instance": "tiny\udc80"},
        "policy-number": {**base, "policy": 3},
        "events-not-list": {**base, "events": {"0": {}}},
        "event-not-object": {**base, "events": [1]},
        "event-type-missing": {**base, "events": [{"time": 0}]},
        "event-time-missing": {**base, "events": [{"type": "round"}]},
        "event-type-unknown": {**base, "events": [{"time": 0, "type": "teleport"}]},
        "event-time-negative": {**base, "events": [{"time": -1, "type": "round"}]},
        "event-time-string": {**base, "events": [{"time": "0", "type": "round"}]},
        "latency-not-object": {**base, "latency_s": [0.1]},
        "latency-unknown-key": {**base, "latency_s": {**base["latency_s"], "p99": 0.1}},
        "latency-negative": {**base, "latency_s": {**base["latency_s"], "p50": -1}},
        "round-latency-negative": {**base, "round_latencies_s": [-0.1]},
        "round-latencies-not-list": {**base, "round_latencies_s": 0.1},
        "bound-string": {**base, "bound": "x"},
        "gap-string": {**base, "gap": "x"},
        "events-path-number": {**no_events, "events_path": 3},
    }
    reader_only = {
        # the events_path file must exist and hold JSON Lines events; the schema sees a string
        "events-path-missing-file": {**no_events, "events_path": "no-such.events.jsonl"},
    }
    return {"good": good, "bad": bad, "reader-only": reader_only}


def not_json(base_text: str) -> dict[str, str]:
    """Texts that are not JSON as FORMATS.md reads it: both sides refuse them before any schema."""
    return {
        "json-nan-literal": base_text.replace('"speed": 1.0', '"speed": NaN'),
        "json-infinity-literal": base_text.replace('"speed": 1.0', '"speed": Infinity'),
        "json-repeated-key": base_text.replace('"speed": 1.0', '"speed": 1.0, "speed": 2.0'),
        "json-truncated": base_text[: len(base_text) // 2],
    }


def main() -> None:
    import sys

    sys.path.insert(0, str(DATA.parents[1]))
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.simulator import simulate
    from mrta_opt.instance import Instance

    inst = json.loads((DATA / "tiny.json").read_text())
    sol = json.loads((DATA / "tiny_solution.json").read_text())
    record = simulate(Instance.from_dict(inst), make_policy("nearest"), seed=0, policy_name="nearest")
    rec = json.loads(json.dumps(record.to_dict()))
    for fmt, docs in (
        ("instance", instance_docs(inst)),
        ("solution", solution_docs(sol)),
        ("episode", episode_docs(rec)),
    ):
        shutil.rmtree(HERE / fmt, ignore_errors=True)
        for verdict, named in docs.items():
            folder = HERE / fmt / verdict
            folder.mkdir(parents=True, exist_ok=True)
            for name, doc in named.items():
                # episode records on one line each: their event logs would be hundreds of lines
                (folder / f"{name}.json").write_text(text_of(doc, None if fmt == "episode" else 1))
    for name, text in not_json(json.dumps(inst, indent=1)).items():
        (HERE / "instance" / "bad" / f"{name}.json").write_text(text)
    (HERE / "episode" / "good" / "events-path.events.jsonl").write_text(
        "".join(json.dumps(e) + "\n" for e in rec["events"])
    )


if __name__ == "__main__":
    main()
