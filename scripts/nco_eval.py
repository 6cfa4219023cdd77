"""Held-out evaluation of the ``nco`` checkpoint: gap to the best known, generalisation,
CVRPLIB distance gap, paper-dynamic episodes, latency. Writes ``reports/learned/nco/eval.md``
and ``eval.json``.

    .venv/bin/python scripts/nco_eval.py [--checkpoint learned/checkpoints/nco.pt] [--quick]

Best known = the best feasible objective any solver reached in ``reports/full/results.sqlite``
(committed sets), else ``pyvrp`` at 10 s computed here (generated generalisation sets,
limited-robots). Latency is
the wall time of one solve on one thread, as measured in this loop (see the closing note for the
machine's load); benchmarks/bench_nco.py measures it with pytest-benchmark.
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import statistics
import time
from pathlib import Path

import numpy as np

from mrta_opt.evaluator import evaluate_indices
from mrta_opt.generate import generate
from mrta_opt.instance import Instance
from mrta_opt.io import write_json, write_atomic
from mrta_opt.solvers.run import solve

ROOT = Path(__file__).resolve().parent.parent
STORE = ROOT / "reports" / "full" / "results.sqlite"
MODES = {
    "greedy": ("nco", {}),
    "x8": ("nco", {"augment": 8}),
    "x8+starts8": ("nco", {"augment": 8, "starts": 8}),
    "ls": ("nco+ls", {}),
}
#: equal wall time: PyVRP at a short limit beside ``nco+ls`` at the same limit (its greedy rollout,
#: then the local search for the rest; with ×8 and more rollouts the decoder's half of a 0.1 s
#: limit cut the rollouts unfinished: 25-34 % gaps in a trial run)
LIMITS = (0.02, 0.05, 0.1)
TIMED = {**{f"pyvrp@{t}": ("pyvrp", {}, t) for t in LIMITS}, **{f"nco+ls@{t}": ("nco+ls", {}, t) for t in LIMITS}}


def best_known(names: list[str]) -> dict[str, float]:
    con = sqlite3.connect(f"file:{STORE}?mode=ro&immutable=1", uri=True)
    out = {}
    for name in names:
        row = con.execute(
            "SELECT MAX(objective) FROM runs WHERE instance_name = ? AND status = 'ok' "
            "AND feasible = 1 AND kind = 'static'",
            (name,),
        ).fetchone()
        if row and row[0] is not None:
            out[name] = float(row[0])
    return out


def committed(set_name: str) -> list[Instance]:
    return [
        Instance.load(p)
        for p in sorted((ROOT / "instances" / set_name).glob("*.json"))
        if p.name not in ("manifest.json", "best_known.json")
    ]


def generated() -> dict[str, list[Instance]]:
    return {
        "gen-uniform-n100": [generate("uniform", n=100, m=20, seed=s) for s in range(10, 15)],
        "gen-clustered-n100": [generate("clustered", n=100, m=20, seed=s) for s in range(10, 13)],
        "gen-tight-n50": [generate("uniform", n=50, m=10, seed=s, supply=0.35) for s in range(10, 15)],
    }


def run_static(sets: dict[str, list[Instance]], ck: str, reference: dict[str, float]) -> dict:
    rows = {}
    for set_name, insts in sets.items():
        for inst in insts:
            row = {"set": set_name, "n": inst.n, "m": inst.m, "best_known": reference.get(inst.name)}
            for mode, (solver, params) in MODES.items():
                t = time.perf_counter()
                sol, _ = solve(solver, inst, time_limit=10.0, seed=0, params={**params, "checkpoint": ck})
                row[mode] = sol.objective
                row[f"{mode}_s"] = time.perf_counter() - t
                if mode == "greedy":
                    ev = evaluate_indices(
                        inst, [[inst.task_index(t) for t in sol.routes.get(r, [])] for r in inst.robot_ids]
                    )
                    row["distance"] = ev.distance
                    row["served"] = ev.tasks_served
            for mode, (solver, params, limit) in TIMED.items():
                extra = {"checkpoint": ck} if solver.startswith("nco") else {}
                t = time.perf_counter()
                sol, _ = solve(solver, inst, time_limit=limit, seed=0, params={**params, **extra})
                row[mode], row[f"{mode}_s"] = sol.objective, time.perf_counter() - t
            t = time.perf_counter()
            g, _ = solve("greedy", inst, time_limit=30.0, seed=0)
            row["greedy_solver"], row["greedy_solver_s"] = g.objective, time.perf_counter() - t
            rows[inst.name] = row
            print(
                set_name, inst.name, {k: round(v, 2) if isinstance(v, float) else v for k, v in row.items()}, flush=True
            )
    return rows


def gap(v: float, ref: float | None) -> float | None:
    return None if ref is None or ref == 0 else 100.0 * (ref - v) / abs(ref)


def run_dynamic(ck: str, seeds: int) -> dict:
    from mrta_opt.dynamic.registry import make_policy
    from mrta_opt.dynamic.simulator import simulate

    out = {}
    paths = [p for p in sorted((ROOT / "instances" / "paper-dynamic").glob("*.json")) if p.name != "manifest.json"]
    for path in paths[:seeds]:
        inst = Instance.load(path)
        rec = {}
        for name, params in (("nco", {"checkpoint": ck}), ("rolling:greedy", None)):
            pol = make_policy(name, time_limit=1.0, params=params)
            r = simulate(inst, pol, seed=0, policy_name=name)
            rec[name] = {
                "return": r.return_,
                "latency_median_s": statistics.median(r.latencies) if r.latencies else None,
                "latency_max_s": max(r.latencies) if r.latencies else None,
                "rounds": r.rounds,
            }
        out[inst.name] = rec
        print(inst.name, rec, flush=True)
    return out


def summarise(rows: dict, dyn: dict, cvrp: dict) -> str:
    lines = [
        "# nco: held-out evaluation",
        "",
        "Gap = (best known − objective) / |best known| in %, medians (and max) over the set's instances; "
        "negative = better than the best known. Latency: median wall time of one solve (one thread).",
        "",
        "| set | instances | nco greedy gap | ×8 gap | ×8 + 8 starts gap | `nco+ls` gap | `greedy` solver gap | nco greedy ms | ×8 ms | ×8+starts ms | `nco+ls` ms | `greedy` ms |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    sets: dict[str, list] = {}
    for r in rows.values():
        sets.setdefault(r["set"], []).append(r)
    for s, rs in sets.items():

        def med(key, rs=rs):
            g = [gap(r[key], r["best_known"]) for r in rs if r["best_known"] is not None]
            return f"{statistics.median(g):.2f} ({max(g):.2f})" if g else "–"

        def ms(key, rs=rs):
            return f"{1e3 * statistics.median(r[key] for r in rs):.1f}"

        lines.append(
            f"| {s} | {len(rs)} | {med('greedy')} | {med('x8')} | {med('x8+starts8')} | {med('ls')} | "
            f"{med('greedy_solver')} | {ms('greedy_s')} | {ms('x8_s')} | {ms('x8+starts8_s')} | {ms('ls_s')} | "
            f"{ms('greedy_solver_s')} |"
        )
    lines += [
        "",
        "## Equal wall time: `nco+ls` against PyVRP at the same limit",
        "",
        "Median gap (max) and median wall time of one solve, per limit.",
        "",
        "| set | " + " | ".join(f"PyVRP {t} s | `nco+ls` {t} s" for t in LIMITS) + " |",
        "|---|" + "---|---|" * len(LIMITS),
    ]
    for s, rs in sets.items():

        def cell(key, rs=rs):
            g = [gap(r[key], r["best_known"]) for r in rs if r["best_known"] is not None and key in r]
            t = [r[f"{key}_s"] for r in rs if f"{key}_s" in r]
            return f"{statistics.median(g):.2f} ({max(g):.2f}), {1e3 * statistics.median(t):.0f} ms" if g else "–"

        lines.append(f"| {s} | " + " | ".join(f"{cell(f'pyvrp@{t}')} | {cell(f'nco+ls@{t}')}" for t in LIMITS) + " |")
    if cvrp:
        lines += [
            "",
            "## CVRPLIB: distance gap to the published optimum",
            "",
            "| instance | served (greedy) | nco greedy | ×8 | ×8+starts | nco+ls |",
            "|---|---|---|---|---|---|",
        ]
        for name, c in cvrp.items():
            lines.append(
                f"| {name} | {c['served']} | "
                + " | ".join(f"{c[m]:.2f} %" if c[m] is not None else "not all served" for m in MODES)
                + " |"
            )
    if dyn:
        ret = {p: [d[p]["return"] for d in dyn.values()] for p in ("nco", "rolling:greedy")}
        lat = [d["nco"]["latency_median_s"] for d in dyn.values() if d["nco"]["latency_median_s"] is not None]
        lines += [
            "",
            f"## paper-dynamic ({len(dyn)} episodes, seed 0)",
            "",
            "| policy | mean return | std | median decision latency per round (ms) |",
            "|---|---|---|---|",
            f"| nco | {np.mean(ret['nco']):.1f} | {np.std(ret['nco']):.1f} | {1e3 * statistics.median(lat):.1f} |"
            if lat
            else "| nco | – | – | – |",
            f"| rolling:greedy | {np.mean(ret['rolling:greedy']):.1f} | {np.std(ret['rolling:greedy']):.1f} | "
            f"{1e3 * statistics.median(d['rolling:greedy']['latency_median_s'] for d in dyn.values()):.1f} |",
        ]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--checkpoint", default=str(ROOT / "learned" / "checkpoints" / "nco.pt"))
    ap.add_argument("--out", default=str(ROOT / "reports" / "learned" / "nco"))
    ap.add_argument("--quick", action="store_true", help="paper-static and mid only, no dynamic")
    args = ap.parse_args()
    sets = {
        s: committed(s)
        for s in (
            ["paper-static", "mid"] if args.quick else ["paper-static", "mid", "small", "limited-robots", "cvrplib"]
        )
    }
    reference = best_known([i.name for insts in sets.values() for i in insts])
    if not args.quick:
        sets.update(generated())
    for insts in sets.values():  # no stored run (generated sets, sets the full comparison skips): pyvrp at 10 s
        for inst in insts:
            if inst.name not in reference:
                sol, _ = solve("pyvrp", inst, time_limit=10.0, seed=0)
                reference[inst.name] = sol.objective
    rows = run_static(sets, args.checkpoint, reference)
    cvrp = {}
    bk = json.loads((ROOT / "instances" / "cvrplib" / "best_known.json").read_text()) if "cvrplib" in sets else {}
    for inst in sets.get("cvrplib", []):
        ref = bk.get(inst.name, {}).get("distance")
        c = {"served": f"{rows[inst.name]['served']}/{inst.n}"}
        for mode, (solver, params) in MODES.items():
            sol, _ = solve(solver, inst, time_limit=10.0, seed=0, params={**params, "checkpoint": args.checkpoint})
            ev = evaluate_indices(inst, [[inst.task_index(t) for t in sol.routes.get(r, [])] for r in inst.robot_ids])
            c[mode] = 100.0 * (ev.distance - ref) / ref if ref and ev.tasks_served == inst.n else None
        cvrp[inst.name] = c
    dyn = {} if args.quick else run_dynamic(args.checkpoint, 10)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "eval.json", {"checkpoint": args.checkpoint, "static": rows, "cvrplib": cvrp, "dynamic": dyn})
    write_atomic(out / "eval.md", summarise(rows, dyn, cvrp))
    print((out / "eval.md").read_text())


if __name__ == "__main__":
    main()
