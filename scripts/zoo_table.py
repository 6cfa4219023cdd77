"""Issue table for the solver zoo: objective and gap to the best known per instance, solver and
time limit (median over seeds), from a results store filled by scripts/full_comparison.sh.

CVRPLIB instances report the distance gap to the published optimum (their forced-service rewards
would dilute an objective gap); the other instances the objective gap to the best value any run
or best_known.json reached (DESIGN.md: gap = (reference − value) / |reference|).

    python scripts/zoo_table.py reports/full/results.sqlite > reports/solver-zoo/table.md
"""

from __future__ import annotations

import statistics
import sys
from collections import defaultdict

from mrta_opt.bench.gaps import published_distances
from mrta_opt.bench.store import Store

SOLVERS = ("pyvrp", "ortools", "ga", "pso", "greedy", "cbba", "auction")
LIMITS = (1.0, 5.0, 30.0)


def main(db: str) -> None:
    store = Store(db, readonly=True)
    published = published_distances(store)
    runs = [r for r in store.runs("static") if r["status"] == "ok" and r["feasible"]]
    best: dict[str, float] = defaultdict(lambda: float("-inf"))
    for r in runs:
        best[r["instance_sha256"]] = max(best[r["instance_sha256"]], r["objective"])
    for sha, (dist, reward) in published.items():
        best[sha] = max(best[sha], reward - dist)
    cells: dict[tuple, list[dict]] = defaultdict(list)
    names = {}
    for r in runs:
        if r["instance_set"] in ("mid", "cvrplib") and r["time_limit"] in LIMITS and r["solver"] in SOLVERS:
            cells[(r["instance_sha256"], r["solver"], r["time_limit"])].append(r)
            names[r["instance_sha256"]] = (r["instance_set"], r["n"], r["m"], r["instance_name"])
    print("| instance | n | m | reference | " + " | ".join(f"{s} {int(t)} s" for s in SOLVERS for t in LIMITS) + " |")
    print("|---|---|---|---|" + "---|" * (len(SOLVERS) * len(LIMITS)))
    summary: dict[tuple, list[float]] = defaultdict(list)
    for sha, (_, n, m, name) in sorted(names.items(), key=lambda kv: (kv[1][0] != "mid", kv[1][1], kv[1][3])):
        row = []
        for s in SOLVERS:
            for t in LIMITS:
                rs = cells.get((sha, s, t), [])
                if not rs:
                    row.append("–")
                    continue
                if sha in published:
                    dist, reward = published[sha]
                    full = [r for r in rs if abs(r["reward"] - reward) < 1e-6 * reward]
                    if len(full) < len(rs):
                        row.append(f"{len(rs) - len(full)} partial")
                        continue
                    d = statistics.median(r["distance_cost"] for r in full)
                    g = (d - dist) / dist
                    row.append(f"{d:.0f} ({100 * g:.2f} %)")
                else:
                    v = statistics.median(r["objective"] for r in rs)
                    g = (best[sha] - v) / abs(best[sha])
                    row.append(f"{v:.1f} ({100 * g:.2f} %)")
                summary[(s, t, sha in published)].append(g)
        ref = f"published distance {published[sha][0]:.0f}" if sha in published else f"best known {best[sha]:.1f}"
        print(f"| {name} | {n} | {m} | {ref} | " + " | ".join(row) + " |")
    print()
    print("Median gap over instances (mid: objective gap; CVRPLIB: distance gap):")
    print()
    print(
        "| solver | "
        + " | ".join(f"mid {int(t)} s" for t in LIMITS)
        + " | "
        + " | ".join(f"CVRPLIB {int(t)} s" for t in LIMITS)
        + " |"
    )
    print("|---|" + "---|" * (2 * len(LIMITS)))
    for s in SOLVERS:
        vals = [summary.get((s, t, cv)) for cv in (False, True) for t in LIMITS]
        print(f"| {s} | " + " | ".join(f"{100 * statistics.median(v):.2f} %" if v else "–" for v in vals) + " |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "reports/full/results.sqlite")
