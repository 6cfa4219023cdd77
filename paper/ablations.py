"""The ablations of §5.1 (Fig. 6–9), each one command:
``python -m paper all --only fig6`` (or fig7, fig8, fig9).

- Fig. 6 (``paper-idealized``, Env A): Global Allocation + Individual Selection (``global``)
  against Individual Selection alone (``selection-only``: ``global_layer = false``, robots
  select one after another from the shared task set); the exact optimum of the held-out
  instances (``milp``) is drawn as a line.
- Fig. 7 (``limited-robots``, Env A): the same two arms; tasks done along training shows
  whether selection-only drops (the paper: sharply after ~400 epochs).
- Fig. 8 (``paper-dynamic``, Env B): the same two arms, plus robots deployed.
- Fig. 9 (``paper-static``, Env A): with / without Sequence Optimization. The allocation layers
  are trained with the eq. 13 reward, which does not involve the visiting order, so both arms
  share the trained networks: every checkpoint is evaluated with the Sequence layer (the
  pointer network where its checkpoint exists; cheapest insertion + 2-opt as a second line)
  and without it (tasks executed in the order Individual Selection picked them).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from mrta_opt.io import write_atomic
from paper import heldout, report as P, runs as R, stats
from paper.budget import Budget
from paper.claims import Claim

GLOBAL, SELECTION = "global", "selection-only"
SPECS = {
    "fig6": {
        "env": "static",
        "family": "paper-idealized",
        "title": "Fig. 6: idealized scenario (paper-idealized, 4 specialists + 1 generalist, 20 tasks)",
    },
    "fig7": {
        "env": "static",
        "family": "limited-robots",
        "title": "Fig. 7: limited number of robots (6 robots, 50 tasks)",
    },
    "fig8": {
        "env": "dynamic",
        "family": "paper-dynamic",
        "title": "Fig. 8: limited number of tasks (Env B, paper-dynamic: 2-3 robots join every 30 steps)",
    },
    "fig9": {"env": "static", "family": "paper-static", "title": "Fig. 9: with / without Sequence Optimization"},
}
LABELS = {GLOBAL: "Global Allocation + Individual Selection", SELECTION: "Individual Selection only"}


def has_field(name: str) -> bool:
    from learned.three_layer.config import TrainConfig

    return name in TrainConfig.__dataclass_fields__


def fig9_variants() -> tuple[str, ...]:
    from learned.three_layer.sequencing import POINTER_CHECKPOINT

    return ("pointer", "insertion", "none") if POINTER_CHECKPOINT.is_file() else ("insertion", "none")


def arms_of(experiment: str) -> list[tuple[str, dict[str, Any]]]:
    if experiment == "fig9":
        return [(GLOBAL, {})]
    arms: list[tuple[str, dict[str, Any]]] = [(GLOBAL, {})]
    if has_field("global_layer"):
        arms.append((SELECTION, {"global_layer": False}))
    return arms


def variants_of(experiment: str, arm: str) -> tuple[str, ...]:
    """Fig. 9: the Sequence layers; the global arm of Fig. 6-8 also with the packing decode
    (a named variant, same checkpoints)."""
    if experiment == "fig9":
        return fig9_variants()
    return ("default", "pack") if arm == GLOBAL else ("default",)


def runs(budget: Budget, experiment: str) -> list[R.Run]:
    spec = SPECS[experiment]
    return [
        R.make_run(
            budget,
            experiment,
            arm,
            seed,
            env=spec["env"],
            family=spec["family"],
            changes=changes,
            variants=variants_of(experiment, arm),
        )
        for arm, changes in arms_of(experiment)
        for seed in budget.seeds
    ]


# --------------------------------------------------------------------------- optimum
def optimum(budget: Budget, runs_dir: str | Path) -> dict[str, Any]:
    """Fig. 6's line: ``milp`` on the held-out paper-idealized instances (cached in
    ``<runs_dir>/fig6/optimum.json``)."""
    from mrta_opt.solvers.run import solve

    spec = SPECS["fig6"]
    sizes = budget.sizes.get(spec["family"])
    insts = heldout.instances(spec["family"], budget.eval_instances, sizes)
    path = Path(runs_dir) / "fig6" / "optimum.json"
    cache = json.loads(path.read_text()) if path.is_file() else {}
    changed = False
    for inst in insts:
        if inst.name in cache and cache[inst.name]["time_limit"] >= budget.optimum_time_limit:
            continue
        sol, _ = solve("milp", inst, time_limit=budget.optimum_time_limit, seed=0)
        ev = {
            "objective": sol.objective,
            "return": sol.reward - sol.activation_cost,
            "dis_cost": sol.distance_cost,
            "optimal": bool(sol.optimal),
            "time_limit": budget.optimum_time_limit,
            "runtime_s": sol.runtime_s,
        }
        cache[inst.name] = ev
        changed = True
    if changed:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, json.dumps(cache, indent=1) + "\n")
    rows = [cache[i.name] for i in insts]
    return {
        "objective": sum(r["objective"] for r in rows) / len(rows),
        "return": sum(r["return"] for r in rows) / len(rows),
        "dis_cost": sum(r["dis_cost"] for r in rows) / len(rows),
        "proven": sum(r["optimal"] for r in rows),
        "instances": len(rows),
        "tasks": insts[0].n,
    }


# ---------------------------------------------------------------------------- report
def _budget_text(budget: Budget, experiment: str) -> str:
    return f"budget {budget.name}: {budget.episodes_of(experiment)} episodes (paper: 1000), {len(budget.seeds)} seeds"


def _optimum_from(d: Path) -> dict[str, Any]:
    """Fig. 6's optimum row of a built report's summary.csv (``report --from-tables``)."""
    import re

    row = next((r for r in R.read_rows(d / "summary.csv") if r["arm"] == "optimum"), None)
    if row is None:
        raise FileNotFoundError(f"{d / 'summary.csv'} has no optimum row")
    m = re.search(r"(\d+) of (\d+) proven", row.get("label", ""))
    tasks = SPECS["fig6"]["family"]
    from mrta_opt.generate import FAMILIES

    return {
        "objective": float(row["objective_mean"]),
        "return": float(row["return_mean"]),
        "dis_cost": float(row["dis_cost_mean"]),
        "proven": int(m.group(1)) if m else 0,
        "instances": int(m.group(2)) if m else 0,
        "tasks": FAMILIES[tasks].n,
    }


def report(experiment: str, budget: Budget, out: Path, tables: P.Tables | None = None) -> list[Claim]:
    """Tables and figure of one ablation in ``out/<experiment>/``; returns its claims.
    ``tables``: rebuild from the report's own CSVs instead of the runs folder."""
    spec = SPECS[experiment]
    d = out / experiment
    rs = runs(budget, experiment)
    by_arm: dict[str, list[R.Run]] = {}
    for r in rs:
        by_arm.setdefault(r.arm, []).append(r)
    if experiment == "fig9":
        labels = {
            "pointer": "with Sequence Optimization (pointer network)",
            "insertion": "with Sequence Optimization (insertion + 2-opt)",
            "none": "without (pick order)",
        }
        arms = [P.Arm(GLOBAL, by_arm[GLOBAL], variant=v, label=labels[v]) for v in fig9_variants()]
    else:
        arms = [P.Arm(a, lst, label=LABELS[a]) for a, lst in by_arm.items()]
        if GLOBAL in by_arm:
            arms.append(
                P.Arm(GLOBAL, by_arm[GLOBAL], variant="pack", label=f"{LABELS[GLOBAL]}, packing decode (variant)")
            )
    P.load_arms(arms, tables or budget.runs_dir)
    extra, hlines = [], None
    if experiment == "fig6":
        opt = _optimum_from(d) if tables is not None else optimum(budget, budget.runs_dir)
        extra.append(
            {
                "arm": "optimum",
                "variant": "milp",
                "label": f"exact optimum (milp, {opt['proven']} of {opt['instances']} proven)",
                "seeds_with_data": 1,
                "seeds_done": 1,
                "episodes": 0,
                "target_episodes": 0,
                "objective_mean": opt["objective"],
                "objective_std": 0.0,
                "return_mean": opt["return"],
                "return_std": 0.0,
                "dis_cost_mean": opt["dis_cost"],
                "dis_cost_std": 0.0,
            }
        )
        hlines = {
            "objective": (opt["objective"], "exact optimum (milp)"),
            "tasks_done": (float(opt["tasks"]), "all tasks"),
        }
    summary = P.write_tables(d, arms, extra_summary=extra)
    metrics = {
        "fig6": ("objective", "tasks_done", "return"),
        "fig7": ("objective", "tasks_done", "return"),
        "fig8": ("objective", "robots", "tasks_done", "return"),
        "fig9": ("return", "objective", "dis_cost", "cost_per_task"),
    }[experiment]
    P.band_figure(d / experiment, arms, metrics, f"{spec['title']} — {_budget_text(budget, experiment)}", hlines=hlines)
    return CLAIMS[experiment](arms, summary, budget, f"{experiment}/summary.csv")


def _arm(arms: list[P.Arm], name: str, variant: str = "default") -> P.Arm | None:
    return next((a for a in arms if a.name == name and a.variant == variant), None)


def _versus(
    c: Claim, arms, summary, csv, metric: str, higher: bool, budget: Budget, experiment: str, variant: str = "default"
) -> Claim:
    g, s = _arm(arms, GLOBAL, variant), _arm(arms, SELECTION)
    c.budget = _budget_text(budget, experiment)
    name = "global" if variant == "default" else f"global ({variant} decode)"
    if s is None or g is None:
        c.reason = "an arm is missing (selection-only mode or this variant's evaluation)"
        return c
    c.ours = (
        f"{name} {c.mean_pm(csv, summary, GLOBAL, variant, metric)} vs selection-only "
        f"{c.mean_pm(csv, summary, SELECTION, 'default', metric)}"
    )
    c.verdict, c.reason, _ = stats.compare(g.finals(metric), s.finals(metric), higher_is_better=higher)
    return c


def _pack(c: Claim, arms, summary, csv, metric: str, higher: bool, budget: Budget, experiment: str) -> Claim:
    """The same comparison with the global arm decoded by capacity-aware packing (a named
    variant of the same checkpoints, not the paper's decode)."""
    v = Claim(f"{c.id}-pack", c.figure, c.claim + " — packing decode (variant)", c.paper)
    return _versus(v, arms, summary, csv, metric, higher, budget, experiment, variant="pack")


def claims_fig6(arms, summary, budget, csv) -> list[Claim]:
    a = _versus(
        Claim(
            "6a",
            "Fig. 6",
            "Global Allocation beats Individual Selection alone (final return)",
            "global reaches the maximum return; selection-only is left with unfinished tasks",
        ),
        arms,
        summary,
        csv,
        "objective",
        True,
        budget,
        "fig6",
    )
    b = _versus(
        Claim(
            "6b", "Fig. 6", "Global Allocation completes more tasks", "all 20 tasks completed with global allocation"
        ),
        arms,
        summary,
        csv,
        "tasks_done",
        True,
        budget,
        "fig6",
    )
    a_pack = _pack(a, arms, summary, csv, "objective", True, budget, "fig6")
    c = Claim(
        "6c",
        "Fig. 6",
        "Global Allocation reaches the optimum",
        "achieves the maximum overall return",
        budget=_budget_text(budget, "fig6"),
    )
    g = _arm(arms, GLOBAL)
    opt = summary.get(("optimum", "milp"))
    if g is not None and opt is not None and g.finals("objective"):
        o = float(opt["objective_mean"])
        gaps = [(o - v) / abs(o) for v in g.finals("objective")]
        mean_gap = sum(gaps) / len(gaps)
        c.ours = (
            f"global {c.mean_pm(csv, summary, GLOBAL, 'default', 'objective')}; exact optimum "
            f"{c.cite(csv, 'optimum', 'milp', 'objective_mean', o)}; mean gap {100 * mean_gap:.1f} %"
        )
        c.verdict = stats.REPRODUCED if mean_gap <= 0.02 else stats.INCONCLUSIVE if mean_gap <= 0.10 else stats.REFUTED
        c.reason = f"mean gap {100 * mean_gap:.1f} % (rule: ≤ 2 % reproduced, ≤ 10 % inconclusive)"
    else:
        c.reason = "no global runs or no optimum"
    return [a, a_pack, b, c]


def _drop(arm: P.Arm) -> list[float]:
    out = []
    for seed in sorted(arm.curves):
        td = [r["tasks_done"] for r in arm.curves[seed] if not math.isnan(r["tasks_done"])]
        if len(td) >= 2 and max(td) > 0:
            out.append((max(td) - td[-1]) / max(td))
    return out


def claims_fig7(arms, summary, budget, csv) -> list[Claim]:
    a = _versus(
        Claim(
            "7a",
            "Fig. 7",
            "Global Allocation beats Individual Selection alone (final return, 6 robots)",
            "global allocation consistently outperforms the baseline",
        ),
        arms,
        summary,
        csv,
        "objective",
        True,
        budget,
        "fig7",
    )
    a_pack = _pack(a, arms, summary, csv, "objective", True, budget, "fig7")
    b = Claim(
        "7b",
        "Fig. 7",
        "Selection-only: tasks done drop sharply after ~400 epochs",
        "tasks completed by selection-only drop sharply after about 400 epochs",
        budget=_budget_text(budget, "fig7"),
    )
    g, s = _arm(arms, GLOBAL), _arm(arms, SELECTION)
    if s is None or g is None:
        b.reason = "the selection-only mode is not in this checkout"
        return [a, a_pack, b]
    ds, dg = _drop(s), _drop(g)
    ms, ss, ns = stats.mean_std(ds)
    mg, _, _ = stats.mean_std(dg)
    b.ours = (
        f"drop of tasks done from the curve's peak to its end: selection-only {100 * ms:.1f} ± {100 * ss:.1f} % "
        f"(n={ns}), global {100 * mg:.1f} %; final tasks done selection-only "
        f"{b.mean_pm(csv, summary, SELECTION, 'default', 'tasks_done')}"
    )
    iv = stats.paired(ds) if len(ds) >= 2 else None
    if budget.episodes_of("fig7") < 400:
        b.verdict = stats.NOT_TESTABLE
        b.reason = f"our runs are {budget.episodes_of('fig7')} episodes, the paper's drop comes after ~400"
    elif iv is None:
        b.reason = "fewer than 2 seeds"
    elif ms >= 0.10 and iv.lo > 0 and ms > mg:
        b.verdict, b.reason = stats.REPRODUCED, f"mean drop {100 * ms:.1f} % ≥ 10 %, CI above 0, more than global"
    else:
        b.verdict = stats.REFUTED if ms < 0.05 else stats.INCONCLUSIVE
        b.reason = f"mean drop {100 * ms:.1f} % (rule: ≥ 10 % with CI above 0 and more than global)"
    return [a, a_pack, b]


def claims_fig8(arms, summary, budget, csv) -> list[Claim]:
    a = _versus(
        Claim(
            "8a",
            "Fig. 8",
            "Global Allocation beats Individual Selection alone in Env B (final return)",
            "an effective allocation strategy improves the total reward",
        ),
        arms,
        summary,
        csv,
        "objective",
        True,
        budget,
        "fig8",
    )
    b = _versus(
        Claim(
            "8b",
            "Fig. 8",
            "Global Allocation deploys fewer robots",
            "reduces the number of required robots, lowering overall cost",
        ),
        arms,
        summary,
        csv,
        "robots",
        False,
        budget,
        "fig8",
    )
    return [a, _pack(a, arms, summary, csv, "objective", True, budget, "fig8"), b]


def claims_fig9(arms, summary, budget, csv) -> list[Claim]:
    seq = fig9_variants()[0]
    w, wo = _arm(arms, GLOBAL, seq), _arm(arms, GLOBAL, "none")
    bt = _budget_text(budget, "fig9") + (
        f"; both arms evaluate the same checkpoints (eq. 13 reward ignores the order), Sequence layer = {seq}"
    )
    rows = []
    for cid, metric, claim, paper, kind, higher in (
        ("9a", "return", "Similar return without movement cost", "the two methods perform similarly", "similar", True),
        (
            "9b",
            "objective",
            "Sequence Optimization raises the final return",
            "markedly higher overall return",
            "side",
            True,
        ),
        (
            "9c",
            "dis_cost",
            "Sequence Optimization cuts the total movement cost",
            "substantially shorter travel",
            "side",
            False,
        ),
        (
            "9d",
            "cost_per_task",
            "Sequence Optimization cuts the movement cost per executed task",
            "lower average movement cost per task",
            "side",
            False,
        ),
    ):
        c = Claim(cid, "Fig. 9", claim, paper, budget=bt)
        if w is None or wo is None:
            c.reason = "missing arm"
            rows.append(c)
            continue
        c.ours = (
            f"with {c.mean_pm(csv, summary, GLOBAL, seq, metric)} vs without "
            f"{c.mean_pm(csv, summary, GLOBAL, 'none', metric)}"
        )
        a_v, b_v = w.finals(metric), wo.finals(metric)
        if kind == "similar":
            # both arms evaluate the same checkpoints' allocation (the Sequence layer only orders
            # each robot's tasks): rewards − activation costs cannot differ, whatever the method does
            _, text, _ = stats.similar(a_v, b_v)
            c.verdict = stats.BY_CONSTRUCTION
            c.reason = (
                "both arms evaluate the same allocation (same checkpoints; the Sequence layer only orders "
                f"each robot's tasks), so the return without movement cost is equal by construction ({text})"
            )
        else:
            c.verdict, c.reason, _ = stats.compare_paired(a_v, b_v, higher_is_better=higher)
        rows.append(c)
    return rows


CLAIMS = {"fig6": claims_fig6, "fig7": claims_fig7, "fig8": claims_fig8, "fig9": claims_fig9}
