"""claims.md rows of Table 2, by the rules of :mod:`paper.stats`."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from paper import stats
from paper.table2.render import find, fmt
from paper.table2.spec import METRICS, PAPER


def _ours(r: Mapping[str, Any], metric: str) -> str:
    st = r.get(metric) or {}
    seeds = r.get("seeds", [])
    return (
        f"{fmt(st)} ({r.get('runs')} runs: {len(seeds)} seed{'s' if len(seeds) != 1 else ''} × "
        f"{r.get('instances')} instances)"
    )


def compare_claim(
    data,
    claim: str,
    set_name: str,
    a: str,
    b: str,
    metric: str,
    paper_sign: int,
    paper_text: str,
    *,
    equivalence: float | None = None,
) -> dict[str, Any]:
    """A claim "a − b has sign ``paper_sign``" (or, with ``equivalence``, "a matches b" within
    ± that share of b's mean). The independent unit is the seed (training seed of a learned
    arm, solver seed of GA / PSO): each seed's mean over the instances both rows ran is one
    value (:func:`paper.stats.per_seed_compare`); the 10 instances are a fixed set."""

    ra, rb = find(data, set_name, a), find(data, set_name, b)
    budget = data["budget"]
    missing = [x for x, r in ((a, ra), (b, rb)) if r is None or r.get("status") != "ok"]
    if missing:
        why = "; ".join(f"{x}: {(find(data, set_name, x) or {}).get('status', 'absent')}" for x in missing)
        return {
            "claim": claim,
            "paper": paper_text,
            "ours": f"— (budget {budget})",
            "verdict": "not testable",
            "reason": f"no runs to compare ({why})",
        }
    assert ra is not None and rb is not None

    def rows(r: Mapping[str, Any]) -> list[tuple[int, str, float]]:
        return [(int(v["seed"]), str(v["instance"]), v[metric]) for v in r["values"] if v.get(metric) is not None]

    v, why, iv, (ma, mb) = stats.per_seed_compare(
        rows(ra), rows(rb), higher_is_better=paper_sign > 0, equivalence=equivalence
    )
    if iv is None and v == stats.NOT_TESTABLE and "no common instances" in why:
        return {
            "claim": claim,
            "paper": paper_text,
            "ours": f"— (budget {budget})",
            "verdict": "not testable",
            "reason": "no common instances",
        }
    name = dict(METRICS)[metric]
    diff = (
        ""
        if iv is None
        else (
            f"; {name} difference of seed means {iv.diff:+.1f} [{iv.lo:+.1f}, {iv.hi:+.1f}] "
            f"({'90' if equivalence is not None else '95'} % CI)"
        )
    )
    ours = (
        f"{a} {_ours(ra, metric)} vs {b} {_ours(rb, metric)}; seed means {a} "
        f"[{', '.join(f'{x:.1f}' for x in ma)}], {b} [{', '.join(f'{x:.1f}' for x in mb)}]{diff}; "
        f"budget {budget}"
    )
    return {"claim": claim, "paper": paper_text, "ours": ours, "verdict": v, "reason": why}


def absolute_claim(data, claim: str, set_name: str, env: str, method: str, metric: str) -> dict[str, Any]:
    paper = PAPER[env][method][metric]
    paper_text = f"{paper[0]:g} ± {paper[1]:g}" if paper[1] is not None else f"{paper[0]:g}"
    r = find(data, set_name, method)
    if r is None or r.get("status") != "ok":
        return {
            "claim": claim,
            "paper": paper_text,
            "ours": f"— (budget {data['budget']})",
            "verdict": "not testable",
            "reason": f"{method}: {(r or {}).get('status', 'absent')}",
        }
    v, why = stats.absolute_verdict(r[metric]["mean"], paper[0])
    return {
        "claim": claim,
        "paper": paper_text,
        "ours": f"{_ours(r, metric)}; budget {data['budget']}",
        "verdict": v,
        "reason": why + " (on the instances calibrated so the baselines land within ±10 %)",
    }


def claim_rows(out_dir: str | Path) -> list[dict[str, Any]]:
    """claims.md rows from ``<out_dir>/table2.json``: keys claim, paper, ours, verdict, reason.
    Comparisons: per-seed means (:func:`compare_claim`), "matches" by equivalence;
    absolute figures by :func:`paper.stats.absolute_verdict`."""
    from mrta_opt.io import read_json

    data = read_json(Path(out_dir) / "table2.json")
    P = PAPER
    rows = []
    margin = stats.EQUIVALENCE_MARGIN
    # the paper: "surpasses GA and matches PSO" (263.5 vs 261.0): an equivalence claim
    rows.append(
        compare_claim(
            data,
            f"Env A: three-layer matches pso in total return (Table 2; equivalence within ±{100 * margin:.0f} %)",
            "paper-table2",
            "three-layer",
            "pso",
            "total",
            +1,
            f"{P['A']['three-layer']['total'][0]:g} vs {P['A']['pso']['total'][0]:g}",
            equivalence=margin,
        )
    )
    for b in ("ga", "auction", "sac-flat"):
        rows.append(
            compare_claim(
                data,
                f"Env A: three-layer beats {b} in total return (Table 2)",
                "paper-table2",
                "three-layer",
                b,
                "total",
                +1,
                f"{P['A']['three-layer']['total'][0]:g} vs {P['A'][b]['total'][0]:g}",
            )
        )
    for b in ("auction", "two-stage"):
        rows.append(
            compare_claim(
                data,
                f"Env B: three-layer beats {b} in total return (Table 2)",
                "paper-table2-dynamic",
                "three-layer",
                b,
                "total",
                +1,
                f"{P['B']['three-layer']['total'][0]:g} vs {P['B'][b]['total'][0]:g}",
            )
        )
    rows.append(
        absolute_claim(
            data, "Env A: three-layer total return (Table 2: 263.5)", "paper-table2", "A", "three-layer", "total"
        )
    )
    rows.append(
        absolute_claim(
            data,
            "Env B: three-layer total return (Table 2: 484.7)",
            "paper-table2-dynamic",
            "B",
            "three-layer",
            "total",
        )
    )
    rows.append(
        compare_claim(
            data,
            "Env B: two-stage has a higher dis cost than three-layer (Table 2)",
            "paper-table2-dynamic",
            "two-stage",
            "three-layer",
            "dis",
            +1,
            f"{P['B']['two-stage']['dis'][0]:g} vs {P['B']['three-layer']['dis'][0]:g}",
        )
    )
    return rows
