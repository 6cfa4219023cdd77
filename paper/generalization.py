"""Fig. 10 (§5.2): train on a source scenario, then on three targets — replaced tasks, replaced
robots, both — compare zero-shot (the source checkpoint evaluated on the target), few-shot
(the source checkpoint fine-tuned on the target; curve vs fine-tuning episodes) and training
from scratch on the target.

Two experiments of the same shape (:data:`SPECS`):

- ``fig10`` (Env A): source ``paper-static``; targets ``paper-static-new-tasks`` (each task's
  demand and position distribution changed: dominant demands 4–8 instead of 3–6, off-type up
  to 3, tasks in 4 clusters), ``paper-static-new-robots`` (the robots' resources changed:
  balanced generalists holding 0.75 of the demand instead of specialists holding 0.9) and
  ``paper-static-new-both`` (mrta_opt/generate/paper.py, ``ShiftOptions``). Env A has no
  arrivals, so the robots' appearance frequency is not changed there.
- ``fig10-B`` (Env B, as the paper runs it): source ``paper-dynamic``; targets
  ``paper-dynamic-new-tasks``, ``paper-dynamic-new-robots`` (the same resource change, and the
  robots' appearance frequency doubled: a group every 15 time units instead of 30) and
  ``paper-dynamic-new-both`` (``DynamicShiftOptions``). Its reference bar is the
  ``rolling:greedy`` policy's episodes on the same held-out instances.

Runs: ``<experiment>/source/seed<k>``, ``<experiment>/scratch-<target>/seed<k>``,
``<experiment>/finetune-<target>/seed<k>`` (warm-started from ``<experiment>/source/seed<k>``; its
episode-0 curve point is the zero-shot value).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from paper import report as P, runs as R, stats
from paper.budget import Budget
from paper.claims import Claim


@dataclass(frozen=True)
class Spec:
    experiment: str
    env: str
    source: str
    targets: dict[str, str]
    #: claim ids: f"{prefix}{letter}" (fig10: 10a–10f, fig10-B: 10Ba–10Bf)
    prefix: str
    #: the reference a from-scratch run must clear: a static solver or a simulator policy
    reference: str


SPECS = {
    "fig10": Spec(
        "fig10",
        "static",
        "paper-static",
        {
            "new-tasks": "paper-static-new-tasks",
            "new-robots": "paper-static-new-robots",
            "new-both": "paper-static-new-both",
        },
        "10",
        "greedy",
    ),
    "fig10-B": Spec(
        "fig10-B",
        "dynamic",
        "paper-dynamic",
        {
            "new-tasks": "paper-dynamic-new-tasks",
            "new-robots": "paper-dynamic-new-robots",
            "new-both": "paper-dynamic-new-both",
        },
        "10B",
        "rolling:greedy",
    ),
}
SOURCE = SPECS["fig10"].source
TARGETS = SPECS["fig10"].targets
TITLES = {"new-tasks": "replaced tasks", "new-robots": "replaced robots", "new-both": "tasks and robots replaced"}


def runs(budget: Budget, experiment: str = "fig10") -> list[R.Run]:
    sp = SPECS[experiment]
    e = sp.experiment
    out = [R.make_run(budget, e, "source", s, env=sp.env, family=sp.source) for s in budget.seeds]
    for t, fam in sp.targets.items():
        out += [R.make_run(budget, e, f"scratch-{t}", s, env=sp.env, family=fam, zero_point=True) for s in budget.seeds]
    for t, fam in sp.targets.items():
        out += [
            R.make_run(
                budget,
                e,
                f"finetune-{t}",
                s,
                env=sp.env,
                family=fam,
                episodes=budget.finetune_episodes,
                init=f"{e}/source/seed{s}",
                meta={"source": sp.source},
                zero_point=True,
            )
            for s in budget.seeds
        ]
    return out


def _zero_shot(finetune: P.Arm, name: str) -> P.Arm:
    z = P.Arm(name, finetune.runs, label=f"zero-shot ({name[len('zeroshot-') :]})")
    for seed, c in finetune.curves.items():
        z.curves[seed] = [r for r in c if int(r["episode"]) == 0]
        z.status[seed] = "done" if z.curves[seed] else "missing"
    return z


def first_match(arm: P.Arm, target: float) -> int | None:
    """First curve episode at which the mean over seeds reaches ``target`` (0: the zero-shot
    point already does)."""
    eps = sorted({int(r["episode"]) for c in arm.curves.values() for r in c})
    for e in eps:
        m, _, n = stats.mean_std(arm.at(e, "objective"))
        if n and m >= target:
            return e
    return None


def greedy_reference(budget: Budget, experiment: str = "fig10") -> dict[str, dict[str, float]]:
    """The reference on each target's held-out instances (the ones the curves are evaluated
    on): the ``greedy`` solver (Env A) or ``rolling:greedy`` episodes (Env B); the bar a
    from-scratch reference must clear (stats.reference_ok)."""
    from paper import heldout

    sp = SPECS[experiment]
    count = budget.eval_instances_dynamic if sp.env == "dynamic" else budget.eval_instances
    out = {}
    for t, fam in sp.targets.items():
        sizes = budget.sizes.get(fam)
        insts = heldout.instances(fam, count, (sizes[0], sizes[1]) if sizes else None)
        if sp.env == "dynamic":
            from mrta_opt.dynamic import registry
            from mrta_opt.dynamic.simulator import simulate

            vals = [
                simulate(inst, registry.make_policy(sp.reference, time_limit=1.0), seed=i).return_
                for i, inst in enumerate(insts)
            ]
        else:
            from mrta_opt.solvers.run import solve

            vals = [solve(sp.reference, inst, time_limit=10.0, seed=0)[0].objective for inst in insts]
        m, sd, n = stats.mean_std(vals)
        out[t] = {"objective_mean": m, "objective_std": sd, "instances": n}
    return out


def report(budget: Budget, out: Path, tables: P.Tables | None = None, experiment: str = "fig10") -> list[Claim]:
    sp = SPECS[experiment]
    d = out / experiment
    rs = runs(budget, experiment)
    by_arm: dict[str, list[R.Run]] = {}
    for r in rs:
        by_arm.setdefault(r.arm, []).append(r)
    arms = P.load_arms([P.Arm(a, lst) for a, lst in by_arm.items()], tables or budget.runs_dir)
    named = {a.name: a for a in arms}
    zeros = [_zero_shot(named[f"finetune-{t}"], f"zeroshot-{t}") for t in sp.targets]
    greedy = greedy_reference(budget, experiment)
    ref_label = "greedy solver" if sp.env == "static" else f"{sp.reference} policy"
    extra = [
        {
            "arm": f"greedy-{t}",
            "variant": "greedy",
            "label": f"{ref_label} ({TITLES[t]}, {g['instances']} held-out instances)",
            "seeds_with_data": 1,
            "seeds_done": 1,
            "episodes": 0,
            "target_episodes": 0,
            "objective_mean": g["objective_mean"],
            "objective_std": g["objective_std"],
        }
        for t, g in greedy.items()
    ]
    summary = P.write_tables(d, arms + zeros, extra_summary=extra)
    csv = f"{experiment}/summary.csv"
    _figure(d / experiment, named, budget, sp)
    claims: list[Claim] = []
    scratch_eps = budget.episodes_of(experiment)
    bt = (
        f"budget {budget.name}: source and from-scratch {scratch_eps} episodes, fine-tuning "
        f"{budget.finetune_episodes} (paper: 1000 and 200–300), {len(budget.seeds)} seeds; "
        f"Env {'B' if sp.env == 'dynamic' else 'A'}"
    )
    env_title = " in Env B" if sp.env == "dynamic" else ""
    for i, t in enumerate(sp.targets):
        sc, ft, zs = named[f"scratch-{t}"], named[f"finetune-{t}"], zeros[i]
        c = Claim(
            f"{sp.prefix}{'abc'[i]}",
            "Fig. 10",
            f"Zero-shot reaches ≈ 80 % of from-scratch ({TITLES[t]}{env_title})",
            "≈ 80 % of 1000-epoch from-scratch training",
            budget=bt,
        )
        sm, _, sn = stats.mean_std(sc.finals("objective"))
        s0, _, _ = stats.mean_std(sc.at(0, "objective"))
        zm, _, zn = stats.mean_std(zs.finals("objective"))
        g = summary.get((f"greedy-{t}", "greedy"), {}).get("objective_mean")
        if sn and zn:
            share = zm / sm if sm else math.nan
            c.ours = (
                f"zero-shot {c.mean_pm(csv, summary, f'zeroshot-{t}', 'default', 'objective')}, from scratch "
                f"{c.mean_pm(csv, summary, f'scratch-{t}', 'default', 'objective')} (untrained {s0:.1f}; "
                f"{sp.reference} {c.cite(csv, f'greedy-{t}', 'greedy', 'objective_mean', float(g))}): "
                f"share {100 * share:.0f} %"
            )
            c.verdict, c.reason = stats.share_verdict(zs.finals("objective"), sc.finals("objective"), g)
        else:
            c.reason = "missing runs"
        claims.append(c)
    for i, t in enumerate(sp.targets):
        sc, ft = named[f"scratch-{t}"], named[f"finetune-{t}"]
        c = Claim(
            f"{sp.prefix}{'def'[i]}",
            "Fig. 10",
            f"Few-shot fine-tuning matches from-scratch within 200–300 of 1000 epochs ({TITLES[t]}{env_title})",
            "200 epochs (tasks or robots replaced), 300 (both)",
            budget=bt,
        )
        sm, _, sn = stats.mean_std(sc.finals("objective"))
        if not sn or not ft.curves or not any(ft.curves.values()):
            c.reason = "missing runs"
            claims.append(c)
            continue
        g = summary.get((f"greedy-{t}", "greedy"), {}).get("objective_mean")
        ok, bar = stats.reference_ok(sc.finals("objective"), g)
        if not ok:
            c.ours = (
                f"from scratch {c.mean_pm(csv, summary, f'scratch-{t}', 'default', 'objective')}, {sp.reference} "
                f"{c.cite(csv, f'greedy-{t}', 'greedy', 'objective_mean', float(g))}"
            )
            c.verdict, c.reason = stats.REFERENCE_NOT_TRAINED, bar
            claims.append(c)
            continue
        hit = first_match(ft, sm)
        ref = c.mean_pm(csv, summary, f"scratch-{t}", "default", "objective")
        last = max(int(r["episode"]) for cv in ft.curves.values() for r in cv)
        if hit is None:
            c.ours = (
                f"fine-tuned {c.mean_pm(csv, summary, f'finetune-{t}', 'default', 'objective')} after "
                f"{last} episodes, from scratch {ref}: not within budget"
            )
            c.verdict, c.reason = stats.REFUTED, f"not reached within the {last} fine-tuning episodes run"
        else:
            ratio = hit / scratch_eps
            c.ours = (
                f"matches from scratch ({ref}) after {hit} fine-tuning episodes = {100 * ratio:.0f} % of the "
                f"from-scratch {scratch_eps}"
            )
            c.verdict = stats.REPRODUCED if ratio <= 0.3 else stats.INCONCLUSIVE
            c.reason = f"{hit} episodes = {100 * ratio:.0f} % of from-scratch (rule: ≤ 30 % reproduced); {bar}" + (
                "; zero-shot already matches" if hit == 0 else ""
            )
        claims.append(c)
    return claims


def _figure(path: Path, named: dict[str, P.Arm], budget: Budget, sp: Spec) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, len(sp.targets), figsize=(4.4 * len(sp.targets), 3.5), squeeze=False)
    for ax, t in zip(axes[0], sp.targets):
        for name, label in ((f"scratch-{t}", "from scratch"), (f"finetune-{t}", "few-shot (fine-tuned source)")):
            a = named[name]
            eps = sorted({int(r["episode"]) for c in a.curves.values() for r in c})
            if not eps:
                continue
            ms = np.array([stats.mean_std(a.at(e, "objective"))[0] for e in eps])
            ss = np.array([stats.mean_std(a.at(e, "objective"))[1] for e in eps])
            (line,) = ax.plot(eps, ms, marker="o", ms=3, label=label)
            ax.fill_between(eps, ms - ss, ms + ss, alpha=0.2, color=line.get_color())
        z = stats.mean_std(named[f"finetune-{t}"].at(0, "objective"))[0]
        if not math.isnan(z):
            ax.axhline(z, ls="--", color="k", lw=1, label="zero-shot (source checkpoint)")
        ax.set_title(TITLES[t], fontsize=10)
        ax.set_xlabel("training episodes on the target")
        ax.set_ylabel("final return (eq. 4)")
        ax.grid(alpha=0.3)
    fig.suptitle(
        f"Fig. 10: generalization from {sp.source} (Env {'B' if sp.env == 'dynamic' else 'A'}, budget "
        f"{budget.name}, {len(budget.seeds)} seeds)",
        fontsize=10,
    )
    P.save_figure(fig, path, P.legend_below(fig, axes[0]))
