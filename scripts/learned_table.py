"""The learned policy next to the runner's other solvers on the paper scenarios: means over
the stored runs of ``reports/full/results.sqlite`` (10 held-out instances per set), written as
``reports/learned/comparison.md``.

    .venv/bin/python scripts/learned_table.py [--db reports/full/results.sqlite] [--out FILE]

Static (paper-static): eq. 4 objective, return (rewards − activation costs), dis cost, tasks
served, and median wall time per solve. Dynamic (paper-dynamic): episode return, dis cost,
tasks completed, and the median / p95 allocation-round latency.
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import statistics
from pathlib import Path

from mrta_opt.io import write_atomic


def label(solver: str, params: str) -> str:
    p = json.loads(params or "{}")
    return solver if not p else f"{solver} {json.dumps(p, separators=(',', ':'))}"


def static_rows(con: sqlite3.Connection) -> list[tuple]:
    out: dict[str, list] = {}
    q = (
        "SELECT solver, params, time_limit, objective, reward, activation_cost, distance_cost, routes, runtime "
        "FROM runs WHERE instance_set = 'paper-static' AND kind = 'static' AND status = 'ok'"
    )
    for solver, params, tl, obj, rew, act, dist, routes, rt in con.execute(q):
        served = sum(len(v) for v in json.loads(routes or "{}").values())
        out.setdefault(f"{label(solver, params)} ({tl:g} s)", []).append((obj, rew - act, dist, served, rt))
    rows = []
    for name, xs in out.items():
        col = list(zip(*xs))
        rows.append(
            (
                name,
                len(xs),
                statistics.fmean(col[0]),
                statistics.pstdev(col[0]),
                statistics.fmean(col[1]),
                statistics.fmean(col[2]),
                statistics.fmean(col[3]),
                statistics.median(col[4]),
            )
        )
    return sorted(rows, key=lambda r: -r[2])


def dynamic_rows(con: sqlite3.Connection) -> list[tuple]:
    out: dict[str, list] = {}
    q = "SELECT solver, params, metrics FROM runs WHERE instance_set = 'paper-dynamic' AND kind = 'dynamic' AND status = 'ok'"
    for solver, params, metrics in con.execute(q):
        m = json.loads(metrics)
        out.setdefault(label(solver, params), []).append(
            (
                m["return"],
                m["reward"] - m["activation_cost"],
                m["distance_cost"],
                m["tasks_completed"],
                m["robots_deployed"],
                m["latency_s"]["p50"],
                m["latency_s"]["p95"],
            )
        )
    rows = []
    for name, xs in out.items():
        col = list(zip(*xs))
        rows.append(
            (
                name,
                len(xs),
                statistics.fmean(col[0]),
                statistics.pstdev(col[0]),
                statistics.fmean(col[1]),
                statistics.fmean(col[2]),
                statistics.fmean(col[3]),
                statistics.fmean(col[4]),
                statistics.median(col[5]),
                statistics.median(col[6]),
            )
        )
    return sorted(rows, key=lambda r: -r[2])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", default="reports/full/results.sqlite")
    ap.add_argument("--out", default="reports/learned/comparison.md")
    args = ap.parse_args(argv)
    con = sqlite3.connect(f"file:{args.db}?mode=ro", uri=True)
    lines = [
        "# The learned policy next to the runner's solvers (paper scenarios)",
        "",
        f"From `{args.db}` by `scripts/learned_table.py`; means over the stored runs (one per "
        "instance: seeds 0–9 of each family). Static objective = eq. 4 (rewards − activation − "
        "distance), return = rewards − activation costs, all recomputed by the evaluator.",
        "",
        "## paper-static (n = 40 tasks, m = 8 robots, K = 3; all robots at t = 0)",
        "",
        "| solver (time limit) | runs | objective | ± std | return | dis cost | tasks served / 40 | median s per solve |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in static_rows(con):
        lines.append(
            f"| {r[0]} | {r[1]} | {r[2]:.1f} | {r[3]:.1f} | {r[4]:.1f} | {r[5]:.1f} | {r[6]:.1f} | {r[7]:.3g} |"
        )
    lines += [
        "",
        "## paper-dynamic (n = 50 tasks, 15 robots arriving over time, at most 6 active)",
        "",
        "| policy | episodes | return (eq. 4) | ± std | rewards − activation | dis cost | tasks done / 50 | robots | round p50 ms | round p95 ms |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in dynamic_rows(con):
        lines.append(
            f"| {r[0]} | {r[1]} | {r[2]:.1f} | {r[3]:.1f} | {r[4]:.1f} | {r[5]:.1f} | {r[6]:.1f} | {r[7]:.1f} "
            f"| {1e3 * r[8]:.3g} | {1e3 * r[9]:.3g} |"
        )
    write_atomic(Path(args.out), "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
