"""The paper's readings as named, trained variants (issue 21, deliverable 3): what the three-layer
policy scores on Env A (``paper-table2``) under each reading of what the paper leaves open, and
on a family where task type is tied to location (``paper-table2-tied``).

Every reading is a training run of the three-layer trainer (3 seeds) and a set of evaluation
decodes of its checkpoint:

- ``paper``: the base config as the repository runs it (one allocation round per episode, a
  fresh instance per episode, eq. 13, α fixed). Decodes: ``argmax`` (a named variant: argmax of
  π per task), ``sample`` (the paper's decode: one draw k ~ π per task, §4.1) and
  ``best-of-16`` (the greedy plan and 16 draws in both layers, the best by eq. 4).
- ``multi-round``: Env A through the simulator (``env = "dynamic"`` on paper-table2's
  instances: leftover tasks are re-allocated as robots come free, §3 "multiple allocations may
  occur"); TD critic. Decodes as above, per round (best-of-16 by the round's eq. 4).
- ``per-instance-s<i>``: trained on the evaluated scenario itself (every episode is held-out
  instance i, as the paper's training curves are per scenario); evaluated on that instance
  (its curve still shows the ten held-out instances: generalization beside it).
- ``strongest``: the strongest reading the text allows: multi-round, the eq.-4 R_i as the
  Global reward, positions in the Global tuples (§3's ⟨a_i, c_i, p_i, K_i⟩), SATM tokens that
  carry the robot each task went to, α tuned to a target entropy, sampled decode with
  best-of-16.
- ``tied`` / ``tied-strongest``: the paper's and the strongest reading trained and evaluated on
  ``paper-table2-tied`` (task type tied to location, :class:`mrta_opt.generate.paper.TiedOptions`).

References beside each row: the paper's 263.5, the set's optimum (``milp``, proven on every
instance here), and the two ceilings of allocations chosen without positions
(:mod:`paper.ceiling`: the eq.-13-optimal allocation ordered optimally, and the best
distance-blind allocation; on the tied family the latter's derivation does not hold, since
positions depend on the type, and it is left out).

``python -m paper readings train --budget full [--jobs N] [--only ARM,...]`` trains (resumable,
``<runs_dir>/readings/<arm>/seed<k>/``); ``python -m paper readings report --budget full -o
reports/paper`` evaluates the finished checkpoints into ``readings.csv`` / ``readings.md``; the
next ``python -m paper report`` puts its rows into ``table2.md`` and ``claims.md``.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from mrta_opt.errors import InputError
from mrta_opt.io import write_atomic
from paper import budget as B, runs as R, stats

EXPERIMENT = "readings"
FAMILY, TIED = "paper-table2", "paper-table2-tied"
PAPER_TOTAL = 263.5
PER_INSTANCE = (0, 1, 2)
#: Best-of-N's sample count in the named decodes.
N_SAMPLES = 16
#: The strongest reading's config fields (beside env = "dynamic").
STRONGEST = {
    "global_reward": "eq4",
    "use_position": True,
    "mixer_robot_tokens": True,
    "target_entropy": 0.3,
    "global_decode": "sample",
}
STATIC_DECODES = ("argmax", "sample", f"best-of-{N_SAMPLES}")
DYNAMIC_DECODES = STATIC_DECODES  # (per round: one draw k ~ π, or the best of the greedy plan and N draws)
#: The variant suffix of a per-instance run scored on the held-out instances instead of its own.
HELD_OUT = " (held-out)"
COLUMNS = ("arm", "variant", "family", "seed", "instances", "total", "return", "dis_cost", "optimum", "eval_s")


@dataclass(frozen=True)
class Reading:
    arm: str
    title: str
    env: str
    family: str
    changes: Mapping[str, Any] = field(default_factory=dict)
    #: the held-out instance (seed) a per-instance run trains and is scored on; None: seeds 0..9
    instance: int | None = None

    @property
    def decodes(self) -> tuple[str, ...]:
        return DYNAMIC_DECODES if self.env == "dynamic" else STATIC_DECODES


READINGS = (  # (the training queue's order)
    Reading("paper", "one round per episode, fresh instances, eq. 13, α fixed", "static", FAMILY),
    Reading(
        "strongest",
        "multi-round, eq.-4 R_i, positions, robot-carrying SATM tokens, tuned α, sampled best-of-16",
        "dynamic",
        FAMILY,
        STRONGEST,
    ),
    Reading("multi-round", "Env A through the simulator (leftover tasks re-allocated)", "dynamic", FAMILY),
    Reading("tied", "the paper's reading on the location-tied family", "static", TIED),
    *(
        Reading(
            f"per-instance-s{i}", f"trained on held-out instance {i} itself", "static", FAMILY, {"instance_seed": i}, i
        )
        for i in PER_INSTANCE
    ),
    Reading("tied-strongest", "the strongest reading on the location-tied family", "dynamic", TIED, STRONGEST),
)
BY_ARM = {r.arm: r for r in READINGS}


def runs(budget: B.Budget, arms: Sequence[str] | None = None) -> list[R.Run]:
    """The training runs of ``arms`` (default every reading), every budget seed."""

    def run(r: Reading, seed: int) -> R.Run:
        return R.make_run(
            budget,
            EXPERIMENT,
            r.arm,
            seed,
            env=r.env,
            family=r.family,
            changes=dict(r.changes),
            episodes=budget.episodes_of("table2-A"),
        )

    out = []
    for r in READINGS:
        if (arms is None or r.arm in arms) and r.instance is None:
            out += [run(r, seed) for seed in budget.seeds]
        elif r.arm == f"per-instance-s{PER_INSTANCE[0]}":  # seed-major: a seed is complete (pooled) sooner
            out += [
                run(BY_ARM[f"per-instance-s{i}"], seed)
                for seed in budget.seeds
                for i in PER_INSTANCE
                if arms is None or f"per-instance-s{i}" in arms
            ]
    return out


def parse_arms(text: str | None) -> tuple[str, ...] | None:
    if text is None:
        return None
    arms = tuple(x.strip() for x in text.split(",") if x.strip())
    bad = [a for a in arms if a not in BY_ARM]
    if bad or not arms:
        raise InputError("--only", f"unknown reading {bad[0] if bad else text!r} (known: {', '.join(BY_ARM)})")
    return arms


# ------------------------------------------------------------------ evaluation
def instances_of(r: Reading, budget: B.Budget) -> list[Any]:
    from paper import heldout

    sizes = budget.sizes.get(r.family)
    if r.instance is not None:
        return heldout.instances(r.family, r.instance + 1, sizes)[r.instance :]
    return heldout.instances(r.family, budget.eval_instances, sizes)


def _policy(checkpoint: Path, decode: str, dynamic: bool):
    from learned.three_layer.plugin import load_policy

    if decode == "argmax":
        return load_policy(checkpoint, decode="argmax")
    if decode == "sample":
        return load_policy(checkpoint, decode="sample")
    base = load_policy(checkpoint, decode="argmax")  # best-of-N: the argmax plan plus N draws from π
    if dynamic:
        p = copy.copy(base)  # (the loader caches the policy: never change it in place)
        p.round_samples = N_SAMPLES
        return p
    return base


def evaluate(r: Reading, checkpoint: Path, decode: str, insts: Sequence[Any]) -> dict[str, float]:
    """Means over ``insts`` of the total return (eq. 4), return and distance cost of one
    checkpoint under one decode (plans checked feasible; episodes re-scored by the simulator)."""
    from mrta_opt.dynamic.simulator import simulate
    from mrta_opt.evaluator import evaluate_indices

    dynamic = r.env == "dynamic"
    policy = _policy(checkpoint, decode, dynamic)
    rows = []
    for inst in insts:
        seed = int(inst.name.rsplit("-s", 1)[1])
        if dynamic:
            res = simulate(inst, policy, seed=seed)
            rows.append((res.return_, res.reward - res.activation_cost, res.distance_cost))
            continue
        mode = "sample" if decode.startswith("best-of-") else "greedy"
        plan = policy.plan(inst, mode=mode, n_samples=N_SAMPLES, seed=seed)
        ev = evaluate_indices(inst, plan.routes)
        if not ev.feasible:
            raise AssertionError(f"{r.arm} on {inst.name}: infeasible plan ({ev.violations[0].message})")
        rows.append((ev.objective, ev.reward - ev.activation_cost, ev.distance_cost))
    return {k: statistics.fmean(v[i] for v in rows) for i, k in enumerate(("total", "return", "dis_cost"))}


def optimum(insts: Sequence[Any], cache: Path, time_limit: float = 120.0) -> dict[str, float]:
    """``milp`` per instance (cached in ``cache``): name -> objective; a non-proven one is left out."""
    from mrta_opt.solvers.run import solve

    data = json.loads(cache.read_text()) if cache.is_file() else {}
    changed = False
    for inst in insts:
        if data.get(inst.name, {}).get("optimal"):
            continue
        sol, _ = solve("milp", inst, time_limit=time_limit, seed=0)
        data[inst.name] = {"objective": sol.objective, "optimal": bool(sol.optimal)}
        changed = True
    if changed:
        cache.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(cache, json.dumps(data, indent=1, sort_keys=True) + "\n")
    return {k: v["objective"] for k, v in data.items() if v["optimal"]}


def ceilings(insts: Sequence[Any], cache: Path, blind: bool) -> dict[str, dict[str, float]]:
    """Per instance the eq.-13-optimal allocation's eq. 4 score (HiGHS's tie-break, optimal
    order) and, with ``blind``, the best distance-blind allocation's (:mod:`paper.ceiling`);
    cached in ``cache``."""
    from paper import ceiling

    data = json.loads(cache.read_text()) if cache.is_file() else {}
    missing = [i for i in insts if i.name not in data or (blind and "blind" not in data[i.name])]
    if missing:
        p = ceiling.CeilingParams()
        lengths = ceiling.path_lengths_for(missing[0], p, max(ceiling.max_tasks(i) for i in missing)) if blind else None
        for inst in missing:
            ts = ceiling.task_sets(inst, p)
            row = {"eq13_neutral": ceiling.score(inst, ceiling.eq13_optimal_allocation(inst, p, ts).sets)}
            if blind:
                row["blind"] = ceiling.score(inst, ceiling.best_distance_blind_allocation(inst, lengths, p, ts).sets)
            data[inst.name] = row
        cache.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(cache, json.dumps(data, indent=1, sort_keys=True) + "\n")
    return data


def _finished(run: R.Run, runs_dir: str) -> Path | None:
    ckpt = run.out(runs_dir) / "checkpoint.pt"
    return ckpt if ckpt.is_file() and R.episodes_done(run.out(runs_dir)) >= run.episodes else None


def evaluate_all(budget: B.Budget, arms: Sequence[str] | None = None, echo=lambda s: None) -> list[dict[str, Any]]:
    """One row per (reading, decode, finished seed)."""
    rows = []
    for run in runs(budget, arms):
        ckpt = _finished(run, budget.runs_dir)
        if ckpt is None:
            echo(f"{run.key}: not finished, left out")
            continue
        r = BY_ARM[run.arm]
        sets = [("", instances_of(r, budget))]
        if r.instance is not None:  # beside its own instance, the other held-out ones (generalization)
            others = [i for i in instances_of(BY_ARM["paper"], budget) if not i.name.endswith(f"-s{r.instance}")]
            if others:
                sets.append((HELD_OUT, others))
        for suffix, insts in sets:
            opt = optimum(insts, Path(budget.runs_dir) / EXPERIMENT / f"optimum-{r.family}.json")
            for decode in r.decodes:
                t0 = time.perf_counter()
                m = evaluate(r, ckpt, decode, insts)
                vals = [opt[i.name] for i in insts if i.name in opt]
                rows.append(
                    {
                        "arm": run.arm,
                        "variant": decode + suffix,
                        "family": r.family,
                        "seed": run.seed,
                        "instances": len(insts),
                        **m,
                        "optimum": statistics.fmean(vals) if len(vals) == len(insts) else math.nan,
                        "eval_s": time.perf_counter() - t0,
                    }
                )
                echo(f"{run.key} {decode + suffix}: total {m['total']:.1f} ({rows[-1]['eval_s']:.0f} s)")
    return rows


def write_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    R.write_rows(path, COLUMNS, rows)


def read_csv(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    return [
        {k: (v if k in ("arm", "variant", "family") else float(v) if v != "" else math.nan) for k, v in r.items()}
        for r in R.read_rows(path)
    ]


# ------------------------------------------------------------------ summary, markdown, claims
def summary(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per (arm, variant): each seed's total (its mean over the instances) and its share of the
    optimum on the same instances; their means and sample stds. Per-instance arms are pooled as
    ``per-instance`` (a seed's value: its mean over the instances), only over the seeds every
    per-instance arm finished (a seed short of one would mix other instances and optima)."""
    groups: dict[tuple[str, str], dict[int, dict[str, tuple[float, float]]]] = {}
    for r in rows:
        arm = "per-instance" if r["arm"].startswith("per-instance-") else r["arm"]
        groups.setdefault((arm, r["variant"]), {}).setdefault(int(r["seed"]), {})[r["arm"]] = (r["total"], r["optimum"])
    out = []
    for (arm, variant), by_seed in groups.items():
        if arm == "per-instance":
            by_seed = {s: v for s, v in by_seed.items() if len(v) == len(PER_INSTANCE)}
            if not by_seed:
                continue
        totals = [statistics.fmean(t for t, _ in v.values()) for v in by_seed.values()]
        opts = [statistics.fmean(o for _, o in v.values()) for v in by_seed.values()]
        shares = [t / o if o and not math.isnan(o) else math.nan for t, o in zip(totals, opts)]
        mean, std, n = stats.mean_std(totals)
        opt = statistics.fmean(opts)
        out.append(
            {
                "arm": arm,
                "variant": variant,
                "seeds": n,
                "total_mean": mean,
                "total_std": std,
                "seed_totals": totals,
                "seed_shares": shares,
                "optimum": opt,
                "pct": 100.0 * mean / opt if opt else math.nan,
                "family": TIED if arm.startswith("tied") else FAMILY,
            }
        )
    order = {r.arm: i for i, r in enumerate(READINGS)}
    order["per-instance"] = order["per-instance-s0"]
    return sorted(out, key=lambda s: (order.get(s["arm"], 99), s["variant"]))


#: The paper's Table 2 figure as a share of our calibrated family's mean proven optimum
#: (paper-table2 seeds 0–9: 278.4): what a reading must reach on its own instances.
PAPER_SHARE = PAPER_TOTAL / 278.4


def verdict(
    shares: Sequence[float], target: float = PAPER_SHARE, margin: float = stats.EQUIVALENCE_MARGIN
) -> tuple[str, str]:
    """Does the reading reach the paper's score? Each seed's share of the optimum on its own
    instances is one value (the families' optima differ, so shares, not totals, are compared);
    non-inferiority with the equivalence margin: the 95 % t interval of their mean wholly at
    or above (1 − margin) × target: reproduced; wholly below it: refuted; else inconclusive;
    fewer than 2 seeds: not testable."""
    from mrta_opt.bench.spread import t975

    vals = stats.clean(shares)
    if len(vals) < 2:
        return stats.NOT_TESTABLE, f"{len(vals)} seed(s) finished"
    mean, std, n = stats.mean_std(vals)
    half = t975(n - 1) * std / math.sqrt(n)
    lo, hi, bar = mean - half, mean + half, (1 - margin) * target
    text = (
        f"95 % t interval over {n} seeds of the share of the optimum {100 * lo:.1f} … {100 * hi:.1f} % against "
        f"{100 * bar:.1f} % ({100 * (1 - margin):.0f} % of the paper's {100 * target:.1f} %)"
    )
    if lo >= bar:
        return stats.REPRODUCED, text
    if hi < bar:
        return stats.REFUTED, text
    return stats.INCONCLUSIVE, text


def markdown(out: Path) -> list[str]:
    """table2.md's section (and readings.md's body) from ``out/readings.csv`` ([] when absent)."""
    rows = read_csv(out / "readings.csv")
    if not rows:
        return []
    refs = _references(out)
    L = [
        "",
        "### The readings as trained variants (issue 21)",
        "",
        "Three-layer runs under each reading of what the paper leaves open (`paper/readings.py`), "
        f"{int(max(r['seed'] for r in rows)) + 1} training seeds each; total return (eq. 4) = each seed's mean over "
        "the held-out instances, then mean ± std over seeds. Optimum: `milp`, proven on every instance. Ceilings: "
        "allocations chosen without positions, ordered optimally (`paper/ceiling.py`).",
        "",
        "| reading | decode | family | seeds | total return | % of optimum | optimum | paper |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in summary(rows):
        L.append(
            f"| {s['arm']} | {s['variant']} | {s['family']} | {s['seeds']} | {s['total_mean']:.1f} ± "
            f"{s['total_std']:.1f} | {s['pct']:.1f} % | {s['optimum']:.1f} | {PAPER_TOTAL:g} |"
        )
    for fam, ref in refs.items():
        parts = [f"optimum {ref['optimum']:.1f}", f"eq.-13-optimal allocation {ref['eq13_neutral']:.1f}"]
        if "blind" in ref:
            parts.append(f"best distance-blind allocation {ref['blind']:.1f}")
        L.append(f"\nReferences on {fam} (the held-out instances, means): " + "; ".join(parts) + ".")
    L += [
        "",
        "Readings: "
        + "; ".join(f"**{r.arm}**: {r.title}" for r in READINGS if not r.arm.startswith("per-"))
        + f"; **per-instance**: trained on held-out instance i itself (i = {', '.join(map(str, PER_INSTANCE))}), "
        f"scored on it (rows '{HELD_OUT.strip()}': the same checkpoints on all the held-out instances).",
    ]
    return L


def _references(out: Path) -> dict[str, dict[str, float]]:
    p = out / "readings-references.json"
    return json.loads(p.read_text()) if p.is_file() else {}


def claim_rows(out: Path) -> list[dict[str, Any]]:
    """claims.md rows: per reading, with its best-of-16 decode (the paper's sampled decode, the
    best of the greedy plan and 16 draws kept), does it reach the paper's score (as a share of
    the optimum, :func:`verdict`) on its family?"""
    rows = read_csv(out / "readings.csv")
    if not rows:
        return []
    claims = []
    for s in summary(rows):
        if s["variant"] != f"best-of-{N_SAMPLES}":
            continue
        v, why = verdict(s["seed_shares"])
        claims.append(
            {
                "id": f"R.{s['arm']}",
                "figure": "Table 2",
                "experiment": "table2",
                "claim": f"Env A: three-layer reaches {PAPER_TOTAL:g} under the reading '{s['arm']}'",
                "paper": f"{PAPER_TOTAL:g} (Table 2, Env A)",
                "ours": f"{s['family']}: {s['total_mean']:.1f} ± {s['total_std']:.1f} over {s['seeds']} seeds, best-of-"
                f"{N_SAMPLES} ({s['pct']:.1f} % of the optimum {s['optimum']:.1f}; the paper: "
                f"{100 * PAPER_SHARE:.1f} %)",
                "verdict": v,
                "reason": why + " (readings.csv; paper/readings.py)",
                "budget": "1000 episodes per run (paper: 1000); readings.md",
            }
        )
    return claims


def report(budget: B.Budget, out: Path, arms: Sequence[str] | None = None, echo=lambda s: None) -> list[str]:
    rows = evaluate_all(budget, arms, echo)
    if arms is not None:  # keep the other readings' rows
        rows = [r for r in read_csv(out / "readings.csv") if r["arm"] not in arms] + rows
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "readings.csv", rows)
    refs = {}
    for fam in sorted({r["family"] for r in rows}):
        reading = next(r for r in READINGS if r.family == fam and r.instance is None)
        insts = instances_of(reading, budget)
        opt = optimum(insts, Path(budget.runs_dir) / EXPERIMENT / f"optimum-{fam}.json")
        ceil = ceilings(insts, Path(budget.runs_dir) / EXPERIMENT / f"ceilings-{fam}.json", blind=fam == FAMILY)
        ref = {
            "optimum": statistics.fmean(opt[i.name] for i in insts) if all(i.name in opt for i in insts) else math.nan,
            "eq13_neutral": statistics.fmean(ceil[i.name]["eq13_neutral"] for i in insts),
        }
        if fam == FAMILY:
            ref["blind"] = statistics.fmean(ceil[i.name]["blind"] for i in insts)
        refs[fam] = ref
    write_atomic(out / "readings-references.json", json.dumps(refs, indent=1, sort_keys=True) + "\n")
    body = markdown(out)
    write_atomic(out / "readings.md", "# The paper's readings, trained (issue 21)\n" + "\n".join(body) + "\n")
    return body


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m paper readings", description=__doc__.splitlines()[0])
    ap.add_argument("action", choices=("train", "report"))
    ap.add_argument("--budget", default="full", help=f"one of {', '.join(B.BUDGETS)}")
    ap.add_argument("-o", "--out", default=None, help="report folder (default: the budget's report_dir)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--only", default=None, help=f"comma-separated readings ({', '.join(BY_ARM)})")
    ap.add_argument("--runs", default=None, help="training runs folder (default: the budget's runs_dir)")
    args = ap.parse_args(argv)
    try:
        budget = B.get(args.budget)
        if args.runs:
            budget = budget.replace(runs_dir=args.runs)
        arms = parse_arms(args.only)
        if args.jobs < 1:
            raise InputError("--jobs", f"expected an integer >= 1, got {args.jobs}")
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    say = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    if args.action == "train":
        res = R.run_queue(
            runs(budget, arms),
            budget.runs_dir,
            jobs=args.jobs,
            log=Path(budget.runs_dir) / "readings-queue.log",
            echo=say,
        )
        failed = [k for k, v in res.items() if not v.get("ok")]
        if failed:
            say(f"error: {len(failed)} training runs failed: {', '.join(failed)}")
            return 1
        return 0
    out = Path(args.out if args.out is not None else budget.report_dir)
    report(budget, out, arms, say)
    print(f"{out}/readings.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
