"""Fig. 10 (§5.2): train on a source scenario, then on three targets — replaced tasks, replaced
robots, both — compare zero-shot (the source checkpoint evaluated on the target), few-shot
(the source checkpoint fine-tuned on the target; curve vs fine-tuning episodes) and training
from scratch on the target.

Source ``paper-static`` (Env A); targets ``paper-static-new-tasks`` (each task's demand and
position distribution changed: dominant demands 4–8 instead of 3–6, off-type up to 3, tasks
in 4 clusters), ``paper-static-new-robots`` (the robots' resources changed: balanced
generalists holding 0.75 of the demand instead of specialists holding 0.9) and
``paper-static-new-both`` (mrta_opt/generate/paper.py, ``ShiftOptions``). Env A rather than
Env B because an Env B episode costs several times an Env A one on this machine
(reports/paper/README.md gives the measured rates), and Fig. 10 needs 7 runs per seed; so the
robots' arrival frequency, which Env A does not have, is not changed.

Runs: ``fig10/source/seed<k>``, ``fig10/scratch-<target>/seed<k>``, ``fig10/finetune-<target>/seed<k>``
(warm-started from ``fig10/source/seed<k>``; its episode-0 curve point is the zero-shot value).
"""

from __future__ import annotations

import math
from pathlib import Path

from paper import report as P, runs as R, stats
from paper.budget import Budget
from paper.claims import Claim

SOURCE = "paper-static"
TARGETS = {"new-tasks": "paper-static-new-tasks", "new-robots": "paper-static-new-robots",
           "new-both": "paper-static-new-both"}
TITLES = {"new-tasks": "replaced tasks", "new-robots": "replaced robots", "new-both": "tasks and robots replaced"}


def runs(budget: Budget) -> list[R.Run]:
    out = [R.make_run(budget, "fig10", "source", s, family=SOURCE) for s in budget.seeds]
    for t, fam in TARGETS.items():
        out += [R.make_run(budget, "fig10", f"scratch-{t}", s, family=fam, zero_point=True) for s in budget.seeds]
    for t, fam in TARGETS.items():
        out += [R.make_run(budget, "fig10", f"finetune-{t}", s, family=fam, episodes=budget.finetune_episodes,
                           init=f"fig10/source/seed{s}", meta={"source": SOURCE}, zero_point=True)
                for s in budget.seeds]
    return out


def _zero_shot(finetune: P.Arm, name: str) -> P.Arm:
    z = P.Arm(name, finetune.runs, label=f"zero-shot ({name[len('zeroshot-'):]})")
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


def greedy_reference(budget: Budget) -> dict[str, dict[str, float]]:
    """The ``greedy`` solver on each target's held-out instances (the ones the curves are
    evaluated on): the bar a from-scratch reference must clear (stats.reference_ok)."""
    from paper import heldout
    from mrta_opt.solvers.run import solve

    out = {}
    for t, fam in TARGETS.items():
        sizes = budget.sizes.get(fam)
        vals = [solve("greedy", inst, time_limit=10.0, seed=0)[0].objective
                for inst in heldout.instances(fam, budget.eval_instances, (sizes[0], sizes[1]) if sizes else None)]
        m, sd, n = stats.mean_std(vals)
        out[t] = {"objective_mean": m, "objective_std": sd, "instances": n}
    return out


def report(budget: Budget, out: Path, tables: P.Tables | None = None) -> list[Claim]:
    d = out / "fig10"
    rs = runs(budget)
    by_arm: dict[str, list[R.Run]] = {}
    for r in rs:
        by_arm.setdefault(r.arm, []).append(r)
    arms = P.load_arms([P.Arm(a, lst) for a, lst in by_arm.items()], tables or budget.runs_dir)
    named = {a.name: a for a in arms}
    zeros = [_zero_shot(named[f"finetune-{t}"], f"zeroshot-{t}") for t in TARGETS]
    greedy = greedy_reference(budget)
    extra = [{"arm": f"greedy-{t}", "variant": "greedy", "label": f"greedy solver ({TITLES[t]}, "
              f"{g['instances']} held-out instances)", "seeds_with_data": 1, "seeds_done": 1, "episodes": 0,
              "target_episodes": 0, "objective_mean": g["objective_mean"], "objective_std": g["objective_std"]}
             for t, g in greedy.items()]
    summary = P.write_tables(d, arms + zeros, extra_summary=extra)
    csv = "fig10/summary.csv"
    _figure(d / "fig10", named, budget)
    claims: list[Claim] = []
    scratch_eps = budget.episodes_of("fig10")
    bt = (f"budget {budget.name}: source and from-scratch {scratch_eps} episodes, fine-tuning "
          f"{budget.finetune_episodes} (paper: 1000 and 200–300), {len(budget.seeds)} seeds; Env A")
    for i, t in enumerate(TARGETS):
        sc, ft, zs = named[f"scratch-{t}"], named[f"finetune-{t}"], zeros[i]
        c = Claim(f"10{'abc'[i]}", "Fig. 10", f"Zero-shot reaches ≈ 80 % of from-scratch ({TITLES[t]})",
                  "≈ 80 % of 1000-epoch from-scratch training", budget=bt)
        sm, _, sn = stats.mean_std(sc.finals("objective"))
        s0, _, _ = stats.mean_std(sc.at(0, "objective"))
        zm, _, zn = stats.mean_std(zs.finals("objective"))
        g = summary.get((f"greedy-{t}", "greedy"), {}).get("objective_mean")
        if sn and zn:
            share = zm / sm if sm else math.nan
            c.ours = (f"zero-shot {c.mean_pm(csv, summary, f'zeroshot-{t}', 'default', 'objective')}, from scratch "
                      f"{c.mean_pm(csv, summary, f'scratch-{t}', 'default', 'objective')} (untrained {s0:.1f}; "
                      f"greedy {c.cite(csv, f'greedy-{t}', 'greedy', 'objective_mean', float(g))}): "
                      f"share {100 * share:.0f} %")
            c.verdict, c.reason = stats.share_verdict(zs.finals("objective"), sc.finals("objective"), g)
        else:
            c.reason = "missing runs"
        claims.append(c)
    for i, t in enumerate(TARGETS):
        sc, ft = named[f"scratch-{t}"], named[f"finetune-{t}"]
        c = Claim(f"10{'def'[i]}", "Fig. 10", f"Few-shot fine-tuning matches from-scratch within 200–300 of 1000 "
                  f"epochs ({TITLES[t]})", "200 epochs (tasks or robots replaced), 300 (both)", budget=bt)
        sm, _, sn = stats.mean_std(sc.finals("objective"))
        if not sn or not ft.curves or not any(ft.curves.values()):
            c.reason = "missing runs"
            claims.append(c)
            continue
        g = summary.get((f"greedy-{t}", "greedy"), {}).get("objective_mean")
        ok, bar = stats.reference_ok(sc.finals("objective"), g)
        if not ok:
            c.ours = (f"from scratch {c.mean_pm(csv, summary, f'scratch-{t}', 'default', 'objective')}, greedy "
                      f"{c.cite(csv, f'greedy-{t}', 'greedy', 'objective_mean', float(g))}")
            c.verdict, c.reason = stats.REFERENCE_NOT_TRAINED, bar
            claims.append(c)
            continue
        hit = first_match(ft, sm)
        ref = c.mean_pm(csv, summary, f"scratch-{t}", "default", "objective")
        last = max(int(r["episode"]) for cv in ft.curves.values() for r in cv)
        if hit is None:
            c.ours = (f"fine-tuned {c.mean_pm(csv, summary, f'finetune-{t}', 'default', 'objective')} after "
                      f"{last} episodes, from scratch {ref}: not within budget")
            c.verdict, c.reason = stats.REFUTED, f"not reached within the {last} fine-tuning episodes run"
        else:
            ratio = hit / scratch_eps
            c.ours = (f"matches from scratch ({ref}) after {hit} fine-tuning episodes = {100 * ratio:.0f} % of the "
                      f"from-scratch {scratch_eps}")
            c.verdict = stats.REPRODUCED if ratio <= 0.3 else stats.INCONCLUSIVE
            c.reason = (f"{hit} episodes = {100 * ratio:.0f} % of from-scratch (rule: ≤ 30 % reproduced); {bar}"
                        + ("; zero-shot already matches" if hit == 0 else ""))
        claims.append(c)
    return claims


def _figure(path: Path, named: dict[str, P.Arm], budget: Budget) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, len(TARGETS), figsize=(4.4 * len(TARGETS), 3.5), squeeze=False)
    for ax, t in zip(axes[0], TARGETS):
        for name, label in ((f"scratch-{t}", "from scratch"), (f"finetune-{t}", "few-shot (fine-tuned source)")):
            a = named[name]
            eps = sorted({int(r["episode"]) for c in a.curves.values() for r in c})
            if not eps:
                continue
            ms = np.array([stats.mean_std(a.at(e, "objective"))[0] for e in eps])
            ss = np.array([stats.mean_std(a.at(e, "objective"))[1] for e in eps])
            line, = ax.plot(eps, ms, marker="o", ms=3, label=label)
            ax.fill_between(eps, ms - ss, ms + ss, alpha=0.2, color=line.get_color())
        z = stats.mean_std(named[f"finetune-{t}"].at(0, "objective"))[0]
        if not math.isnan(z):
            ax.axhline(z, ls="--", color="k", lw=1, label="zero-shot (source checkpoint)")
        ax.set_title(TITLES[t], fontsize=10)
        ax.set_xlabel("training episodes on the target")
        ax.set_ylabel("final return (eq. 4)")
        ax.grid(alpha=0.3)
    fig.suptitle(f"Fig. 10: generalization from {SOURCE} (budget {budget.name}, {len(budget.seeds)} seeds)",
                 fontsize=10)
    P.save_figure(fig, path, P.legend_below(fig, axes[0]))
