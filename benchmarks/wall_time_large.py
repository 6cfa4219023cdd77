"""Wall time, peak memory and objective of every registered solver on large legal instances:
uniform n = 1 000, m = 20 and n = 10 000, m = 100 (generated, seed 0), at 2 s and 10 s limits
(the break-it pass found the heuristics taking 11-25 s and 5-7 GB there for a 2 s limit).
``--merge`` re-runs some solvers and keeps large.json's other cells; ``--render-only`` rewrites
the section from large.json; ``wall_time_table.py`` keeps the section when it rewrites the rest.
Writes ``reports/wall-time/large.json`` and the section "Large instances" of
``reports/wall-time/table.md`` (beside the rows of ``wall_time_table.py``, which it keeps).

    nice python benchmarks/wall_time_large.py [--out reports/wall-time] [--limits 2,10]
        [--sizes n1000,n10000] [--solvers all] [--render-only] [--merge]

Every cell runs in its own child process, one at a time: it generates the instance, makes one
warm-up solve on a tiny instance (imports, checkpoint loads), then times the
``mrta_opt.solvers.run.solve`` call (supports(), the solve, the evaluator) and reports the
process's peak resident memory (``getrusage(RUSAGE_SELF).ru_maxrss``: the instance, the
imports (torch for the learned solvers) and the solve together). A child is killed after
3 × limit + 120 s; its cell reads "killed".
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROMISE = (1.1, 0.5)
SIZES = {"n1000": (1000, 20), "n10000": (10000, 100)}
MARKER = "<!-- wall_time_large.py: everything below is rewritten by it -->"


def child(solver: str, size: str, limit: float) -> None:
    import resource
    import warnings

    from mrta_opt.errors import InputError
    from mrta_opt.generate import generate
    from mrta_opt.solvers.run import solve

    warnings.simplefilter("ignore")
    try:  # warm-up: imports, checkpoint loads, first-call set-up
        solve(solver, generate("uniform", n=6, m=2, k=3, seed=1), time_limit=0.2, seed=0)
    except Exception:  # noqa: BLE001 - the real cell reports it
        pass
    n, m = SIZES[size]
    inst = generate("uniform", n=n, m=m, k=3, seed=0)
    row: dict = {"solver": solver, "instance": size, "n": n, "m": m, "limit": limit}
    t0 = time.perf_counter()
    try:
        sol, res = solve(solver, inst, time_limit=limit, seed=0)
        row.update(
            status="ok",
            objective=sol.objective,
            feasible=sol.feasible,
            runtime=sol.runtime_s,
            served=sum(len(r) for r in res.routes),
            stopped=res.info.get("stopped"),
            empty_at_deadline=bool(res.info.get("empty_at_deadline")),
        )
    except InputError as exc:
        row.update(status="refused", error=str(exc)[:200])
    except Exception as exc:  # noqa: BLE001 - recorded, the table goes on
        row.update(status="error", error=f"{type(exc).__name__}: {str(exc)[:200]}")
    row["wall"] = time.perf_counter() - t0
    row["maxrss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(row), flush=True)


def run_cell(solver: str, size: str, limit: float) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", solver, "--size", size, "--limit", str(limit)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    timeout = 3 * limit + 120
    try:
        out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
        rows = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
        if rows:
            return rows[-1]
        return {
            "solver": solver,
            "instance": size,
            "limit": limit,
            "status": "error",
            "error": (out.stderr.strip().splitlines() or ["child died"])[-1][:200],
        }
    except subprocess.TimeoutExpired:
        return {
            "solver": solver,
            "instance": size,
            "limit": limit,
            "status": "killed",
            "error": f"child killed after {timeout:.0f} s",
        }


def _over(row: dict) -> bool:
    return row.get("wall") is not None and row["wall"] > PROMISE[0] * row["limit"] + PROMISE[1]


def _cell(row: dict | None) -> str:
    if row is None:
        return "not run"
    if row["status"] != "ok":
        return row["status"]
    flag = " empty at deadline" if row.get("empty_at_deadline") else ""
    over = " **over**" if _over(row) else ""
    return f"{row['wall']:.2f} s{over}, {row['maxrss_mb']:.0f} MB, {row['objective']:.0f}{flag}"


def render(rows: list[dict], limits: list[float], sizes: list[str], meta: dict) -> str:
    by = {(r["solver"], r["instance"], r["limit"]): r for r in rows}
    solvers = list(dict.fromkeys(r["solver"] for r in rows))
    head = [f"{s} @ {limit:g} s" for limit in limits for s in sizes]
    lines = [
        MARKER,
        "",
        "## Large instances (n = 1 000 and 10 000)",
        "",
        f"Made by `nice python benchmarks/wall_time_large.py` ({meta['date']}, commit "
        f"`{'`, `'.join(sorted({r.get('commit', meta['commit']) for r in rows}))}`), "
        f"{meta['machine']}; **the machine is shared and was loaded** (load average before "
        f"{meta['load_before']}, after {meta['load_after']}). Instances: uniform n 1 000, m 20 and "
        "n 10 000, m 100, K 3 (generated, seed 0). One child process per cell, one at a time: the cell "
        "is wall time of `mrta_opt.solvers.run.solve` (supports(), the solve, the evaluator), the "
        "process's peak resident memory (imports, instance and solve; torch alone is about 250 MB "
        "for the learned solvers) and the objective; **over** = above "
        f'{PROMISE[0]:g} × limit + {PROMISE[1]:g} s; "empty at deadline" = the solver said it ran out '
        "of time before any plan (`info.empty_at_deadline`). Before the fix (break-it pass, n 10 000 "
        "at 2 s): greedy, auction, cbba, ga, pso and ortools took 11-25 s and 5-7 GB and returned "
        "objective 0; nco and nco+ls were still running at 150 s; three-layer found 79 244 at n 10 000 "
        "but took about 45 s for 2 s (measured here before the fix). For scale: the fallback first plan "
        "(`mrta_opt/routes/first_plan.py`) scores 7 828 at n 1 000 and 87 979 at n 10 000 when it runs "
        "to the end (0.1 s and 4-6 s here); the cells that show exactly these values returned it.",
        "",
        "| solver | " + " | ".join(head) + " |",
        "|---|" + "---:|" * len(head),
    ]
    for s in solvers:
        lines.append(f"| {s} | " + " | ".join(_cell(by.get((s, z, limit))) for limit in limits for z in sizes) + " |")
    over = [r for r in rows if _over(r)]
    ran = sum(r["status"] == "ok" for r in rows)
    lines += [
        "",
        f"Runs over the promise: {len(over)} of {ran} that ran"
        + (
            ""
            if not over
            else ": " + ", ".join(f"{r['solver']} {r['instance']} @ {r['limit']:g} s = {r['wall']:.1f} s" for r in over)
        ),
        "",
    ]
    refused: dict[str, str] = {}
    for r in rows:
        if r["status"] == "refused":
            why = r.get("error", "").split(": ", 2)[-1].replace(str(ROOT) + "/", "")
            refused.setdefault(r["solver"], why.split("; make one")[0].split(" (this instance")[0])
    if refused:
        lines += ["Refused (every cell): " + "; ".join(f"{s}: {why}" for s, why in refused.items()) + ".", ""]
    errors = [r for r in rows if r["status"] in ("error", "killed")]
    if errors:
        lines += ["Not run to the end:", ""]
        lines += [
            f"- {r['solver']} {r['instance']} @ {r['limit']:g} s: {r['status']}: {r.get('error', '')}" for r in errors
        ]
        lines.append("")
    return "\n".join(lines)


def _load() -> str:
    try:
        return " / ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "reports" / "wall-time"))
    ap.add_argument("--limits", default="2,10")
    ap.add_argument("--sizes", default=",".join(SIZES))
    ap.add_argument("--solvers", default="all")
    ap.add_argument("--render-only", action="store_true", help="rewrite table.md from large.json")
    ap.add_argument("--merge", action="store_true", help="keep large.json's other cells (rerun some solvers)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--size", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--limit", type=float, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child, args.size, args.limit)
        return 0

    from mrta_opt.bench.runner import available_solvers
    from mrta_opt.io import write_atomic

    log = lambda s: print(f"[{time.strftime('%H:%M:%S')}] {s}", flush=True)  # noqa: E731
    limits = [float(x) for x in args.limits.split(",")]
    sizes = args.sizes.split(",")
    solvers = available_solvers() if args.solvers == "all" else args.solvers.split(",")
    commit = (
        subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
        or "?"
    )
    meta = {
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": commit,
        "load_before": _load(),
        "machine": f"{os.cpu_count()} CPU cores, {platform.machine()}, Python {platform.python_version()}",
    }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    if args.render_only or args.merge:
        saved = json.loads((out / "large.json").read_text())
        rows = saved["rows"]
        if args.render_only:
            meta, solvers = saved["meta"], []
        else:
            meta["merged_with"] = saved["meta"]["commit"]
    for s in solvers:
        for size in sizes:
            for limit in limits:
                row = {**run_cell(s, size, limit), "commit": commit}
                at = [x for x, r in enumerate(rows) if (r["solver"], r["instance"], r["limit"]) == (s, size, limit)]
                if at:
                    rows[at[0]] = row
                else:
                    rows.append(row)
                log(f"{s} {size} @ {limit:g} s: {_cell(row)}")
                meta["load_after"] = _load()
                # written after every cell, so a run stopped half-way keeps what it measured
                write_atomic(out / "large.json", json.dumps({"meta": meta, "rows": rows}, indent=1) + "\n")
    table = out / "table.md"
    text = table.read_text() if table.exists() else ""
    text = text.split(MARKER)[0].rstrip("\n")
    write_atomic(table, (text + "\n\n" if text else "") + render(rows, limits, sizes, meta) + "\n")
    log(f"wrote {table}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
