"""What a report shows, per instance set: a ranking is only fair among solvers that ran the
same instances, so every ranking, gap, latency and spread is computed within one set (one
section each), with variant labels that are unique within it.

:func:`collect` reads the store once; the table builders return :class:`~mrta_opt.bench.tables.Table`
objects (raw numbers) that the report renders as Markdown, HTML, CSV and LaTeX.
"""

from __future__ import annotations

import json
import re
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from mrta_opt.bench.conditions import conditions_rows, package_versions
from mrta_opt.bench.gaps import (
    Reference,
    close,
    distance_gap_table,
    gap,
    gap_table,
    integrity_failures,
    published_distances,
    references,
    solver_order,
    solver_ranks,
    with_gaps,
)
from mrta_opt.bench.labels import label_of, variant_labels
from mrta_opt.bench.latency import anytime_targets, decision_points, latency_table, pareto_front
from mrta_opt.bench.record import RunRecord
from mrta_opt.bench.spread import seed_spread
from mrta_opt.bench.store import Store
from mrta_opt.bench.tables import Table
from mrta_opt.errors import InputError


@dataclass
class SetData:
    """One instance set's section."""

    name: str
    slug: str
    rows: list[RunRecord]  # static runs with gaps, ``label`` = variant label within the set
    episodes: list[RunRecord]  # dynamic runs (ok or not), labelled likewise
    order: list[str]  # static labels, best first by median gap
    gaps: list[dict[str, Any]]
    latency: list[dict[str, Any]]
    distance_gaps: list[dict[str, Any]]
    #: "dgap" where every instance of the set has a published distance (CVRPLIB), else "gap":
    #: what the set's figures plot.
    quality: str = "gap"
    base_of: dict[str, str] = field(default_factory=dict)  # label -> registered solver
    time_limit_of: dict[str, float] = field(default_factory=dict)
    #: (i, k): part i of the k groups of the set's instances that ran the same jobs
    part: tuple[int, int] = (1, 1)
    instances: list[str] = field(default_factory=list)

    @property
    def short(self) -> str:
        name = self.name or "instances without a set"
        return name if self.part[1] == 1 else f"{name} (part {self.part[0]} of {self.part[1]})"

    @property
    def instance_shas(self) -> set[str]:
        return {r.instance_sha256 for r in self.rows} | {r.instance_sha256 for r in self.episodes}

    @property
    def title(self) -> str:
        """Plain text (escape it for Markdown)."""
        head = f"Set {self.name}" if self.name else "Instances without a set"
        if self.part[1] == 1:
            return head
        shown = ", ".join(self.instances[:4]) + (
            f" and {len(self.instances) - 4} more" if len(self.instances) > 4 else ""
        )
        return f"{head}, part {self.part[0]} of {self.part[1]}: {shown}"


@dataclass
class ReportData:
    db: str
    runs: list[RunRecord]
    refs: dict[str, Reference]
    failures: list[str]
    sets: list[SetData]
    sweeps: list[dict[str, Any]]

    @property
    def rows(self) -> list[RunRecord]:
        return [r for s in self.sets for r in s.rows]

    @property
    def episodes(self) -> list[RunRecord]:
        return [r for s in self.sets for r in s.episodes]


def slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-") or "unnamed"


def _dgap(row: RunRecord, published: dict[str, tuple[float, float]]) -> float | None:
    """(distance − published) / published for a run serving what the published solution serves."""
    pub = published.get(row.instance_sha256)
    if pub is None or row.status != "ok" or not row.feasible or row.distance_cost is None:
        return None
    dist, reward = pub
    return (row.distance_cost - dist) / dist if close(row.reward, reward) else None


def _set_order(runs: Sequence[RunRecord]) -> list[str]:
    """Static sets first, smallest (median task count) first; then dynamic-only sets."""
    by: dict[str, list[RunRecord]] = defaultdict(list)
    for r in runs:
        by[r.instance_set].append(r)
    return sorted(
        by, key=lambda s: (all(r.kind == "dynamic" for r in by[s]), float(np.median([r.n for r in by[s]])), s)
    )


def instance_groups(runs: Sequence[RunRecord]) -> list[list[RunRecord]]:
    """The runs of one set split by the jobs their instance ran (solver, params, time limit;
    refusals and errors count as ran): a set whose larger instances ran heuristics at 1/5/30 s
    and whose smaller ones ran everything at 20 s is two comparisons, not one. Smallest first."""
    jobs: dict[str, set] = defaultdict(set)
    for r in runs:
        jobs[r.instance_sha256].add((r.kind, r.solver, json.dumps(r.params or {}, sort_keys=True), r.time_limit))
    groups: dict[frozenset, set] = defaultdict(set)
    for sha, key in jobs.items():
        groups[frozenset(key)].add(sha)
    parts = [[r for r in runs if r.instance_sha256 in shas] for shas in groups.values()]
    return sorted(parts, key=lambda rs: (float(np.median([r.n for r in rs])), min(r.instance_name for r in rs)))


def set_data(
    name: str,
    runs: Sequence[RunRecord],
    refs: dict[str, Reference],
    published: dict[str, tuple[float, float]],
    part: tuple[int, int] = (1, 1),
) -> SetData:
    rows = [r.with_(dgap=_dgap(r, published)) for r in variant_labels(with_gaps(runs, refs))]
    episodes = variant_labels(r for r in runs if r.kind == "dynamic")
    static_shas = {r.instance_sha256 for r in rows}
    quality = "dgap" if static_shas and static_shas <= set(published) else "gap"
    return SetData(
        name=name,
        slug=slug(name) + (f"-{part[0]}" if part[1] > 1 else ""),
        rows=rows,
        episodes=episodes,
        order=solver_order(rows),
        gaps=gap_table(rows),
        latency=latency_table(rows),
        distance_gaps=distance_gap_table(rows, published),
        quality=quality,
        base_of={r.label: r.solver for r in rows + episodes},
        time_limit_of={r.label: r.time_limit for r in rows + episodes},
        part=part,
        instances=sorted({r.instance_name for r in runs}),
    )


def collect(store: Store, *, bounds: bool = True, sets: Sequence[str] | None = None) -> ReportData:
    """Everything a report shows; ``sets`` limits it to runs on those instance sets (the
    references still use every stored run, so a best-known value is the best anywhere)."""
    all_runs = store.runs()
    runs = all_runs if not sets else [r for r in all_runs if r.instance_set in sets]
    if sets and not runs:
        raise InputError("--set", f"no runs on instance set(s) {', '.join(sets)} in {store.path}")
    refs = references(store, all_runs, bounds=bounds)
    shas = {r.instance_sha256 for r in runs}
    refs = {sha: ref for sha, ref in refs.items() if sha in shas}
    published = published_distances(store)
    by_set: dict[str, list[RunRecord]] = defaultdict(list)
    for r in runs:
        by_set[r.instance_set].append(r)
    sections = []
    for name in _set_order(runs):
        parts = instance_groups(by_set[name])
        sections += [set_data(name, rs, refs, published, (i, len(parts))) for i, rs in enumerate(parts, 1)]
    return ReportData(
        db=str(store.path),
        runs=runs,
        refs=refs,
        failures=integrity_failures(store, runs, refs),
        sets=sections,
        sweeps=store.sweeps(),
    )


# ---------------------------------------------------------------- tables
def _median(xs: Sequence[float]) -> float | None:
    return float(np.median(xs)) if len(xs) else None


def _p95(xs: Sequence[float]) -> float | None:
    return float(np.percentile(xs, 95)) if len(xs) else None


def _seeds(rows: Sequence[RunRecord], label: str) -> int:
    per: dict[tuple, set] = defaultdict(set)
    for r in rows:
        if r.label == label:
            per[r.instance_sha256].add(r.seed)
    return max((len(v) for v in per.values()), default=0)


def ranking_table(s: SetData) -> Table:
    """Solvers best first by median gap over the set's instances each took (then mean gap; tied
    solvers share a rank and the faster comes first); with several seeds, the mean gap over
    seeds and its 95 % t interval."""
    spread = seed_spread(s.rows, key=label_of)
    ranks = solver_ranks(s.rows)
    show_spread = bool(spread)
    head = ["rank", "solver", "time limit (s)", "median gap", "p95 gap"]
    kinds = ["int", "str", "num", "pct", "pct"]
    if show_spread:
        head += ["mean gap over seeds (95% CI)", "seeds"]
        kinds += ["ci", "int"]
    head += ["solved to ref.", "feasible runs", "refused", "errors", "infeasible", "median time (s)"]
    kinds += ["pct", "int", "int", "int", "int", "num"]
    out = []
    for label in s.order:
        rs = [r for r in s.rows if r.label == label]
        ran = [r for r in rs if r.status != "refused"]
        g = [r.gap for r in rs if r.gap is not None]
        times = [r.runtime for r in rs if r.status == "ok" and r.runtime is not None]
        row = [ranks[label], label, s.time_limit_of.get(label), _median(g), _p95(g)]
        if show_spread:
            sp = spread.get(label)
            row += [(sp[0], sp[1]) if sp else None, _seeds(s.rows, label)]
        row += [
            sum(x <= 1e-6 for x in g) / len(ran) if ran else None,
            len(g),
            len(rs) - len(ran),
            sum(r.status == "error" for r in rs),
            sum(r.status == "ok" and not r.feasible for r in rs),
            _median(times),
        ]
        out.append(tuple(row))
    return Table(
        f"{s.slug}-ranking",
        f"Ranking on {s.short}: best first, by median gap over the instances "
        "each solver took (then mean gap); tied solvers share a rank, the faster first",
        tuple(head),
        tuple(kinds),
        tuple(out),
    )


def gap_by_size_table(s: SetData) -> Table:
    rank = {x: i for i, x in enumerate(s.order)}
    spread = seed_spread(s.rows, key=lambda r: (label_of(r), r["n"]))
    head = ["solver", "n", "jobs", "median gap", "p95 gap"]
    kinds = ["str", "int", "int", "pct", "pct"]
    if spread:
        head += ["mean gap over seeds (95% CI)"]
        kinds += ["ci"]
    head += ["solved to ref.", "refused", "errors", "infeasible", "reference kinds"]
    kinds += ["pct", "int", "int", "int", "str"]
    out = []
    for e in sorted(s.gaps, key=lambda e: (e["n"], rank.get(e["solver"], 99))):
        row = [e["solver"], e["n"], e["jobs"], e["median_gap"], e["p95_gap"]]
        if spread:
            sp = spread.get((e["solver"], e["n"]))
            row.append((sp[0], sp[1]) if sp else None)
        row += [
            e["solved"],
            e["refused"],
            e["errors"],
            e["infeasible"],
            ", ".join(f"{k} {v}" for k, v in sorted(e["ref_kinds"].items())) or None,
        ]
        out.append(tuple(row))
    return Table(f"{s.slug}-gap-by-size", f"Gap by solver and size on {s.short}", tuple(head), tuple(kinds), tuple(out))


def latency_table_of(s: SetData) -> Table:
    rank = {x: i for i, x in enumerate(s.order)}
    head = (
        "solver",
        "n",
        "runs",
        "p50 (s)",
        "p95 (s)",
        "max (s)",
        "to 5% (s, median)",
        "reached 5%",
        "to 1% (s, median)",
        "reached 1%",
    )
    kinds = ("str", "int", "int", "num", "num", "num", "num", "pct", "num", "pct")
    rows = tuple(
        (
            e["solver"],
            e["n"],
            e["runs"],
            e["p50"],
            e["p95"],
            e["max"],
            e["ttt5_median"],
            e["ttt5_share"],
            e["ttt1_median"],
            e["ttt1_share"],
        )
        for e in sorted(s.latency, key=lambda e: (e["n"], rank.get(e["solver"], 99)))
    )
    return Table(f"{s.slug}-latency", f"Wall time per solve and time to target on {s.short}", head, kinds, rows)


def distance_gap_table_of(s: SetData) -> Table:
    rank = {x: i for i, x in enumerate(s.order)}
    head = (
        "instance",
        "solver",
        "published optimum",
        "median distance",
        "median distance gap",
        "runs",
        "runs not serving every task",
    )
    rows = tuple(
        (e["instance"], e["solver"], e["published"], e["median_distance"], e["median_gap"], e["runs"], e["partial"])
        for e in sorted(s.distance_gaps, key=lambda e: (e["instance"], rank.get(e["solver"], 99)))
    )
    return Table(
        f"{s.slug}-distance-gap",
        f"Distance gap to published optima on {s.short}: CVRPLIB; forced "
        "service, so the objective gap is diluted by the rewards",
        head,
        ("str", "str", "num6", "num6", "pct", "int", "int"),
        rows,
    )


def distance_ranking_table(s: SetData) -> Table:
    """Solvers by median distance gap over the runs that serve every task, with its spread."""
    spread = seed_spread(s.rows, key=label_of, value="dgap")
    per: dict[str, list[float]] = defaultdict(list)
    partial: Counter = Counter()
    for r in s.rows:
        if r.status == "ok" and r.feasible:
            if r.dgap is not None:
                per[r.label].append(r.dgap)
            else:
                partial[r.label] += 1
    labels = sorted(set(per) | set(partial), key=lambda x: (not per[x], _median(per[x]) or 0.0, x))
    head = ["rank", "solver", "median distance gap", "p95 distance gap"]
    kinds = ["int", "str", "pct", "pct"]
    if spread:
        head += ["mean over seeds (95% CI)"]
        kinds += ["ci"]
    head += ["runs", "runs not serving every task"]
    kinds += ["int", "int"]
    out = []
    for i, label in enumerate(labels, 1):
        row = [i, label, _median(per[label]), _p95(per[label])]
        if spread:
            sp = spread.get(label)
            row.append((sp[0], sp[1]) if sp else None)
        out.append(tuple(row + [len(per[label]), partial[label]]))
    return Table(
        f"{s.slug}-distance-ranking",
        f"Ranking by distance gap to the published optima on {s.short}",
        tuple(head),
        tuple(kinds),
        tuple(out),
    )


def episode_gap(r: RunRecord, refs: dict[str, Reference]) -> float | None:
    ref = refs.get(r.instance_sha256)
    if ref is None or ref.value is None or r.status != "ok" or not r.feasible:
        return None
    return gap(ref.value, r.objective)


def episode_round_latency(r: RunRecord) -> float | None:
    lat = (r.metrics or {}).get("round_latencies_s") or []
    return float(np.median(lat)) if lat else None


def episode_table(s: SetData, refs: dict[str, Reference]) -> Table:
    """Policies best first by median gap of their episodes' return to the static reference."""
    groups: dict[tuple[str, int], list[dict]] = defaultdict(list)
    for r in s.episodes:
        if r.status == "ok":
            groups[(label_of(r), r.n)].append(r)
    by_policy: dict[str, list[float]] = defaultdict(list)
    for r in s.episodes:
        g = episode_gap(r, refs)
        if g is not None:
            by_policy[label_of(r)].append(g)
    rank = {p: i for i, p in enumerate(sorted(by_policy, key=lambda p: (_median(by_policy[p]), p)))}
    spread = seed_spread([r.with_(gap=episode_gap(r, refs)) for r in s.episodes], key=label_of)
    head = ["policy", "n", "episodes", "mean return", "median gap to static ref.", "reference kinds"]
    kinds = ["str", "int", "int", "num", "pct", "str"]
    if spread:
        head += ["mean gap over seeds (95% CI)"]
        kinds += ["ci"]
    head += ["tasks done (mean)", "round latency p50 (s)", "p95 (s)", "max (s)"]
    kinds += ["num", "num", "num", "num"]
    out = []
    for (pol, n), rs in sorted(groups.items(), key=lambda kv: (kv[0][1], rank.get(kv[0][0], 99), kv[0][0])):
        lat = [x for r in rs for x in (r.metrics or {}).get("round_latencies_s", [])]
        done = [d for d in ((r.metrics or {}).get("tasks_completed") for r in rs) if d is not None]
        gaps, kinds_c = [], Counter()
        for r in rs:
            g = episode_gap(r, refs)
            if g is not None:
                gaps.append(g)
                kinds_c[refs[r.instance_sha256].kind] += 1
        row = [
            pol,
            n,
            len(rs),
            float(np.mean([r.objective for r in rs])),
            _median(gaps),
            ", ".join(f"{k} {v}" for k, v in sorted(kinds_c.items())) or None,
        ]
        if spread:
            sp = spread.get(pol)
            row.append((sp[0], sp[1]) if sp else None)
        row += [
            float(np.mean(done)) if done else None,
            float(np.percentile(lat, 50)) if lat else None,
            float(np.percentile(lat, 95)) if lat else None,
            max(lat) if lat else None,
        ]
        out.append(tuple(row))
    return Table(
        f"{s.slug}-episodes",
        f"Dynamic episodes on {s.short}: best first by median gap of the return to the static reference",
        tuple(head),
        tuple(kinds),
        tuple(out),
    )


def reference_table(data: ReportData, shas: set[str] | None = None) -> Table:
    """The reference of every instance (of ``shas`` only, when given)."""
    head = (
        "instance",
        "set",
        "n",
        "m",
        "reference",
        "value",
        "source",
        "upper bound",
        "bound source",
        "ref. gap to bound",
    )
    info = {r.instance_sha256: (r.instance_set, r.n, r.m) for r in data.runs}
    rows = []
    for ref in sorted(data.refs.values(), key=lambda r: (info.get(r.sha256, ("", 0, 0)), r.name)):
        if shas is not None and ref.sha256 not in shas:
            continue
        st, n, m = info.get(ref.sha256, ("?", None, None))
        bgap = gap(ref.bound, ref.value) if ref.bound is not None and ref.value is not None else None
        rows.append(
            (
                ref.name,
                st,
                n,
                m,
                ref.kind + (" (disagreement)" if ref.disagreement else ""),
                ref.value,
                ref.source,
                ref.bound,
                ref.bound_source or None,
                bgap,
            )
        )
    return Table(
        "references",
        "Reference per instance",
        head,
        ("str", "str", "int", "int", "str", "num6", "str", "num6", "str", "pct"),
        tuple(rows),
    )


def conditions_table(data: ReportData) -> Table:
    head, rows = conditions_rows(data.runs, data.sweeps, list(dict.fromkeys(s.name for s in data.sets)))
    return Table(
        "conditions", "Conditions the runs were made under", tuple(head), ("str", "str"), tuple(tuple(r) for r in rows)
    )


def packages_table(data: ReportData) -> Table:
    rows = tuple(package_versions(data.runs, data.sweeps).items())
    return Table(
        "packages",
        "Package versions (runs.versions and the sweeps' records)",
        ("package", "version"),
        ("str", "str"),
        rows,
    )


def quality_points(s: SetData, refs: dict[str, Reference]) -> tuple[list[dict[str, Any]], list[int], str, str]:
    """The quality-versus-latency points of a set: (points, Pareto front indices, gap label,
    time label). Static sets: a run's gap (distance gap on CVRPLIB) against its wall time;
    dynamic sets: an episode's gap to the static reference against its median round latency."""
    if s.rows:
        pts = decision_points(s.rows, value=s.quality)
        if s.quality == "gap":  # anytime solvers: also their median time to within 1 % of the reference
            to1 = anytime_targets(s.rows)
            pts = [
                {**p, "ttt1": to1[p["solver"]][0], "ttt1_share": to1[p["solver"]][1]} if p["solver"] in to1 else p
                for p in pts
            ]
        what = (
            "median distance gap to the published optimum (%)" if s.quality == "dgap" else "median gap to reference (%)"
        )
        when = "median wall time per solve (s, log scale)"
    else:
        eps = [{**r, "gap": episode_gap(r, refs), "round": episode_round_latency(r)} for r in s.episodes]
        pts = decision_points(eps, value="gap", time="round")
        what = "median gap of the return to the static reference (%)"
        when = "median decision time per allocation round (s, log scale)"
    # the front minimises time, the median gap and, where known, the tail (p95 gap)
    front = pareto_front(
        [
            (max(p["median_time"], 1e-5), p["median_gap"]) + ((p["p95_gap"],) if p.get("p95_gap") is not None else ())
            for p in pts
        ]
    )
    return pts, front, what, when


def quality_table(s: SetData, refs: dict[str, Reference]) -> Table:
    pts, front, what, when = quality_points(s, refs)
    on = set(front)
    rows = tuple(
        (
            p["solver"],
            p["median_time"],
            p["median_gap"],
            p.get("p95_gap"),
            p.get("ttt1"),
            p.get("ttt1_share"),
            p["runs"],
            "yes" if i in on else "no",
        )
        for i, p in sorted(enumerate(pts), key=lambda ip: (ip[1]["median_time"], ip[1]["median_gap"]))
    )
    return Table(
        f"{s.slug}-quality-latency",
        f"Quality against decision time on {s.short}: one point per "
        "solver; on the Pareto front when no other is both faster and better; for solvers that use "
        "their whole time limit, the median time to within 1 % of the reference",
        (
            "solver",
            when.replace(", log scale", ""),
            what.replace(" (%)", ""),
            what.replace(" (%)", "").replace("median", "p95"),
            "to 1% (s, median)",
            "reached 1%",
            "runs",
            "Pareto front",
        ),
        ("str", "num", "pct", "pct", "num", "pct", "int", "str"),
        rows,
    )
