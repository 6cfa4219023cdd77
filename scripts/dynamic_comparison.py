"""Dynamic comparison: rolling re-solve vs online auction on the paper-dynamic set (Env B).

For every instance of ``--instances`` (default ``instances/paper-dynamic``, seeds 0–9) and
every policy, one episode with the instance's seed; then the static upper bound of each
instance (arrival times ignored, :mod:`mrta_opt.dynamic.bound`), and a summary: return,
robots deployed, tasks completed, decision latency p50/p95 (pooled over all rounds of the
policy's episodes) and gap to the bound. Episodes are appended to ``<out>.episodes.jsonl``
as they finish, so a rerun resumes; ``--rebound`` recomputes only the bounds.

    .venv/bin/python scripts/dynamic_comparison.py --time-limit 1 > /tmp/dyn.log 2>&1 &

Runs one episode at a time: the rolling policies' latency is their solver's wall time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from mrta_opt.dynamic.bound import upper_bound
from mrta_opt.dynamic.registry import make_policy
from mrta_opt.dynamic.simulator import simulate
from mrta_opt.instance import Instance
from mrta_opt.io import dumps, write_atomic

ROOT = Path(__file__).resolve().parents[1]
POLICIES = "rolling:ortools,rolling:pyvrp,rolling:ga,rolling:auction,auction"


def load_instances(folder: Path, limit: int) -> list[Instance]:
    files = sorted(p for p in folder.glob("*.json") if p.name != "manifest.json")
    if not files:
        sys.exit(
            f"no instances in {folder} (make them with: mrta generate --family paper-dynamic "
            f"--n 50 --m 15 --seeds 0-9 --out {folder})"
        )
    return [Instance.load(p) for p in files[:limit]]


def episode_seed(inst: Instance) -> int:
    tail = inst.name.rsplit("-s", 1)[-1]
    return int(tail) if tail.isdigit() else 0


def run_episodes(instances, policies, time_limit, path: Path) -> list[dict]:
    done = {}
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                done[(r["instance"], r["policy"], r["time_limit"])] = r
    rows = list(done.values())
    with path.open("a") as fh:
        for inst in instances:
            for spec in policies:
                if (inst.name, spec, time_limit) in done:
                    continue
                t0 = time.perf_counter()
                rec = simulate(
                    inst, make_policy(spec, time_limit=time_limit), seed=episode_seed(inst), policy_name=spec
                )
                row = {k: v for k, v in rec.to_dict(events=False).items()}
                row.update(time_limit=time_limit, wall_s=time.perf_counter() - t0)
                rows.append(row)
                fh.write(json.dumps(row) + "\n")
                fh.flush()
                print(
                    f"{inst.name} {spec}: return {rec.return_:.2f}, tasks {rec.tasks_completed}/"
                    f"{rec.tasks_total}, robots {rec.robots_deployed}, rounds {rec.rounds}, "
                    f"wall {row['wall_s']:.1f}s",
                    file=sys.stderr,
                    flush=True,
                )
    return rows


def bounds(instances, path: Path, rebound: bool, exact: tuple[str, ...], time_limit: float) -> dict:
    cache = {} if rebound or not path.exists() else json.loads(path.read_text())
    for inst in instances:
        if inst.name not in cache:
            b = upper_bound(inst, exact=exact, time_limit=time_limit)
            cache[inst.name] = {"value": b.value, "kind": b.kind, "source": b.source}
            print(f"{inst.name}: bound {b.value:.2f} ({b.kind}, {b.source})", file=sys.stderr, flush=True)
    write_atomic(path, dumps(cache))
    return cache


def static_reference(instances, path: Path, solvers: tuple[str, ...], time_limit: float) -> dict:
    """Best static plan found for the relaxation (arrival times ignored): a value, not a bound."""
    from mrta_opt.dynamic.bound import static_relaxation
    from mrta_opt.solvers.run import solve

    cache = json.loads(path.read_text()) if path.exists() else {}
    for inst in instances:
        for name in solvers:
            key = f"{inst.name}|{name}|{time_limit}"
            if key not in cache:
                sol, _ = solve(name, static_relaxation(inst), time_limit=time_limit, seed=0)
                cache[key] = sol.objective if sol.feasible else None
                print(f"{inst.name}: static {name} {cache[key]}", file=sys.stderr, flush=True)
    write_atomic(path, dumps(cache))
    best = {}
    for key, v in cache.items():
        name, solver, tl = key.split("|")
        if v is not None and solver in solvers and float(tl) == time_limit:
            best[name] = max(best.get(name, float("-inf")), v)
    return best


def summarise(rows, bnds, policies, ref=None) -> tuple[list[dict], str]:
    out = []
    kinds = sorted({b["kind"] for b in bnds.values()})
    ref = ref or {}
    lines = [
        "| policy | return | robots deployed | tasks completed | rounds | latency p50 (ms) | "
        "latency p95 (ms) | gap to bound | gap to best static plan |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for spec in policies:
        rs = [r for r in rows if r["policy"] == spec and r["instance"] in bnds]
        if not rs:
            continue
        ret = np.array([r["return"] for r in rs])
        gaps = np.array([(bnds[r["instance"]]["value"] - r["return"]) / abs(bnds[r["instance"]]["value"]) for r in rs])
        lat = np.concatenate([r["round_latencies_s"] for r in rs]) if rs else np.zeros(0)
        s = {
            "policy": spec,
            "episodes": len(rs),
            "return_mean": float(ret.mean()),
            "return_std": float(ret.std()),
            "robots_deployed_mean": float(np.mean([r["robots_deployed"] for r in rs])),
            "tasks_completed_mean": float(np.mean([r["tasks_completed"] for r in rs])),
            "rounds_mean": float(np.mean([r["rounds"] for r in rs])),
            "latency_p50_ms": float(1e3 * np.percentile(lat, 50)),
            "latency_p95_ms": float(1e3 * np.percentile(lat, 95)),
            "gap_mean": float(gaps.mean()),
            "gap_std": float(gaps.std()),
        }
        rg = np.array(
            [(ref[r["instance"]] - r["return"]) / abs(ref[r["instance"]]) for r in rs if r["instance"] in ref]
        )
        s["static_gap_mean"] = float(rg.mean()) if len(rg) else None
        s["static_gap_std"] = float(rg.std()) if len(rg) else None
        out.append(s)
        lines.append(
            f"| {spec} | {s['return_mean']:.1f} ± {s['return_std']:.1f} | {s['robots_deployed_mean']:.1f} | "
            f"{s['tasks_completed_mean']:.1f} / {rs[0]['tasks_total']} | {s['rounds_mean']:.1f} | "
            f"{s['latency_p50_ms']:.1f} | {s['latency_p95_ms']:.1f} | "
            f"{100 * s['gap_mean']:.1f}% ± {100 * s['gap_std']:.1f} | "
            + (
                "n/a |"
                if s["static_gap_mean"] is None
                else f"{100 * s['static_gap_mean']:.1f}% ± {100 * s['static_gap_std']:.1f} |"
            )
        )
    b = np.array([v["value"] for v in bnds.values()])
    lines.append("")
    lines.append(
        f"{len(bnds)} instances; upper bound kinds: {', '.join(kinds)}; mean bound {b.mean():.1f}. "
        f"Mean ± std over instances (one episode each, seed = instance seed)."
    )
    if ref:
        r = np.array(list(ref.values()))
        lines.append(f"Best static plan found (arrival times ignored; a value, not a bound): mean {r.mean():.1f}.")
    return out, "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", type=Path, default=ROOT / "instances" / "paper-dynamic")
    ap.add_argument("--limit", type=int, default=10, help="first N instances (default 10)")
    ap.add_argument("--policies", default=POLICIES)
    ap.add_argument("--time-limit", type=float, default=1.0, help="seconds per round (default 1)")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "dynamic_comparison")
    ap.add_argument("--rebound", action="store_true", help="recompute the upper bounds")
    ap.add_argument("--exact", default="", help="exact solvers to try for the bound (e.g. cpsat)")
    ap.add_argument("--bound-time-limit", type=float, default=60.0)
    ap.add_argument(
        "--static-ref",
        default="pyvrp,ortools",
        help="solvers whose best static plan (arrival times ignored) is a reference value",
    )
    ap.add_argument("--static-time-limit", type=float, default=10.0)
    a = ap.parse_args(argv)
    policies = [p for p in a.policies.split(",") if p]
    instances = load_instances(a.instances, a.limit)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    rows = run_episodes(instances, policies, a.time_limit, a.out.with_suffix(".episodes.jsonl"))
    bnds = bounds(
        instances,
        a.out.with_suffix(".bounds.json"),
        a.rebound,
        tuple(x for x in a.exact.split(",") if x),
        a.bound_time_limit,
    )
    rows = [r for r in rows if r["time_limit"] == a.time_limit]
    ref = static_reference(
        instances,
        a.out.with_suffix(".static.json"),
        tuple(x for x in a.static_ref.split(",") if x),
        a.static_time_limit,
    )
    summary, table = summarise(rows, bnds, policies, ref)
    write_atomic(
        a.out.with_suffix(".json"),
        dumps({"time_limit": a.time_limit, "summary": summary, "bounds": bnds, "static_reference": ref}),
    )
    write_atomic(a.out.with_suffix(".md"), table)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
