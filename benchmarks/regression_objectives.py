"""Regression check for refactors: the objectives of every solver whose result does not depend
on wall time, on the committed ``tiny``, ``small`` and ``mid`` sets (plus the nint-rounded
``cvrplib`` set for the constructive heuristics), and a few dynamic episodes.

    .venv/bin/python benchmarks/regression_objectives.py -o /tmp/baseline.json
    .venv/bin/python benchmarks/regression_objectives.py -o /tmp/after.json --compare /tmp/baseline.json

"Deterministic" is the solver contract's sense (``tests/solvers/test_contract.py``): same seed,
same routes, under a budget that is not wall time (``generations``/``iterations`` for GA and
PSO, ``solution_limit`` for OR-Tools, ``max_iterations`` for PyVRP, ``deterministic_time`` for
CP-SAT), with a time limit far above what the budget needs, so it never binds. For the exact
solvers only the proven optimum is compared (several plans may reach it); for every other
solver the routes themselves must be identical. ``--compare`` exits 1 on any difference.
Every run is single-threaded in this process; on a loaded 2-core box the whole file takes
some minutes (``--sets`` and ``--only`` cut it down).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mrta_opt.errors import InputError  # noqa: E402
from mrta_opt.instance import Instance  # noqa: E402
from mrta_opt.solvers import registry  # noqa: E402
from mrta_opt.solvers.run import solve  # noqa: E402

#: A limit no budget below comes near (seconds); a run that reaches it is reported as such.
LIMIT = 300.0
#: (label, solver, params, seeds, sets). Exact solvers are marked by "exact" in the label.
RUNS: list[tuple[str, str, dict, tuple[int, ...], tuple[str, ...]]] = [
    ("greedy", "greedy", {}, (0,), ("tiny", "small", "mid", "cvrplib")),
    ("greedy-construct", "greedy", {"local_search": False}, (0,), ("tiny", "small", "mid", "cvrplib")),
    ("auction", "auction", {}, (0,), ("tiny", "small", "mid", "cvrplib")),
    ("auction+ls", "auction", {"local_search": True}, (0,), ("tiny", "small", "mid", "cvrplib")),
    ("cbba", "cbba", {}, (0,), ("tiny", "small", "mid", "cvrplib")),
    ("cbba-ring-first", "cbba", {"graph": "ring", "activation": "first"}, (0,), ("tiny", "small", "mid")),
    ("ga-60", "ga", {"generations": 60}, (0, 1), ("tiny", "small", "mid")),
    ("ga-30+ls", "ga", {"generations": 30, "local_search": True}, (0,), ("tiny", "small", "mid", "cvrplib")),
    ("pso-60", "pso", {"iterations": 60}, (0, 1), ("tiny", "small", "mid")),
    ("pso-30+ls", "pso", {"iterations": 30, "local_search": True}, (0,), ("tiny", "small", "mid")),
    ("ortools-100", "ortools", {"solution_limit": 100}, (0,), ("tiny", "small", "mid")),
    ("pyvrp-200", "pyvrp", {"max_iterations": 200}, (0, 1), ("tiny", "small", "mid")),
    ("exact:brute-force", "brute-force", {}, (0,), ("tiny",)),
    ("exact:milp", "milp", {}, (0,), ("tiny", "small")),
    ("exact:cpsat", "cpsat", {"deterministic_time": 30.0}, (0,), ("tiny",)),
    ("three-layer", "three-layer", {}, (0,), ("tiny", "small", "mid")),
    ("three-layer-insertion", "three-layer", {"sequencer": "insertion"}, (0,), ("tiny", "small", "mid", "cvrplib")),
]
#: Dynamic episodes: (label, policy spec, time limit per round, instances, changes to them).
EPISODES = [
    ("auction", "auction", 1.0, 2, {}),
    ("auction-closed", "auction", 1.0, 2, {"return_to_start": True}),
    ("auction-nint", "auction", 1.0, 2, {"distance_rounding": "nint"}),
    ("nearest", "nearest", 1.0, 2, {}),
    ("rolling:greedy", "rolling:greedy", 30.0, 2, {}),
    ("rolling:greedy-closed", "rolling:greedy", 30.0, 1, {"return_to_start": True}),
    ("rolling:greedy:2", "rolling:greedy:2", 30.0, 1, {}),
    ("rolling:auction", "rolling:auction", 30.0, 2, {}),
]


def _instances(name: str) -> list[Path]:
    """The instance files of a committed set (not its manifest.json or best_known.json)."""
    return sorted(
        p for p in (ROOT / "instances" / name).glob("*.json") if p.name not in ("manifest.json", "best_known.json")
    )


def _solver_runs(sets: set[str], only: set[str] | None, log) -> dict:
    out: dict[str, dict] = {}
    cache: dict[Path, Instance] = {}
    for label, name, params, seeds, run_sets in RUNS:
        if only and label not in only:
            continue
        try:
            solver = registry.get(name)
        except InputError as exc:
            log(f"skip {label}: {exc}")
            continue
        for set_name in run_sets:
            if set_name not in sets:
                continue
            for path in _instances(set_name):
                inst = cache.setdefault(path, Instance.load(path))
                if solver.supports(inst) is not None:
                    continue
                for seed in seeds:
                    t0 = time.perf_counter()
                    sol, res = solve(solver, inst, time_limit=LIMIT, seed=seed, params=params)
                    wall = time.perf_counter() - t0
                    key = f"{label}|{set_name}/{path.stem}|seed{seed}"
                    out[key] = {
                        "objective": sol.objective,
                        "optimal": bool(sol.optimal),
                        "feasible": bool(sol.feasible),
                        "routes": [list(map(int, r)) for r in res.routes],
                        "exact": label.startswith("exact:"),
                        "wall_s": round(wall, 3),
                        "limit_reached": wall >= 0.9 * LIMIT,
                    }
                    log(f"{key}: {sol.objective!r} ({wall:.2f} s)")
    return out


def _episodes(only: set[str] | None, log) -> dict:
    from mrta_opt.dynamic import make_policy, simulate

    out: dict[str, dict] = {}
    paths = _instances("paper-dynamic")
    for label, spec, limit, count, changes in EPISODES:
        if only and f"episode:{label}" not in only:
            continue
        for path in paths[:count]:
            inst = Instance.load(path).replace(**changes)
            rec = simulate(inst, make_policy(spec, time_limit=limit), seed=0)
            key = f"episode:{label}|paper-dynamic/{path.stem}|seed0"
            m = {
                "return": rec.return_,
                "reward": rec.reward,
                "distance": rec.distance,
                "tasks_completed": rec.tasks_completed,
                "robots_deployed": rec.robots_deployed,
                "rounds": rec.rounds,
            }
            out[key] = {"objective": rec.return_, "metrics": m, "exact": False}
            log(f"{key}: {rec.return_!r}")
    return out


def _sequencer_orders() -> dict:
    """The learned policy's classical sequencer on seeded point sets (a pure function)."""
    import numpy as np

    from learned.three_layer.sequencing import InsertionSequencer

    rng = np.random.default_rng(0)
    seq = InsertionSequencer()
    out = {}
    for case in range(40):
        p = int(rng.integers(1, 14))
        start = rng.uniform(0, 100, 2)
        pts = rng.uniform(0, 100, (p, 2))
        out[f"sequencer:insertion|case{case}"] = {"order": [int(x) for x in seq.order(start, pts)], "exact": False}
    return out


def compare(base: dict, new: dict) -> list[str]:
    diffs = []
    for key, b in base.items():
        if key not in new:
            diffs.append(f"{key}: missing")
            continue
        a = new[key]
        if "order" in b:
            if a["order"] != b["order"]:
                diffs.append(f"{key}: order {b['order']} -> {a['order']}")
            continue
        if b.get("limit_reached") or a.get("limit_reached"):
            diffs.append(f"{key}: reached the wall-time limit (not comparable)")
            continue
        if b["exact"]:
            if (
                b["optimal"]
                and a["optimal"]
                and not math.isclose(a["objective"], b["objective"], rel_tol=0, abs_tol=1e-6)
            ):
                diffs.append(f"{key}: optimum {b['objective']!r} -> {a['objective']!r}")
            elif b["optimal"] != a["optimal"]:
                diffs.append(f"{key}: optimal {b['optimal']} -> {a['optimal']}")
            continue
        if a["objective"] != b["objective"] or a.get("metrics") != b.get("metrics"):
            diffs.append(f"{key}: objective {b['objective']!r} -> {a['objective']!r}")
        elif "routes" in b and a["routes"] != b["routes"]:
            diffs.append(f"{key}: same objective, other routes")
    return diffs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--out", required=True, help="JSON file to write")
    ap.add_argument("--compare", help="baseline JSON to compare with (exit 1 on a difference)")
    ap.add_argument("--sets", default="tiny,small,mid,cvrplib")
    ap.add_argument("--only", help="comma-separated labels (RUNS labels, episode:LABEL, sequencer)")
    ap.add_argument("--no-episodes", action="store_true")
    ap.add_argument("-q", "--quiet", action="store_true")
    args = ap.parse_args()
    log = (lambda s: None) if args.quiet else (lambda s: print(s, file=sys.stderr, flush=True))
    only = set(args.only.split(",")) if args.only else None
    t0 = time.perf_counter()
    results = _solver_runs(set(args.sets.split(",")), only, log)
    if not args.no_episodes:
        results.update(_episodes(only, log))
    if not only or "sequencer" in only:
        results.update(_sequencer_orders())
    Path(args.out).write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    log(f"{len(results)} results in {time.perf_counter() - t0:.0f} s -> {args.out}")
    if args.compare:
        base = json.loads(Path(args.compare).read_text())
        if only or args.sets != ap.get_default("sets") or args.no_episodes:
            base = {k: v for k, v in base.items() if k in results}
        diffs = compare(base, results)
        for d in diffs:
            print(d)
        print(f"{len(base) - len(diffs)} of {len(base)} results identical")
        return 1 if diffs else 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
