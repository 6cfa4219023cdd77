"""Readable names for solver variants in tables and figures: ``three-layer (16 samples)``,
``ga (1 s)``, ``ga (pop size 50, 5 s)`` rather than ``three-layer{"mode":"sample","n_samples":16}``.

A solver run with one parameter set and one time limit keeps its bare name; otherwise each
variant names what sets it apart (its parameter overrides, its time limit, or both). The label
is the run record's own ``label`` field; ``solver`` stays the registered name. Every table and
figure groups runs by :func:`label_of`.
"""

from __future__ import annotations

import json
from typing import Any, Iterable, Mapping

from mrta_opt.bench.record import RunRecord


def label_of(row: Mapping[str, Any]) -> str:
    """What tables and figures call a run: its variant label, or its solver when unlabelled."""
    return row.get("label") or row["solver"]


def _value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (list, tuple)):
        return "/".join(_value(x) for x in v)
    if isinstance(v, Mapping):
        return json.dumps(v, sort_keys=True, separators=(",", ":"))
    return str(v)


def readable_params(params: Mapping[str, Any] | None) -> list[str]:
    """Phrases for a parameter override set, in key order: ``{"mode": "sample", "n_samples": 16}``
    -> ``["16 samples"]``; ``{"sequencer": "insertion"}`` -> ``["insertion sequencer"]``;
    ``{"pop_size": 50}`` -> ``["pop size 50"]``; booleans name the switch (``no symmetry breaking``)."""
    p = dict(params or {})
    out: list[str] = []
    if p.get("mode") == "sample":
        p.pop("mode")
        n = p.pop("n_samples", None)
        out.append(f"{_value(n)} samples" if n is not None else "sampling")
    for key in sorted(p):
        v = p[key]
        words = key.replace("_", " ")
        if key == "n_samples":
            out.append(f"{_value(v)} samples")
        elif key in ("sequencer", "mode", "policy", "method"):
            out.append(f"{_value(v)} {words}")
        elif isinstance(v, bool):
            out.append(words if v else f"no {words}")
        elif key == "checkpoint" and isinstance(v, str):
            out.append(f"checkpoint {v.rsplit('/', 1)[-1]}")
        else:
            out.append(f"{words} {_value(v)}")
    return out


def variant_label(
    solver: str, params: Mapping[str, Any] | None, time_limit: float, *, show_params: bool, show_time: bool
) -> str:
    parts = (readable_params(params) if show_params else []) + ([f"{time_limit:g} s"] if show_time else [])
    return f"{solver} ({', '.join(parts)})" if parts else solver


def variant_labels(rows: Iterable[Mapping[str, Any]]) -> list[RunRecord]:
    """The rows as records with their variant ``label`` (solvers compared within one instance
    set get labels within it); ``solver`` is left as it is."""
    records = [RunRecord.of(r) for r in rows]
    variants: dict[str, set] = {}
    for r in records:
        variants.setdefault(r.solver, set()).add((json.dumps(r.params or {}, sort_keys=True), r.time_limit))
    labels: dict[tuple, str] = {}
    for base, vs in variants.items():
        multi_params = len({p for p, _ in vs}) > 1
        multi_tl = len({t for _, t in vs}) > 1
        for p, t in vs:
            labels[(base, p, t)] = variant_label(base, json.loads(p), t, show_params=multi_params, show_time=multi_tl)
        # two parameter sets that read alike must still be told apart
        seen: dict[str, list[tuple]] = {}
        for key in [(base, p, t) for p, t in vs]:
            seen.setdefault(labels[key], []).append(key)
        for lab, keys in seen.items():
            if len(keys) > 1:
                for key in keys:
                    labels[key] = f"{lab} {key[1]}"
    return [
        r.with_(label=labels[(r.solver, json.dumps(r.params or {}, sort_keys=True), r.time_limit)]) for r in records
    ]
