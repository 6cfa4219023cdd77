"""Column-generation root bounds and branch-and-price proofs (issue 12), written to
``reports/bnp/table.md``.

* **root**: :func:`mrta_opt.solvers.colgen.cg.colgen_bound` on ``instances/paper-static``
  and ``instances/mid`` (``--root-limit`` s each; a stopped run gives its Lagrangian bound),
  against the best known objective: the best feasible stored run in
  ``reports/full/results.sqlite`` (and ``best_known.json`` where the set has one).
* **bnp**: the ``bnp`` solver (``--limit`` s each) on ``instances/paper-static`` and the
  CVRPLIB instances with n <= 50: proved or not, objective, bound, gap, wall time, nodes.

Every result is appended to ``reports/bnp/raw.jsonl`` as it finishes (keyed by part,
instance and limit), so a rerun resumes and ``--table-only`` just rewrites the table.

    nohup .venv/bin/python scripts/bnp_table.py --part all > /tmp/bnp_table.log 2>&1 &
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sqlite3
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "reports" / "bnp"
STORE = ROOT / "reports" / "full" / "results.sqlite"
ROOT_SETS = ("paper-static", "mid")
CVRP_MAX_N = 50


def instance_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("*.json") if p.name not in ("manifest.json", "best_known.json"))


def best_known(set_name: str, name: str) -> tuple[float | None, str]:
    """Best feasible objective stored for the instance, or its best_known.json entry if higher."""
    best, src = None, "none"
    if STORE.is_file():
        con = sqlite3.connect(f"file:{STORE}?mode=ro", uri=True)
        row = con.execute(
            "SELECT MAX(objective) FROM runs WHERE kind = 'static' AND status = 'ok' AND feasible = 1 "
            "AND instance_name = ?",
            (name,),
        ).fetchone()
        con.close()
        if row and row[0] is not None:
            best, src = float(row[0]), "results.sqlite"
    bk = ROOT / "instances" / set_name / "best_known.json"
    if bk.is_file():
        entry = json.loads(bk.read_text()).get(name)
        if isinstance(entry, dict) and (best is None or entry["objective"] > best):
            best, src = float(entry["objective"]), "best_known.json"
    return best, src


def done(raw: Path) -> dict[tuple, dict]:
    out = {}
    if raw.is_file():
        for line in raw.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                out[(r["part"], r["instance"], r["limit"])] = r
    return out


def conditions() -> dict:
    return {
        "cores": os.cpu_count(),
        "load_1min": round(os.getloadavg()[0], 2),
        "python": platform.python_version(),
        "when": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


def run_root(files: list[Path], limit: float, raw: Path, cache: dict) -> None:
    from mrta_opt.instance import Instance
    from mrta_opt.solvers.colgen.cg import colgen_bound

    for f in files:
        key = ("root", f.stem, limit)
        if key in cache:
            continue
        inst = Instance.load(f)
        b = colgen_bound(inst, time_limit=limit)
        best, src = best_known(f.parent.name, inst.name)
        row = {
            "part": "root",
            "instance": f.stem,
            "set": f.parent.name,
            "limit": limit,
            "n": inst.n,
            "m": inst.m,
            "bound": b.value,
            "converged": b.converged,
            "seconds": b.seconds,
            "rounds": b.rounds,
            "exact_rounds": b.exact_rounds,
            "columns": b.columns,
            "best_known": best,
            "best_source": src,
            "conditions": conditions(),
        }
        print(json.dumps(row), file=sys.stderr, flush=True)
        with raw.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        cache[key] = row


def run_bnp(files: list[Path], limit: float, raw: Path, cache: dict) -> None:
    from mrta_opt.instance import Instance
    from mrta_opt.solvers.run import solve

    for f in files:
        key = ("bnp", f.stem, limit)
        if key in cache:
            continue
        inst = Instance.load(f)
        t0 = time.perf_counter()
        sol, res = solve("bnp", inst, time_limit=limit, seed=0)
        wall = time.perf_counter() - t0
        best, src = best_known(f.parent.name, inst.name)
        info = {k: res.info.get(k) for k in ("status", "nodes", "open_nodes", "columns", "root_bound", "root_seconds")}
        row = {
            "part": "bnp",
            "instance": f.stem,
            "set": f.parent.name,
            "limit": limit,
            "n": inst.n,
            "m": inst.m,
            "optimal": bool(sol.optimal),
            "objective": sol.objective,
            "bound": res.bound,
            "wall": wall,
            "best_known": best,
            "best_source": src,
            **info,
            "conditions": conditions(),
        }
        print(json.dumps(row), file=sys.stderr, flush=True)
        with raw.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        cache[key] = row


def _pct(x: float | None) -> str:
    if x is None:
        return "–"
    return f"{100 * x:.2f} %" if x == 0 or abs(x) >= 1e-4 else f"{100 * x:.1e} %"


def _num(x: float | None, digits: int = 4) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def _gap(bound: float, value: float | None) -> float | None:
    if value is None:
        return None
    diff = bound - value
    return 0.0 if abs(diff) <= 1e-9 * max(1.0, abs(value)) else diff / max(abs(value), 1e-9)


def table(cache: dict, root_limit: float, limit: float) -> str:
    lines = [
        "# Column generation and branch-and-price (issue 12)",
        "",
        "Made by `scripts/bnp_table.py` (raw rows: `raw.jsonl`). Measured on a 2-core machine shared "
        "with other jobs (load average at each row's end in `raw.jsonl`; typically 3–7), so wall times are "
        "upper estimates of what an idle machine gives.",
        "",
    ]
    roots = sorted(
        (r for (part, _, lim), r in cache.items() if part == "root" and lim == root_limit),
        key=lambda r: (r["set"] != "paper-static", r["set"], r["n"], r["instance"]),
    )
    if roots:
        lines += [
            f"## Root bound (column generation over ng-routes, ng = 8; limit {root_limit:g} s)",
            "",
            "Gap = (bound − best) / best. *stored*: the best feasible run in `reports/full/results.sqlite` "
            "(the issue's best known); *with bnp*: the better of that and the plan of `bnp` below. Stopped "
            "at the limit, the bound is the best Lagrangian bound of an exact pricing round, or the trivial "
            "bound (all rewards) when none finished.",
            "",
            "| set | instance | n | m | bound | converged | best stored | gap | best with bnp | gap | "
            "root time (s) | exact rounds |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        found = {}  # best bnp plan (any limit): feasible, so a best known value too
        for (part, _, _lim), r in cache.items():
            if part == "bnp":
                found[r["instance"]] = max(r["objective"], found.get(r["instance"], -np.inf))
        per_set: dict[str, list] = {}
        for r in roots:
            stored = r["best_known"]
            best = (
                max(x for x in (stored, found.get(r["instance"])) if x is not None)
                if stored is not None or r["instance"] in found
                else None
            )
            g0, g = _gap(r["bound"], stored), _gap(r["bound"], best)
            per_set.setdefault(r["set"], []).append((g0, g, r["seconds"], r["converged"]))
            state = "yes" if r["converged"] else "no (Lagrangian)" if r["exact_rounds"] else "no (trivial)"
            lines.append(
                f"| {r['set']} | {r['instance']} | {r['n']} | {r['m']} | {r['bound']:.4f} | {state} | "
                f"{_num(stored)} | {_pct(g0)} | {_num(best)} | {_pct(g)} | {r['seconds']:.1f} | "
                f"{r['exact_rounds']} |"
            )
        lines += [
            "",
            "| set | instances | converged | median gap (stored) | max | median gap (with bnp) | max | "
            "median root time (s) | max (s) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for s, rows in per_set.items():
            g0 = [x[0] for x in rows if x[0] is not None]
            g1 = [x[1] for x in rows if x[1] is not None]
            secs = [x[2] for x in rows]
            med = lambda v: _pct(float(np.median(v)) if v else None)  # noqa: E731
            lines.append(
                f"| {s} | {len(rows)} | {sum(x[3] for x in rows)} | {med(g0)} | "
                f"{_pct(max(g0) if g0 else None)} | {med(g1)} | {_pct(max(g1) if g1 else None)} | "
                f"{np.median(secs):.1f} | {max(secs):.1f} |"
            )
        lines.append("")
    bnps = [r for (part, _, lim), r in sorted(cache.items()) if part == "bnp" and lim == limit]
    if bnps:
        lines += [
            f"## Branch-and-price `bnp` (limit {limit:g} s, seed 0, warm start greedy + pyvrp)",
            "",
            "Gap = (bound − objective) / objective. On CVRPLIB the objective is n·R − distance (forced "
            "service through large rewards), so bound − objective is the distance still unproven, in "
            "distance units (the published optima are a few hundred).",
            "",
            "| set | instance | n | m | proved | objective | best known | bound | gap | wall (s) | nodes | "
            "root bound | root (s) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        per_set = {}
        for r in sorted(bnps, key=lambda r: (r["set"], r["n"], r["instance"])):
            g = _gap(r["bound"], r["objective"])
            per_set.setdefault(r["set"], []).append(r)
            lines.append(
                f"| {r['set']} | {r['instance']} | {r['n']} | {r['m']} | {'yes' if r['optimal'] else 'no'} | "
                f"{r['objective']:.4f} | {_num(r['best_known'])} | "
                f"{r['bound']:.4f} | {_pct(g)} | {r['wall']:.1f} | {r['nodes']} | "
                f"{_num(r['root_bound'])} | {_num(r['root_seconds'], 1)} |"
            )
        lines += [
            "",
            "| set | instances | proved | median wall of the proved (s) | median wall, all (s) | median gap left |",
            "|---|---|---|---|---|---|",
        ]
        for s, rows in per_set.items():
            ok = [r["wall"] for r in rows if r["optimal"]]
            gaps = [_gap(r["bound"], r["objective"]) for r in rows]
            lines.append(
                f"| {s} | {len(rows)} | {len(ok)} | {np.median(ok):.1f} | " if ok else f"| {s} | {len(rows)} | 0 | – | "
            )
            lines[-1] += f"{np.median([r['wall'] for r in rows]):.1f} | {_pct(float(np.median(gaps)))} |"
        lines.append("")
    longer = sorted(
        (r for (part, _, lim), r in cache.items() if part == "bnp" and lim > limit),
        key=lambda r: (r["limit"], r["set"], r["n"], r["instance"]),
    )
    if longer:
        lines += [
            "## Longer limits for the instances left open",
            "",
            "| limit (s) | instance | proved | objective | bound | gap | wall (s) | nodes |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in longer:
            lines.append(
                f"| {r['limit']:g} | {r['instance']} | {'yes' if r['optimal'] else 'no'} | "
                f"{r['objective']:.4f} | {r['bound']:.4f} | {_pct(_gap(r['bound'], r['objective']))} | "
                f"{r['wall']:.1f} | {r['nodes']} |"
            )
        lines.append("")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", choices=("root", "bnp", "all"), default="all")
    ap.add_argument("--root-limit", type=float, default=300.0)
    ap.add_argument("--limit", type=float, default=150.0)
    ap.add_argument("--only", default=None, help="comma-separated instance names (default: all)")
    ap.add_argument("--table-only", action="store_true")
    args = ap.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    raw = OUT / "raw.jsonl"
    cache = done(raw)
    only = set(args.only.split(",")) if args.only else None
    pick = lambda fs: [f for f in fs if only is None or f.stem in only]  # noqa: E731
    if not args.table_only:
        if args.part in ("root", "all"):
            run_root(
                pick([f for s in ROOT_SETS for f in instance_files(ROOT / "instances" / s)]),
                args.root_limit,
                raw,
                cache,
            )
        if args.part in ("bnp", "all"):
            from mrta_opt.instance import Instance

            cvrp = [f for f in instance_files(ROOT / "instances" / "cvrplib") if Instance.load(f).n <= CVRP_MAX_N]
            cvrp.sort(key=lambda f: Instance.load(f).n)
            run_bnp(pick(instance_files(ROOT / "instances" / "paper-static") + cvrp), args.limit, raw, cache)
    from mrta_opt.io import write_atomic

    write_atomic(OUT / "table.md", table(cache, args.root_limit, args.limit) + "\n")
    print(f"wrote {OUT / 'table.md'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
