"""Env B at the paper's budget (issue 21, deliverable 4): Table 2's Env B arms
(``table2-B/three-layer``, ``table2-B/two-stage`` on ``paper-table2-dynamic``) and Fig. 8's
(``fig8/global``, ``fig8/selection-only`` on ``paper-dynamic``) trained for 1000 episodes, 3 seeds
(budget ``envb``: ``python -m paper train --budget envb --only table2,fig8 --arms table2-B,fig8``).

``python -m paper envb -o reports/paper-envb [--budget envb]`` evaluates every finished run's final
checkpoint on its family's held-out instances (seeds 0..9: for paper-table2-dynamic the ten
instances Table 2 uses), one simulator episode each, and writes ``envb.csv`` (one row per run)
and ``envb.md``: per arm the mean ± sample std over seeds of each seed's mean total return
(eq. 4), return and distance cost, beside the paper's Table 2 figures, the calibrated auction and
the best rolling re-solve policy from ``table2.json`` (when ``--table2`` names it). A run still
training is listed with its episodes done and not evaluated. Each evaluation is cached beside
its checkpoint (``envb-eval.json``, keyed by the checkpoint's episode count).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

from mrta_opt.errors import InputError
from mrta_opt.io import write_atomic
from paper import ablations, budget as B, heldout, runs as R, stats
from paper.table2.spec import PAPER

COLUMNS = ("experiment", "arm", "seed", "family", "episodes", "instances", "total", "return", "dis_cost", "eval_s")
#: The paper's Table 2 Env B figures per arm (Fig. 8's arms have no Table 2 figure).
PAPER_B = {("table2-B", "three-layer"): PAPER["B"]["three-layer"], ("table2-B", "two-stage"): PAPER["B"]["two-stage"]}


def envb_runs(budget: B.Budget) -> list[R.Run]:
    return [r for r in R.table2_runs(budget) if r.experiment == "table2-B"] + ablations.runs(budget, "fig8")


def _eval(run: R.Run, budget: B.Budget, count: int) -> dict[str, Any] | None:
    out = run.out(budget.runs_dir)
    done = R.episodes_done(out)
    ckpt = out / "checkpoint.pt"
    if done < run.episodes or not ckpt.is_file():
        return None
    cache = out / "envb-eval.json"
    if cache.is_file():
        data = json.loads(cache.read_text())
        if data.get("episodes") == done and data.get("instances") == count:
            return data
    fam = run.config["family"]
    sizes = budget.sizes.get(fam)
    t0 = time.perf_counter()
    m = heldout.evaluate(run.method, ckpt, heldout.instances(fam, count, sizes), dynamic=True)
    data = {
        "episodes": done,
        "instances": count,
        "total": m["objective"],
        "return": m["return"],
        "dis_cost": m["dis_cost"],
        "eval_s": time.perf_counter() - t0,
    }
    write_atomic(cache, json.dumps(data, indent=1) + "\n")
    return data


def evaluate_all(budget: B.Budget, count: int = 10, echo=lambda s: None) -> tuple[list[dict[str, Any]], list[str]]:
    """(one row per finished run, the runs not finished with their episodes done)."""
    rows, pending = [], []
    for run in envb_runs(budget):
        ev = _eval(run, budget, count)
        if ev is None:
            pending.append(f"{run.key}: {R.episodes_done(run.out(budget.runs_dir))} of {run.episodes} episodes")
            continue
        rows.append(
            {
                "experiment": run.experiment,
                "arm": run.arm,
                "seed": run.seed,
                "family": run.config["family"],
                **{k: ev[k] for k in ("episodes", "instances", "total", "return", "dis_cost", "eval_s")},
            }
        )
        echo(f"{run.key}: total {ev['total']:.1f}")
    return rows, pending


def baselines(table2_json: Path | None) -> dict[str, float]:
    """The calibrated auction's and the best rolling policy's mean total on paper-table2-dynamic."""
    if table2_json is None or not table2_json.is_file():
        return {}
    data = json.loads(table2_json.read_text())
    out: dict[str, float] = {}
    for st in data.get("sets", []):
        if st.get("set") != "paper-table2-dynamic":
            continue
        for r in st.get("rows", []):
            total = (r.get("total") or {}).get("mean")
            if total is None:
                continue
            if r["method"] == "auction":
                out["auction"] = float(total)
            elif r["method"].startswith("rolling:") and total > out.get("best rolling", -1e18):
                out["best rolling"], out["best rolling name"] = float(total), r["method"]  # type: ignore[assignment]
            elif r["method"] == "upper bound":
                out["upper bound"] = float(total)
    return out


def markdown(
    rows: Sequence[Mapping[str, Any]], pending: Sequence[str], refs: Mapping[str, Any], budget: B.Budget
) -> str:
    L = [
        "# Env B at the paper's 1000 episodes (issue 21)",
        "",
        f"Budget `{budget.name}`: {budget.episodes_of('table2-B')} episodes per run, seeds "
        f"{', '.join(map(str, budget.seeds))}. Each finished run's final checkpoint plays one simulator episode on "
        "each of its family's held-out instances (seeds 0–9); a seed's value is its mean over them, the table "
        "gives mean ± sample std over seeds (`paper/envb.py`).",
        "",
        "| experiment | arm | family | seeds | total return | return | dis cost | paper total |",
        "|---|---|---|---|---|---|---|---|",
    ]
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["experiment"], r["arm"]), []).append(r)
    for (exp, arm), rs in groups.items():
        cells = [stats.pm([float(r[k]) for r in rs]) for k in ("total", "return", "dis_cost")]
        p = PAPER_B.get((exp, arm), {}).get("total")
        L.append(
            f"| {exp} | {arm} | {rs[0]['family']} | {len(rs)} | "
            + " | ".join(cells)
            + f" | {f'{p[0]:g} ± {p[1]:g}' if p else '—'} |"
        )
    if refs:
        parts = []
        if "auction" in refs:
            paper_auction = PAPER["B"]["auction"]["total"][0]
            parts.append(f"calibrated online auction {refs['auction']:.1f} (paper: {paper_auction:g})")
        if "best rolling" in refs:
            parts.append(f"best rolling re-solve ({refs['best rolling name']}) {refs['best rolling']:.1f}")
        if "upper bound" in refs:
            parts.append(f"column-generation upper bound {refs['upper bound']:.1f}")
        L += ["", "On paper-table2-dynamic (the same ten instances, `table2.json`): " + "; ".join(parts) + "."]
    if pending:
        L += ["", "Not finished (not evaluated): " + "; ".join(pending) + "."]
    return "\n".join(L) + "\n"


def write_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    R.write_rows(path, COLUMNS, rows)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m paper envb", description=__doc__.splitlines()[0])
    ap.add_argument("--budget", default="envb", help=f"one of {', '.join(B.BUDGETS)}")
    ap.add_argument("-o", "--out", default=None, help="report folder (default: the budget's report_dir)")
    ap.add_argument("--runs", default=None, help="training runs folder (default: the budget's runs_dir)")
    ap.add_argument("--instances", type=int, default=10, help="held-out instances per run (seeds 0..N-1)")
    ap.add_argument("--table2", default="reports/paper/table2.json", help="Table 2's table2.json (baselines)")
    args = ap.parse_args(argv)
    try:
        budget = B.get(args.budget)
        if args.runs:
            budget = budget.replace(runs_dir=args.runs)
        if args.instances < 1:
            raise InputError("--instances", f"expected an integer >= 1, got {args.instances}")
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out or budget.report_dir)
    rows, pending = evaluate_all(budget, args.instances, lambda s: print(s, file=sys.stderr, flush=True))
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "envb.csv", rows)
    write_atomic(
        out / "envb.md", markdown(rows, pending, baselines(Path(args.table2) if args.table2 else None), budget)
    )
    print(f"{out}/envb.md: {len(rows)} runs evaluated, {len(pending)} not finished")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
