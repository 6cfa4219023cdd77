"""Latency per solver and size: wall time per solve (p50/p95/max) and time-to-target, the
time until a run's anytime trace comes within 1 % / 5 % of the instance's reference."""

from __future__ import annotations

from collections import defaultdict
from typing import Any, Mapping, Sequence

import numpy as np

from mrta_opt.bench.labels import label_of

#: Targets as relative gaps to the reference.
TARGETS = (0.01, 0.05)


def time_to_target(row: Mapping[str, Any], target: float) -> float | None:
    """Seconds until the run's plan was within ``target`` of its reference, None if never.
    A run with no trace point at the target but a final plan there counts at its runtime."""
    ref = row.get("ref_value")
    if ref is None or row["status"] != "ok" or not row["feasible"]:
        return None
    threshold = ref - target * abs(ref)
    for t, v in row.get("trace") or []:
        if v >= threshold - 1e-9 * max(1.0, abs(ref)):
            return float(t)
    if row["objective"] >= threshold - 1e-9 * max(1.0, abs(ref)):
        return float(row["runtime"])
    return None


def latency_table(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per (solver, n) over runs that finished (ok): runtime percentiles and, per target, the
    median time-to-target over the runs that reached it and the share that did."""
    groups: dict[tuple[str, int], list[Mapping[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["status"] == "ok" and r["runtime"] is not None:
            groups[(label_of(r), r["n"])].append(r)
    table = []
    for (solver, n), rs in sorted(groups.items()):
        times = np.array([r["runtime"] for r in rs], dtype=float)
        entry: dict[str, Any] = {
            "solver": solver,
            "n": n,
            "runs": len(rs),
            "p50": float(np.percentile(times, 50)),
            "p95": float(np.percentile(times, 95)),
            "max": float(times.max()),
        }
        for target in TARGETS:
            ttt = [x for x in (time_to_target(r, target) for r in rs) if x is not None]
            pct = int(round(target * 100))
            entry[f"ttt{pct}_median"] = float(np.median(ttt)) if ttt else None
            entry[f"ttt{pct}_share"] = len(ttt) / len(rs)
        table.append(entry)
    return table


def decision_points(
    rows: Sequence[Mapping[str, Any]], *, value: str = "gap", time: str = "runtime"
) -> list[dict[str, Any]]:
    """Per solver: median ``value`` (a gap) against median ``time`` (seconds to decide) over its
    runs that have both, for the quality-versus-latency figure; ``runs`` counts them."""
    groups: dict[str, list[Mapping[str, Any]]] = defaultdict(list)
    for r in rows:
        if r.get(value) is not None and r.get(time) is not None:
            groups[label_of(r)].append(r)
    return [
        {
            "solver": s,
            "median_gap": float(np.median([r[value] for r in rs])),
            "p95_gap": float(np.percentile([r[value] for r in rs], 95)),
            "median_time": float(np.median([r[time] for r in rs])),
            "runs": len(rs),
        }
        for s, rs in sorted(groups.items())
    ]


#: A solver whose median wall time is at least this share of its time limit runs until the
#: limit (an anytime solver): its decision time is better read as its time to 1 %.
ANYTIME_SHARE = 0.8


def anytime_targets(rows: Sequence[Mapping[str, Any]], target: float = 0.01) -> dict[str, tuple[float, float]]:
    """label -> (median time to within ``target`` of the reference over the runs that got
    there, share of runs that did), for the labels that use their whole time limit."""
    groups: dict[str, list[Mapping[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["status"] == "ok" and r.get("runtime") is not None:
            groups[label_of(r)].append(r)
    out = {}
    for s, rs in groups.items():
        if float(np.median([r["runtime"] for r in rs])) < ANYTIME_SHARE * float(rs[0]["time_limit"]):
            continue
        ttt = [x for x in (time_to_target(r, target) for r in rs) if x is not None]
        if ttt:
            out[s] = (float(np.median(ttt)), len(ttt) / len(rs))
    return out


def pareto_front(points: Sequence[Sequence[float]]) -> list[int]:
    """Indices of the points no other point dominates, by increasing time (the first coordinate).

    A point is ``(time, gap)`` or ``(time, gap, tail, ...)``: every coordinate is minimised, and
    a point is dominated when another is less or equal in every coordinate and less in one. With
    a tail (the p95 gap), a solver that is fast and optimal at the median but far off in one run
    in twenty no longer pushes a solver that is never off from the front. Of identical points
    only the first is kept."""
    pts = [tuple(float(v) for v in q) for q in points]

    def dominates(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
        return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))

    front = [
        i
        for i, q in enumerate(pts)
        if not any(dominates(r, q) or (r == q and j < i) for j, r in enumerate(pts) if j != i)
    ]
    return sorted(front, key=lambda i: (pts[i], i))
