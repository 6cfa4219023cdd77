"""The table from the stored runs: one row per method and set (means and spreads by
:func:`paper.stats.mean_std`, gaps to the set's reference, latency)."""

from __future__ import annotations

import re
import statistics
from collections import defaultdict
from pathlib import Path
from typing import Any, Mapping, Sequence

from paper import stats
from paper.table2.arms import path_param
from paper.table2.spec import NCO_NOTE, PAPER, Method, SetSpec, Settings, canon


def _values(r, refs, spec: SetSpec, train_seed: int | None) -> dict[str, Any]:
    from mrta_opt.bench.gaps import gap

    ref = refs.get(r.instance_sha256)
    g = None
    if ref is not None and ref.value is not None and r.status == "ok" and r.feasible:
        g = gap(ref.value, r.objective)
    if spec.kind == "dynamic":
        lat = (r.metrics or {}).get("round_latencies_s") or []
        latency = float(statistics.median(lat)) if lat else None
    else:
        latency = r.runtime
    return {
        "instance": r.instance_name,
        "seed": r.seed if train_seed is None else train_seed,
        "total": r.objective,
        "return": r.reward - r.activation_cost,
        "dis": r.distance_cost,
        "gap": g,
        "ref_kind": ref.kind if ref else "none",
        "latency": latency,
        "runtime": r.runtime,
        "time_limit": r.time_limit,
    }


def mean_and_std(xs: Sequence[float]) -> dict[str, float | None]:
    """Mean and std of ``xs``: :func:`paper.stats.mean_std` at Table 2's ``ddof``
    (:data:`paper.stats.TABLE2_DDOF`); both None when empty."""
    m, sd, n = stats.mean_std(xs, ddof=stats.TABLE2_DDOF)
    return {"mean": m, "std": sd} if n else {"mean": None, "std": None}


def summarise(values: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Means, stds (over runs) and seed stds (over per-seed means) of one row's runs."""
    out: dict[str, Any] = {
        "runs": len(values),
        "seeds": sorted({v["seed"] for v in values}),
        "instances": len({v["instance"] for v in values}),
    }
    for key in ("total", "return", "dis", "gap"):
        xs = [v[key] for v in values if v[key] is not None]
        st = mean_and_std(xs)
        per_seed = defaultdict(list)
        for v in values:
            if v[key] is not None:
                per_seed[v["seed"]].append(v[key])
        st["seed_std"] = (
            stats.mean_std([statistics.fmean(x) for x in per_seed.values()], ddof=stats.TABLE2_DDOF)[1]
            if len(per_seed) > 1
            else None
        )
        out[key] = st
    lat = [v["latency"] for v in values if v["latency"] is not None]
    out["latency_s"] = float(statistics.median(lat)) if lat else None
    kinds: dict[str, int] = defaultdict(int)
    for v in values:
        kinds[v["ref_kind"]] += 1
    out["ref_kinds"] = dict(kinds)
    return out


def table(
    s: Settings, plan, store, full_db: Path | None, unavailable, db: Path, runs_dir: Path, root: Path
) -> dict[str, Any]:
    """table2.json's data: per set of ``plan`` one row per method, its reference and bound rows;
    paths in notes relative to ``root``."""
    from mrta_opt.bench.gaps import references, cached_colgen_bound
    from mrta_opt.bench.store import Store

    own_runs = store.runs()
    if s.colgen_limit > 0:  # the cheap relaxation bound of every instance first (references()
        # spends one budget on both, and the column generation would use it up)
        from mrta_opt.bench.gaps import cached_bound

        for _spec, refs, _, _ in plan:
            for ref in refs:
                cached_bound(store, ref.sha256)
    own_refs = references(
        store,
        own_runs,
        bounds=s.colgen_limit > 0,
        colgen_limit_s=s.colgen_limit,
        colgen_budget_s=s.colgen_budget,
        bound_budget_s=60.0 if s.colgen_limit > 0 else 0.0,
    )
    full_runs, full_refs = [], {}
    if full_db is not None:
        with Store(full_db, readonly=True) as full:
            full_runs = [r for r in full.runs() if r.instance_set in {p[0].name for p in plan if p[0].reused}]
            full_refs = references(full, full.runs(), bounds=False)
    sets_out = []
    for spec, refs, classical, learned in plan:
        names = {ref.name for ref in refs}
        shas = [ref.sha256 for ref in refs]
        use_full = spec.reused and full_db is not None
        refs_map = full_refs if use_full else own_refs
        rows = []

        for m in classical:
            rs = _select(full_runs if m.source == "full" else own_runs, spec, names, m)
            why = unavailable.get((spec.name, m.label + "|" + canon(m.params)))
            rows.append(_row(m.label, m.group, m, rs, refs_map, spec, None, why, m.note))
        for arm, ms, note in learned:
            if not ms:
                where = f"no finished checkpoint under {path_param(runs_dir / f'table2-{spec.env}' / arm, root)}"
                rows.append(
                    {
                        "method": arm,
                        "group": "learned",
                        "status": "not trained",
                        "note": "; ".join(x for x in (where, note) if x),
                    }
                )
                continue
            vals, errors, whys = [], [], []
            for m in ms:
                why = unavailable.get((spec.name, m.label + "|" + canon(m.params)))
                if why:
                    whys.append(why)
                    continue
                seed = int(m.note[4:])
                for r in _select(own_runs, spec, names, m):
                    if r.status == "ok" and r.feasible:
                        vals.append(_values(r, refs_map, spec, seed))
                    else:
                        errors.append(r)
            label = arm + ("" if spec.calibrated else " (Table 2 checkpoints)")
            rows.append(
                _finish(
                    label,
                    "learned",
                    vals,
                    errors,
                    whys,
                    "; ".join(x for x in (note, f"training seeds {', '.join(m.note[4:] for m in ms)}") if x),
                )
            )
        rows.append(_reference_row(spec, shas, refs_map, full_runs if use_full else own_runs))
        if spec.kind == "static" and not use_full:
            cg = []
            for sha in shas:
                b = cached_colgen_bound(store, sha, allow_compute=s.colgen_limit > 0, time_limit=s.colgen_limit)
                if b is not None:
                    cg.append(b[0])
            if cg:
                rows.append(
                    {
                        "method": "colgen bound",
                        "group": "exact",
                        "status": "ok",
                        "note": f"column-generation upper bound on {len(cg)}/{len(shas)} instances "
                        f"(≤ {s.colgen_limit:g} s each)",
                        "runs": len(cg),
                        "total": {**mean_and_std(cg), "seed_std": None},
                    }
                )
        sets_out.append(
            {
                "set": spec.name,
                "kind": spec.kind,
                "env": spec.env,
                "calibrated": spec.calibrated,
                "title": spec.title
                if spec.name not in s.sizes
                else f"{spec.name} (budget {s.name}: generated instances, n {s.sizes[spec.name][0]}, "
                f"m {s.sizes[spec.name][1]})",
                "instances": sorted(names),
                "source": ("reports/full/results.sqlite (reused) + " if use_full else "") + path_param(db, root),
                "rows": rows,
            }
        )
    from mrta_opt.bench.gaps import integrity_failures

    failures = integrity_failures(store, own_runs, own_refs)
    return {
        "format": "mrta-table2/1",
        "budget": s.name,
        "integrity_failures": failures,
        "settings": {k: (list(v) if isinstance(v, tuple) else v) for k, v in s.__dict__.items()},
        "sets": sets_out,
        "paper": PAPER,
    }


def _select(pool, spec: SetSpec, names: set[str], m: Method) -> list:
    """The stored runs of method ``m`` on the chosen instances of ``spec``."""
    return [
        r
        for r in pool
        if r.instance_set == spec.name
        and r.instance_name in names
        and r.kind == spec.kind
        and r.solver == m.solver
        and canon(r.params) == canon(m.params)
        and r.time_limit == m.time_limit
        and r.seed in m.seeds
    ]


def _row(label, group, m: Method, rs, refs_map, spec, train_seed, why, note) -> dict[str, Any]:
    if why:
        return {"method": label, "group": group, "status": "not available", "note": why}
    vals = [_values(r, refs_map, spec, train_seed) for r in rs if r.status == "ok" and r.feasible]
    errors = [r for r in rs if not (r.status == "ok" and r.feasible)]
    notes = [note] if note else []
    if m.solver in ("ga", "pso") and vals:
        capped = sum(1 for v in vals if v["runtime"] is not None and v["runtime"] > 0.9 * v["time_limit"])
        params = canon(m.params) if m.params else "§5.3 defaults"
        notes.append(
            f"{params}; "
            + ("every run finished its iteration budget" if not capped else f"{capped} runs stopped at the time limit")
        )
    if m.solver == "nco":
        notes.append(NCO_NOTE + ("" if spec.name == "paper-static" else ": not on this family"))
    if m.source == "full":
        notes.append("reports/full run")
    notes.append(f"{m.time_limit:g} s per {'solve' if spec.kind == 'static' else 'round'}")
    return _finish(label, group, vals, errors, [], "; ".join(notes))


def _finish(label, group, vals, errors, whys, note) -> dict[str, Any]:
    if not vals:
        status = (
            "not available"
            if whys
            else "refused"
            if errors and all(e.status == "refused" for e in errors)
            else "failed"
            if errors
            else "not run"
        )
        why = whys[0] if whys else (errors[0].error or errors[0].status) if errors else "no stored runs"
        return {"method": label, "group": group, "status": status, "note": f"{note}; {why}".strip("; ")}
    row = {"method": label, "group": group, "status": "ok", "note": note, **summarise(vals), "values": vals}
    if errors or whys:
        row["note"] += f"; {len(errors) + len(whys)} runs missing or failed"
    return row


def _reference_row(spec: SetSpec, shas, refs_map, runs) -> dict[str, Any]:
    """Per instance the reference value: a proven optimum (its plan's return and dis cost) or
    an upper bound (total return only)."""
    kinds: dict[str, int] = defaultdict(int)
    sources: set[str] = set()
    total, ret, dis = [], [], []
    timed = 0
    for sha in shas:
        ref = refs_map.get(sha)
        if ref is None or ref.value is None:
            continue
        kinds[ref.kind] += 1
        timed += "time-aware" in ref.source
        sources.add(re.sub(r"[;(].*", "", ref.source).strip())
        total.append(ref.value)
        if ref.kind in ("certified", "proven"):
            best = [
                r
                for r in runs
                if r.instance_sha256 == sha and r.kind == "static" and r.status == "ok" and r.feasible and r.optimal
            ]
            if best:
                b = max(best, key=lambda r: r.objective)
                ret.append(b.reward - b.activation_cost)
                dis.append(b.distance_cost)
    if not total:
        return {"method": "reference", "group": "exact", "status": "not run", "note": "no reference"}
    label = (
        "exact optimum"
        if set(kinds) <= {"certified", "proven"}
        else "upper bound"
        if set(kinds) <= {"colgen bound", "bound"}
        else "reference"
    )
    row = {
        "method": label,
        "group": "exact",
        "status": "ok",
        "runs": len(total),
        "ref_kinds": dict(kinds),
        "note": ", ".join(f"{k}: {v}" for k, v in sorted(kinds.items()))
        + f" ({'; '.join(sorted(sources))})"
        + (
            "; no column-generation bound within its time limit on these (no exact pricing round finished)"
            if "bound" in kinds
            else ""
        )
        + (
            (
                "; the static relaxation (arrivals ignored)"
                + (
                    f", or on {timed} the time-aware column generation (arrivals, horizon, active-robot limit kept),"
                    if timed
                    else ""
                )
                + " bounds every episode"
            )
            if spec.kind == "dynamic"
            else ""
        ),
        "total": {**mean_and_std(total), "seed_std": None},
    }
    if len(ret) == len(total):
        row["return"] = {**mean_and_std(ret), "seed_std": None}
        row["dis"] = {**mean_and_std(dis), "seed_std": None}
    return row
