"""References, optimality gaps and integrity checks over a results store.

Reference per instance (DESIGN.md "Gaps and latency"), first that applies:
``certified``  both exact solvers (milp and cpsat) proved an optimum and agree;
``proven``     some solver proved an optimum (only one exact solver ran or proved, or brute force);
``colgen bound`` no proof: the column-generation upper bound (the LP over ng-routes of
               :func:`mrta_opt.solvers.colgen.cg.colgen_bound`, or its Lagrangian bound when
               stopped at ``colgen_limit_s``; a solver's proven bound instead when tighter),
               computed once per instance and cached in the store's ``bounds`` table under
               ``sha256 + ":colgen"``. A gap to it is an upper bound on the true gap. For a
               dynamic scenario it bounds the static relaxation, hence every episode's return
               (:mod:`mrta_opt.dynamic.bound`); on a dynamic scenario with a horizon that only
               episodes ran on, the time-aware one (``colgen-timed``: the same column generation
               with arrivals, releases, speed, horizon and the active-robot limit put back,
               :mod:`mrta_opt.solvers.colgen.timing`; cached under ``sha256 + ":colgen-timed"``)
               when it is smaller: it bounds episodes, not static plans. Instances left when
               ``colgen_budget_s`` is spent
               keep the next kind (and get it on the next report: the cache persists);
``best-known`` the best feasible objective over all stored runs and ``best_known.json``;
``bound``      the tightest upper bound: a solver's proven bound or the relaxation bound
               (:func:`mrta_opt.solvers.bound.upper_bound`, computed once and cached);
``none``       nothing to compare with.
Gap = (reference − value) / |reference|; every gap says which reference kind it used.
"""

from __future__ import annotations

import math
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from mrta_opt.bench.labels import label_of
from mrta_opt.bench.record import RunRecord
from mrta_opt.bench.store import Store
from mrta_opt.budget import MaxRuntime
from mrta_opt.io import read_json
from mrta_opt.tolerances import REL_TOL, close, exceeds, gap  # noqa: F401 (the one definition; sections uses them from here)

EXACT_SOLVERS = ("milp", "cpsat")
REFERENCE_KINDS = ("certified", "proven", "colgen bound", "best-known", "bound", "none")
#: Key suffix of cached column-generation bounds in the ``bounds`` table.
COLGEN_KEY = ":colgen"
#: ... and of the time-aware (episode) column-generation bounds.
COLGEN_TIMED_KEY = ":colgen-timed"


@dataclass(frozen=True)
class Reference:
    sha256: str
    name: str
    kind: str
    value: float | None
    source: str
    #: Tightest known upper bound for a best-known/bound reference (it bounds the true gap).
    bound: float | None = None
    disagreement: str | None = None
    bound_source: str = ""


def _best_known_file(path: str) -> dict[str, Any]:
    """``best_known.json`` next to an instance file, {} when there is none."""
    f = Path(path).parent / "best_known.json" if path else None
    if f is None or not f.is_file():
        return {}
    data = read_json(f)
    return data if isinstance(data, dict) else {}


def _feasible_static(runs: Iterable[RunRecord]) -> list[RunRecord]:
    return [r for r in runs if r.kind == "static" and r.status == "ok" and r.feasible]


def references(
    store: Store,
    runs: Sequence[Mapping[str, Any]] | None = None,
    *,
    bounds: bool = True,
    bound_budget_s: float = 60.0,
    colgen_budget_s: float = 900.0,
    colgen_limit_s: float = 120.0,
) -> dict[str, Reference]:
    """The reference for every instance in the store. ``bounds``: compute (and cache) the
    relaxation bound (within ``bound_budget_s`` in all) and the column-generation bound
    (``colgen_limit_s`` per instance, ``colgen_budget_s`` in all) for instances without a
    proven optimum; cached ones are used either way."""
    runs = store.runs() if runs is None else [RunRecord.of(r) for r in runs]
    by_inst: dict[str, list[RunRecord]] = defaultdict(list)
    for r in _feasible_static(runs):
        by_inst[r.instance_sha256].append(r)
    # the time-aware bound is a reference only where every run is an episode
    episodes_only = {r.instance_sha256 for r in runs if r.kind == "dynamic"} - {
        r.instance_sha256 for r in runs if r.kind != "dynamic"
    }
    files: dict[str, dict] = {}
    out: dict[str, Reference] = {}
    bound_budget = MaxRuntime(bound_budget_s, where="bound_budget_s", empty_ok=True)
    colgen_budget = MaxRuntime(colgen_budget_s, where="colgen_budget_s", empty_ok=True)
    for sha, info in store.instance_rows().items():
        rs = by_inst.get(sha, [])
        proofs = [r for r in rs if r.optimal]
        disagreement = _disagreement(proofs)
        exact = {s: [r for r in proofs if r.solver == s] for s in EXACT_SOLVERS}
        ref: Reference | None = None
        if disagreement is None and proofs:
            best = max(proofs, key=lambda r: r.objective)
            kind = "certified" if all(exact.values()) else "proven"
            src = "+".join(sorted({r.solver for r in proofs}))
            ref = Reference(sha, info["name"], kind, best.objective, f"optimum proved by {src}")
        if ref is None:
            folder = str(Path(info["path"]).parent)
            if folder not in files:
                files[folder] = _best_known_file(info["path"])
            entry = files[folder].get(info["name"])
            cands = [(r.objective, f"run {r.solver} seed {r.seed}") for r in rs]
            if isinstance(entry, dict) and isinstance(entry.get("objective"), (int, float)):
                # first, so that a run only matching the published value does not hide its source
                cands.insert(0, (float(entry["objective"]), f"best_known.json ({entry.get('source', '?')})"))
            if cands:
                top = max(c[0] for c in cands)
                value, src = next(c for c in cands if close(c[0], top))
                value = top
                published = (
                    isinstance(entry, dict)
                    and "optimum" in str(entry.get("source", "")).lower()
                    and close(float(entry["objective"]), top)
                )
                # a published optimum (CVRPLIB) is a proof from the literature: it outranks any bound
                kind = "proven" if published else "best-known"
                ref = Reference(sha, info["name"], kind, value, src, disagreement=disagreement)
        bound, bound_src = None, ""
        if ref is None or ref.kind == "best-known":
            # the tightest upper bound known: solvers' own proven bounds, the relaxation bound
            cands = [(r.bound, f"bound proved by {r.solver}") for r in rs if r.bound is not None]
            if bounds:
                rb = cached_bound(store, sha, allow_compute=not bound_budget.expired())
                if rb is not None:
                    cands.append((rb, "relaxation upper bound"))
            if cands:
                bound, bound_src = min(cands, key=lambda c: c[0])
        if ref is None or ref.kind == "best-known":
            timed = None
            if sha in episodes_only:  # first: its LP is at most the static one's
                left = colgen_budget.remaining()
                timed = cached_colgen_bound(
                    store, sha, allow_compute=bounds and left > 0, time_limit=min(colgen_limit_s, left), timed=True
                )
            left = colgen_budget.remaining()
            # the static one is computed only without a time-aware bound (a cached one is used either way)
            cg = cached_colgen_bound(
                store, sha, allow_compute=bounds and left > 0 and timed is None, time_limit=min(colgen_limit_s, left)
            )
            if cg is None or (timed is not None and timed[0] < cg[0]):
                cg = timed
            if cg is not None:
                value, how = cg
                src = f"column-generation bound ({how})"
                if bound is not None and bound < value:
                    value, src = bound, f"{bound_src} (below the column-generation bound {cg[0]:.6g})"
                if ref is not None and close(ref.value, value):
                    # the best known plan reaches the bound: it is optimal, and the bound proves it
                    ref = Reference(
                        sha,
                        info["name"],
                        "proven",
                        ref.value,
                        f"{ref.source}, matching the {src}",
                        disagreement=disagreement,
                    )
                else:
                    if ref is not None:
                        src += f"; best known {ref.value:.6g} ({ref.source})"
                    ref = Reference(sha, info["name"], "colgen bound", value, src, disagreement=disagreement)
                if bound is None or value < bound:
                    bound, bound_src = value, "column-generation bound"
        if ref is None:
            ref = (
                Reference(sha, info["name"], "bound", bound, bound_src)
                if bound is not None
                else Reference(sha, info["name"], "none", None, "no feasible run")
            )
        out[sha] = Reference(ref.sha256, ref.name, ref.kind, ref.value, ref.source, bound, ref.disagreement, bound_src)
    return out


def _disagreement(proofs: Sequence[RunRecord]) -> str | None:
    if not proofs:
        return None
    hi = max(proofs, key=lambda r: r.objective)
    lo = min(proofs, key=lambda r: r.objective)
    if close(hi.objective, lo.objective):
        return None
    return f"proven optima disagree: {hi.solver} {hi.objective:.9g} vs {lo.solver} {lo.objective:.9g}"


def cached_bound(store: Store, sha256: str, *, allow_compute: bool = True) -> float | None:
    """The relaxation upper bound from the ``bounds`` table, computing it on first use."""
    row = store.bound(sha256)
    if row is not None:
        return row["value"]
    if not allow_compute:
        return None
    try:
        from mrta_opt.solvers.bound import upper_bound
    except ImportError:  # the bound module is optional; without it there is simply no bound
        return None
    t0 = time.perf_counter()
    try:
        value = upper_bound(store.instance(sha256))
        value = float(getattr(value, "value", value))
        store.put_bound(sha256, value if math.isfinite(value) else None, "relaxation", time.perf_counter() - t0)
        return value if math.isfinite(value) else None
    except Exception as exc:  # a failing bound must not stop the report; it is recorded instead
        store.put_bound(sha256, None, "relaxation", time.perf_counter() - t0, f"{type(exc).__name__}: {exc}")
        return None


def cached_colgen_bound(
    store: Store, sha256: str, *, allow_compute: bool = True, time_limit: float = 60.0, timed: bool = False
) -> tuple[float, str] | None:
    """(value, how) of the column-generation bound from the ``bounds`` table (key
    ``sha256 + COLGEN_KEY``), computing it on first use within ``time_limit`` seconds (again
    when it was stopped at a limit this call exceeds by half). A run that finished no exact
    pricing has no bound to offer (None, recorded). ``timed``: the time-aware episode bound
    instead (key ``sha256 + COLGEN_TIMED_KEY``; None for an instance without a horizon, and
    for one below an online-auction episode's return, which would be wrong)."""
    from mrta_opt.solvers.colgen.cg import colgen_bound

    key = sha256 + (COLGEN_TIMED_KEY if timed else COLGEN_KEY)
    row = store.bound(key)
    if row is not None and row["method"] == "colgen-stopped" and allow_compute and time_limit > 1.5 * row["runtime"]:
        row = None  # stopped at a shorter limit than this call allows: try again
    if row is not None:
        if row["value"] is None:
            return None
        state = "LP optimum" if row["method"] == "colgen" else "Lagrangian bound, column generation stopped"
        return float(row["value"]), ("time-aware, " if timed else "") + f"{state}, {row['runtime']:.0f} s"
    if not allow_compute or time_limit <= 0:
        return None
    t0 = time.perf_counter()
    try:
        inst = store.instance(sha256)
        if timed and inst.horizon is None:  # time restricts nothing: the static bound is the one
            store.put_bound(key, None, "colgen", 0.0, "no horizon")
            return None
        b = colgen_bound(inst, time_limit=time_limit, timed=timed)
        if timed:
            from mrta_opt.dynamic.bound import episode_value

            floor = episode_value(inst)
            if exceeds(floor, b.value):
                store.put_bound(
                    key,
                    None,
                    "colgen",
                    time.perf_counter() - t0,
                    f"below an online-auction episode's return {floor:.9g}: {b.value:.9g}",
                )
                return None
    except Exception as exc:  # a failing bound must not stop the report; it is recorded instead
        store.put_bound(key, None, "colgen", time.perf_counter() - t0, f"{type(exc).__name__}: {exc}")
        return None
    if not b.converged and b.exact_rounds == 0:  # no Lagrangian bound yet: only the trivial one
        store.put_bound(key, None, "colgen-stopped", b.seconds, f"no exact pricing finished within {time_limit:g} s")
        return None
    store.put_bound(key, b.value, "colgen" if b.converged else "colgen-stopped", b.seconds)
    return cached_colgen_bound(store, sha256, allow_compute=False, timed=timed)


def with_gaps(runs: Sequence[Mapping[str, Any]], refs: dict[str, Reference]) -> list[RunRecord]:
    """Each static run as a record with ``gap`` (None unless ok and feasible), ``ref_kind`` and
    ``ref_value``."""
    out = []
    for r in map(RunRecord.of, runs):
        if r.kind != "static":
            continue
        ref = refs.get(r.instance_sha256)
        g = None
        if ref is not None and ref.value is not None and r.status == "ok" and r.feasible:
            g = gap(ref.value, r.objective)
        out.append(r.with_(gap=g, ref_kind=ref.kind if ref else "none", ref_value=ref.value if ref else None))
    return out


def published_distances(store: Store) -> dict[str, tuple[float, float]]:
    """sha256 -> (optimal distance, its reward) for instances whose ``best_known.json`` entry
    gives a published ``distance`` (CVRPLIB). On those instances the forced-service rewards
    dwarf the distance, so the objective gap hides routing quality; the distance gap shows it."""
    files: dict[str, dict] = {}
    out = {}
    for sha, info in store.instance_rows().items():
        folder = str(Path(info["path"]).parent)
        if folder not in files:
            files[folder] = _best_known_file(info["path"])
        entry = files[folder].get(info["name"])
        if (
            isinstance(entry, dict)
            and isinstance(entry.get("distance"), (int, float))
            and isinstance(entry.get("objective"), (int, float))
            and entry["distance"] > 0
        ):
            out[sha] = (float(entry["distance"]), float(entry["objective"]) + float(entry["distance"]))
    return out


def distance_gap_table(
    rows: Sequence[Mapping[str, Any]], published: dict[str, tuple[float, float]]
) -> list[dict[str, Any]]:
    """Per (instance, solver): median over seeds of (distance − published) / published, for runs
    that serve every task (same reward as the published solution); others count as 'partial'."""
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in rows:
        if r["instance_sha256"] in published and r["status"] == "ok" and r["feasible"]:
            groups[(r["instance_name"], label_of(r))].append(r)
    out = []
    for (name, solver), rs in sorted(groups.items()):
        dist, reward = published[rs[0]["instance_sha256"]]
        full = [r for r in rs if close(r["reward"], reward)]
        # distance_cost / instance distance_cost factor; CVRPLIB imports use factor 1
        gaps = [(r["distance_cost"] - dist) / dist for r in full]
        out.append(
            {
                "instance": name,
                "solver": solver,
                "published": dist,
                "runs": len(rs),
                "partial": len(rs) - len(full),
                "median_distance": float(np.median([r["distance_cost"] for r in full])) if full else None,
                "median_gap": float(np.median(gaps)) if gaps else None,
            }
        )
    return out


def _pct(xs: Sequence[float], q: float) -> float | None:
    return float(np.percentile(xs, q)) if len(xs) else None


def gap_table(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per (solver, n): job counts, median/p95 gap over feasible runs, and the share of jobs
    that ran (ok or error; refusals excluded) whose plan is within REL_TOL of the reference."""
    groups: dict[tuple[str, int], list[dict]] = defaultdict(list)
    for r in rows:
        groups[(label_of(r), r["n"])].append(r)
    table = []
    for (solver, n), rs in sorted(groups.items()):
        ran = [r for r in rs if r["status"] != "refused"]
        gaps = [r["gap"] for r in rs if r["gap"] is not None]
        kinds = defaultdict(int)
        for r in ran:
            kinds[r["ref_kind"]] += 1
        table.append(
            {
                "solver": solver,
                "n": n,
                "jobs": len(rs),
                "refused": len(rs) - len(ran),
                "errors": sum(r["status"] == "error" for r in rs),
                "infeasible": sum(r["status"] == "ok" and not r["feasible"] for r in rs),
                "median_gap": _pct(gaps, 50),
                "p95_gap": _pct(gaps, 95),
                "solved": (
                    sum(g is not None and g <= REL_TOL for g in (r["gap"] for r in ran)) / len(ran) if ran else None
                ),
                "ref_kinds": dict(kinds),
            }
        )
    return table


def _quality(per: dict[str, list[float]], label: str) -> tuple[bool, float, float]:
    g = per[label]
    return (not g, round(float(np.median(g)), 12) if g else 0.0, round(float(np.mean(g)), 12) if g else 0.0)


def _gaps_and_times(rows: Sequence[Mapping[str, Any]]) -> tuple[dict[str, list[float]], dict[str, float]]:
    per: dict[str, list[float]] = defaultdict(list)
    times: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        per.setdefault(label_of(r), [])
        if r["gap"] is not None:
            per[label_of(r)].append(r["gap"])
        if r["status"] == "ok" and r.get("runtime") is not None:
            times[label_of(r)].append(float(r["runtime"]))
    return per, {s: float(np.median(times[s])) if times[s] else math.inf for s in per}


def solver_order(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Solvers best first: by median gap over all their feasible runs, then mean gap (no gap:
    last); solvers tied on both, the faster first (median wall time), then by name."""
    per, time_of = _gaps_and_times(rows)
    return sorted(per, key=lambda s: (*_quality(per, s), time_of[s], s))


def solver_ranks(rows: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    """label -> rank in :func:`solver_order`, equal for solvers tied on median and mean gap
    (1, 1, 1, 4, ...): a tie in quality is shown as one, time only orders the tied rows."""
    per, _ = _gaps_and_times(rows)
    out: dict[str, int] = {}
    prev = None
    for i, s in enumerate(solver_order(rows), 1):
        q = _quality(per, s)
        if q != prev:
            rank, prev = i, q
        out[s] = rank
    return out


def integrity_failures(
    store: Store, runs: Sequence[Mapping[str, Any]] | None = None, refs: dict[str, Reference] | None = None
) -> list[str]:
    """What must never happen: infeasible plans, re-check mismatches, proven optima that
    disagree, and any run (or best_known.json entry) beating a proven optimum."""
    runs = store.runs() if runs is None else [RunRecord.of(r) for r in runs]
    refs = references(store, runs, bounds=False) if refs is None else refs
    out = []
    for r in runs:
        where = f"{r.instance_name} / {r.solver} / seed {r.seed}"
        if r.status == "ok" and r.feasible is False:
            out.append(f"{where}: infeasible plan")
        elif r.integrity:
            out.append(f"{where}: {r.integrity}")
    feasible: dict[str, list[RunRecord]] = defaultdict(list)
    for r in _feasible_static(runs):
        feasible[r.instance_sha256].append(r)
    proofs = {sha: [r for r in rs if r.optimal] for sha, rs in feasible.items()}
    proofs = {sha: ps for sha, ps in proofs.items() if ps}
    for sha, ref in refs.items():
        if ref.disagreement:
            out.append(f"{ref.name}: {ref.disagreement}")
        ps = proofs.get(sha)
        if not ps or ref.disagreement:
            continue
        opt = max(p.objective for p in ps)
        for r in feasible[sha]:
            if exceeds(r.objective, opt):
                out.append(
                    f"{ref.name}: {r.solver} seed {r.seed} objective {r.objective:.9g} "
                    f"beats the proven optimum {opt:.9g}"
                )
    for rs in feasible.values():  # a proven upper bound caps every feasible plan
        bounded = [r for r in rs if r.bound is not None]
        if not bounded:
            continue
        for b in sorted({r.bound for r in bounded}):
            above = [r for r in rs if exceeds(r.objective, b)]
            if not above:
                break  # looser bounds are not beaten either
            claim = next(r for r in bounded if r.bound == b)
            best = max(above, key=lambda r: r.objective)
            out.append(
                f"{claim.instance_name}: the bound {b:.9g} proved by {claim.solver} seed "
                f"{claim.seed} is below {len(above)} feasible plan(s), best {best.solver} "
                f"{best.objective:.9g}"
            )
    for sha, ref in refs.items():  # the column-generation bound caps every plan and episode
        if ref.kind != "colgen bound" or ref.value is None:
            continue
        above = [
            r
            for r in runs
            if r.instance_sha256 == sha and r.status == "ok" and r.feasible and exceeds(r.objective, ref.value)
        ]
        if above:
            best = max(above, key=lambda r: r.objective)
            out.append(
                f"{ref.name}: the upper bound {ref.value:.9g} ({ref.source}) is below {len(above)} "
                f"feasible plan(s) or episode(s), best {best.solver} {best.objective:.9g}"
            )
    for r in runs:  # the static optimum bounds every episode's return (DESIGN.md, noise off)
        ps = proofs.get(r.instance_sha256)
        ref = refs.get(r.instance_sha256)
        if r.kind == "dynamic" and r.status == "ok" and r.feasible and ps and ref and not ref.disagreement:
            opt = max(p.objective for p in ps)
            if exceeds(r.objective, opt):
                out.append(
                    f"{r.instance_name}: episode of {r.solver} seed {r.seed} returns "
                    f"{r.objective:.9g}, above the static optimum {opt:.9g}"
                )
    for sha, info in store.instance_rows().items():
        if sha not in proofs or refs.get(sha) is None or refs[sha].disagreement:
            continue
        entry = _best_known_file(info["path"]).get(info["name"])
        opt = max(p.objective for p in proofs[sha])
        if (
            isinstance(entry, dict)
            and isinstance(entry.get("objective"), (int, float))
            and exceeds(float(entry["objective"]), opt)
        ):
            out.append(f"{info['name']}: best_known.json {entry['objective']} beats the proven optimum {opt:.9g}")
    return out
