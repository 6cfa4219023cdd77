"""Wall time against the time limit: every registered solver at 2 s and 10 s on n = 10, 40 and
100 (issue 15, "must show"), as the machine is, and again with two busy processes beside it;
optionally milp/cpsat wall time and objective on paper-static for several source trees (e.g.
before and after a fix). Writes ``reports/wall-time/table.md`` (and ``cells.json``).

    python benchmarks/wall_time_table.py [--out reports/wall-time] [--limits 2,10]
        [--compare LABEL=SRC_DIR ...] [--exact-seeds 0,1,2] [--no-busy]

Each solver runs in its own child process (one warm-up solve on a tiny instance first, so
imports and checkpoint loads are not charged to the first cell); a cell's wall time is the
``mrta_opt.solvers.run.solve`` call around the solver (supports(), the solve, the evaluator).
A child is killed after 3 × the limits + 30 s per cell; its unfinished cells read "killed".
The busy processes are ``python -c 'while True: pass'``, started before and killed after
that condition's runs. Instances: ``uniform`` n = 10, m = 3 (generated, seed 0),
``instances/paper-static`` n = 40, m = 8 (seed 0), ``instances/mid`` uniform n = 100, m = 20
(seed 0).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from datetime import datetime, UTC
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The promise the exact solvers make (issue 12) and the bench's integrity note uses.
PROMISE = (1.1, 0.5)
SIZES = ("n10", "n40", "n100")


def _instance(name: str, root: Path):
    from mrta_opt.generate import generate
    from mrta_opt.instance import Instance

    if name == "n10":
        return generate("uniform", n=10, m=3, k=3, seed=0)
    if name == "n40":
        return Instance.load(root / "instances" / "paper-static" / "paper-static-n40-m8-k3-s0.json")
    if name == "n100":
        return Instance.load(root / "instances" / "mid" / "uniform-n100-m20-k3-s0.json")
    if name.startswith("paper-static-s"):
        return Instance.load(root / "instances" / "paper-static" / f"paper-static-n40-m8-k3-s{name[14:]}.json")
    raise ValueError(name)


def child(solver: str, cells: list[tuple[str, float]], root: Path) -> None:
    """One JSON line per (instance, limit) cell, in order."""
    import warnings

    from mrta_opt.errors import InputError
    from mrta_opt.generate import generate
    from mrta_opt.solvers.run import solve

    warnings.simplefilter("ignore")
    try:  # warm-up: imports, checkpoint loads, first-call set-up
        solve(solver, generate("uniform", n=6, m=2, k=3, seed=1), time_limit=0.2, seed=0)
    except Exception:
        pass
    for name, limit in cells:
        inst = _instance(name, root)
        row = {"solver": solver, "instance": name, "n": inst.n, "m": inst.m, "limit": limit}
        t0 = time.perf_counter()
        try:
            sol, res = solve(solver, inst, time_limit=limit, seed=0)
            row.update(
                status="ok",
                objective=sol.objective,
                optimal=sol.optimal,
                runtime=sol.runtime_s,
                solver_status=str(res.info.get("status", "")),
            )
        except InputError as exc:
            row.update(status="refused", error=str(exc)[:200])
        except Exception as exc:  # noqa: BLE001 - recorded, the table goes on
            row.update(status="error", error=f"{type(exc).__name__}: {str(exc)[:200]}")
        row["wall"] = time.perf_counter() - t0
        print(json.dumps(row), flush=True)


def run_child(solver: str, cells: list[tuple[str, float]], src: Path, log) -> list[dict]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")])}
    cmd = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--child",
        solver,
        "--root",
        str(src),
        "--cells",
        json.dumps(cells),
    ]
    timeout = sum(3 * limit + 30 for _, limit in cells) + 60
    t0 = time.perf_counter()
    try:
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout, cwd=src)
        text, killed = out.stdout, False
    except subprocess.TimeoutExpired as exc:
        text = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        killed = True
    rows = [json.loads(line) for line in text.splitlines() if line.startswith("{")]
    for name, limit in cells[len(rows) :]:
        rows.append(
            {
                "solver": solver,
                "instance": name,
                "limit": limit,
                "status": "killed" if killed else "error",
                "wall": None,
                "error": f"child killed after {timeout:.0f} s" if killed else "child died",
            }
        )
    log(f"{solver}: {len(cells)} cells in {time.perf_counter() - t0:.0f} s" + (" (killed)" if killed else ""))
    return rows


def _load() -> str:
    try:
        return " / ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def _busy(k: int) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(k)]


def _over(row: dict) -> bool:
    return row.get("wall") is not None and row["wall"] > PROMISE[0] * row["limit"] + PROMISE[1]


def _cell(row: dict | None) -> str:
    if row is None:
        return ""
    if row["status"] == "refused":
        return "refused"
    if row["status"] in ("error", "killed"):
        return row["status"] + (f" ({row['wall']:.1f} s)" if row.get("wall") else "")
    mark = " **over**" if _over(row) else ""
    return f"{row['wall']:.2f}{mark}"


def render(conditions: list[dict], exact: list[dict], limits: list[float], meta: dict) -> str:
    lines = [
        "# Wall time against the time limit",
        "",
        f"Made by `python benchmarks/wall_time_table.py` ({meta['date']}, commit `{meta['commit']}`), "
        f"{meta['machine']}. **The machine is shared**: other sessions' jobs and a training run were "
        "using its cores throughout, so the first table is already a loaded machine, not an idle one; "
        "its load averages (1 / 5 / 15 min) are given per table. The second table adds two busy "
        "processes (`python -c 'while True: pass'`) beside each run.",
        "",
        "A cell is the wall time in seconds of one `mrta_opt.solvers.run.solve` call (supports(), "
        "the solve, the evaluator) after a warm-up solve in the same process, seed 0; **over** marks "
        f"a run above {PROMISE[0]:g} × limit + {PROMISE[1]:g} s (what the bench now records as an "
        "integrity note); refused = the solver declines the instance (size limits of the exact "
        "methods). Instances: n10 = uniform n 10, m 3 (generated, seed 0); n40 = paper-static s0 "
        "(m 8); n100 = mid uniform-n100-m20 s0.",
        "",
    ]
    for cond in conditions:
        rows = {(r["solver"], r["instance"], r["limit"]): r for r in cond["rows"]}
        solvers = list(dict.fromkeys(r["solver"] for r in cond["rows"]))
        lines += [
            f"## {cond['title']}",
            "",
            f"Load average before {cond['load_before']}, after {cond['load_after']}.",
            "",
        ]
        head = [f"{s} @ {limit:g} s" for limit in limits for s in SIZES]
        lines += ["| solver | " + " | ".join(head) + " |", "|---|" + "---:|" * len(head)]
        for s in solvers:
            cells = [_cell(rows.get((s, size, limit))) for limit in limits for size in SIZES]
            lines.append(f"| {s} | " + " | ".join(cells) + " |")
        over = [r for r in cond["rows"] if _over(r)]
        lines += [
            "",
            f"Runs over the promise: {len(over)} of "
            f"{sum(r['status'] == 'ok' for r in cond['rows'])} that ran"
            + (
                ""
                if not over
                else ": "
                + ", ".join(f"{r['solver']} {r['instance']} @ {r['limit']:g} s = {r['wall']:.1f} s" for r in over)
            ),
            "",
        ]
    if exact:
        lines += [
            "## milp and cpsat on paper-static (n 40, m 8, K 3)",
            "",
            "Wall time (s) and objective per source tree; greedy's objective for reference "
            "(an exact run that cannot prove should never return less).",
            "",
            "| source | solver | limit | seed | wall s | objective | status | greedy |",
            "|---|---|---:|---:|---:|---:|---|---:|",
        ]
        for r in exact:
            obj = f"{r['objective']:.2f}" if r.get("objective") is not None else r["status"]
            wall = f"{r['wall']:.2f}" if r.get("wall") is not None else "—"
            lines.append(
                f"| {r['source']} | {r['solver']} | {r['limit']:g} | {r['instance'][14:]} | {wall}"
                f"{' **over**' if _over(r) else ''} | {obj} | {r.get('solver_status', '')} | "
                f"{r.get('greedy', float('nan')):.2f} |"
            )
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "reports" / "wall-time"))
    ap.add_argument("--limits", default="2,10")
    ap.add_argument("--solvers", default="all")
    ap.add_argument("--no-busy", action="store_true", help="skip the two-busy-processes condition")
    ap.add_argument(
        "--compare",
        action="append",
        default=[],
        metavar="LABEL=SRC",
        help="milp/cpsat on paper-static with this source tree on PYTHONPATH (repeatable)",
    )
    ap.add_argument("--exact-seeds", default="0,1,2")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--cells", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--root", default=str(ROOT), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child, [tuple(c) for c in json.loads(args.cells)], Path(args.root))
        return 0

    from mrta_opt.bench.runner import available_solvers
    from mrta_opt.io import write_atomic

    log = lambda s: print(f"[{time.strftime('%H:%M:%S')}] {s}", flush=True)  # noqa: E731
    limits = [float(x) for x in args.limits.split(",")]
    solvers = available_solvers() if args.solvers == "all" else args.solvers.split(",")
    cells = [(size, limit) for limit in limits for size in SIZES]
    commit = (
        subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
        or "?"
    )
    meta = {
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": commit,
        "machine": f"{os.cpu_count()} CPU cores, {platform.machine()}, Python {platform.python_version()}",
    }
    conditions = []
    for busy in [0] if args.no_busy else [0, 2]:
        procs = _busy(busy)
        try:
            cond = {
                "title": "As the machine is (shared)" if not busy else "With two busy processes beside it",
                "busy": busy,
                "load_before": _load(),
                "rows": [],
            }
            log(f"condition: {cond['title']} (load {cond['load_before']})")
            for s in solvers:
                cond["rows"] += run_child(s, cells, ROOT, log)
            cond["load_after"] = _load()
        finally:
            for p in procs:
                p.kill()
                p.wait()
        conditions.append(cond)
    exact = []
    if args.compare:
        seeds = [int(s) for s in args.exact_seeds.split(",")]
        from mrta_opt.solvers.greedy import GreedySolver

        greedy = {}
        for seed in seeds:
            inst = _instance(f"paper-static-s{seed}", ROOT)
            from mrta_opt.evaluator import objective

            greedy[f"paper-static-s{seed}"] = objective(inst, GreedySolver().solve(inst, time_limit=60, seed=0).routes)
        for spec in args.compare:
            label, _, src = spec.partition("=")
            log(f"exact: {label} ({src})")
            for s in ("milp", "cpsat"):
                rows = run_child(
                    s,
                    [(f"paper-static-s{seed}", limit) for limit in limits for seed in seeds],
                    Path(src).resolve(),
                    log,
                )
                for r in rows:
                    r["source"], r["greedy"] = label, greedy[r["instance"]]
                exact += rows
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(
        out / "cells.json", json.dumps({"meta": meta, "conditions": conditions, "exact": exact}, indent=1) + "\n"
    )
    # keep the section wall_time_large.py writes below its marker (large instances)
    old = (out / "table.md").read_text() if (out / "table.md").exists() else ""
    marker = "<!-- wall_time_large.py: everything below is rewritten by it -->"
    kept = "\n" + old[old.index(marker) :] if marker in old else ""
    write_atomic(out / "table.md", render(conditions, exact, limits, meta) + "\n" + kept)
    log(f"wrote {out / 'table.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
