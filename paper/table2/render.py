"""table2.md, table2.csv, table2.tex and table2.json from the table's data."""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path
from typing import Any, Mapping

from mrta_opt.io import write_atomic
from paper.table2.build import mean_and_std
from paper.table2.spec import CALIBRATED, METRICS, PAPER, PAPER_NAMES


def fmt(st: Mapping[str, Any] | None, pct: bool = False) -> str:
    if not st or st.get("mean") is None:
        return "—"
    f = 100.0 if pct else 1.0
    u = " %" if pct else ""
    txt = f"{f * st['mean']:.1f}" + (f" ± {f * st['std']:.1f}" if st.get("std") is not None else "") + u
    if st.get("seed_std") is not None:
        txt += f" (seeds ± {f * st['seed_std']:.1f})"
    return txt


def _paper_cell(env: str, method: str, metric: str) -> str:
    v = PAPER.get(env, {}).get(method, {}).get(metric)
    if v is None:
        return "N/A"
    return f"{v[0]:g}" + (f" ± {v[1]:g}" if v[1] is not None else "")


def find(data, set_name, method) -> dict[str, Any] | None:
    for st in data["sets"]:
        if st["set"] == set_name:
            for r in st["rows"]:
                if r["method"] == method:
                    return r
    return None


def calibration_rows(data) -> list[dict[str, Any]]:
    """Table 2's calibrated baseline figures against ours on the calibrated sets (solver /
    episode seed 0, the calibration's condition)."""
    out = []
    for env, set_name in (("A", "paper-table2"), ("B", "paper-table2-dynamic")):
        for method in CALIBRATED[env]:
            r = find(data, set_name, method)
            vals = [v for v in (r or {}).get("values", []) if v["seed"] == 0]
            for metric, name in METRICS:
                paper = PAPER[env][method][metric][0]
                xs = [v[metric] for v in vals]
                st = mean_and_std(xs)
                out.append(
                    {
                        "env": env,
                        "method": method,
                        "metric": name,
                        "paper": paper,
                        "ours": st["mean"],
                        "std": st["std"],
                        "n": len(xs),
                        "rel_error": None if st["mean"] is None else st["mean"] / paper - 1.0,
                    }
                )
    return out


def markdown(data, out: Path | None = None) -> str:
    """table2.md from ``data`` (table2.json); with ``out``, the distance-blind ceiling section
    (:mod:`paper.ceiling`, from ``out/ceiling.csv``) and the trained readings (:mod:`paper.readings`,
    from ``out/readings.csv``) follow paper-table2's table."""
    L = [
        "# Table 2, reproduced and extended",
        "",
        f"Built by `paper.table2.run` (budget `{data['budget']}`). Total return = the "
        "eq. 4 objective (rewards − activation − distance cost, recomputed by the evaluator / the "
        "episode replay); return = rewards − activation costs; dis cost = distance cost (the reading "
        "under which Table 2 adds up: instances/README.md). Mean ± std over every run of a row "
        '(instances × seeds, ddof 0); "seeds ±" is the std of the per-seed means (training seeds '
        "for learned arms, solver seeds for GA / PSO). Gap = (reference − total) / |reference| against "
        "the set's reference (`mrta_opt.bench.gaps`: a proven optimum, else the column-generation "
        "upper bound); latency = median seconds per solve (static) or per allocation round "
        "(episodes). Runs on 2 shared, loaded CPU cores.",
        "",
        f"Rebuild (resumable: stored runs are kept, a rewritten checkpoint is rerun): `.venv/bin/python -m "
        f"paper.table2 --budget {data['budget']} --out reports/paper`.",
        "",
    ]
    fails = data.get("integrity_failures") or []
    L += [
        f"Integrity (`mrta_opt.bench.gaps.integrity_failures` over this table's store: infeasible plans, "
        f"re-check mismatches, runs above a proven optimum or a bound): {len(fails)} failures."
        + "".join(f"\n- {f}" for f in fails[:10]),
        "",
    ]
    cal = calibration_rows(data)
    meta = data["settings"].get("meta_params") or {}
    how = (
        "GA (1000 generations × 50), PSO (1000 iterations × 50) and the auction at the paper's §5.3 settings"
        if not meta
        else f"GA / PSO at this budget's reduced settings {json.dumps(meta)} (not the calibration's §5.3 "
        "settings: the figures below do not test the calibration) and the auction"
    )
    L += [
        "## Calibration: Table 2's baseline figures against ours",
        "",
        f"{how} on `paper-table2`, the online auction on `paper-table2-dynamic`; solver / episode "
        "seed 0, as in the calibration (instances/README.md).",
        "",
        "| env | baseline | metric | Table 2 | ours | rel. error |",
        "|---|---|---|---|---|---|",
    ]
    for c in cal:
        ours = "—" if c["ours"] is None else f"{c['ours']:.1f} ± {c['std']:.1f}"
        err = "—" if c["rel_error"] is None else f"{100 * c['rel_error']:+.1f} %"
        L.append(f"| {c['env']} | {c['method']} | {c['metric']} | {c['paper']:g} | {ours} | {err} |")
    L += [""]
    for env, set_name in (("A", "paper-table2"), ("B", "paper-table2-dynamic")):
        L += [
            f"## Table 2, Env {env}: the paper against ours on `{set_name}`",
            "",
            "| method (paper's column) | total return: paper | ours | return: paper | ours | dis cost: paper | ours |",
            "|---|---|---|---|---|---|---|",
        ]
        shown = (
            ("three-layer", "sac-flat", "ga", "pso", "auction", "two-stage")
            if env == "A"
            else ("three-layer", "auction", "two-stage")
        )
        for method in shown:
            r = find(data, set_name, method)
            cells = []
            for metric, _ in METRICS:
                cells.append(_paper_cell(env, method, metric))
                cells.append(fmt(r.get(metric)) if r and r.get("status") == "ok" else (r["status"] if r else "N/A"))
            L.append(f"| {method} ({PAPER_NAMES[method]}) | " + " | ".join(cells) + " |")
        L.append("")
    for st in data["sets"]:
        L += [
            f"## {st['title']}",
            "",
            f"Instances: {len(st['instances'])}; rows from {st['source']}.",
            "",
            "| method | runs | total return | return | dis cost | gap | latency (s) | notes |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in st["rows"]:
            if r["status"] != "ok":
                L.append(f"| {r['method']} | — | {r['status']} | | | | | {r.get('note', '')} |")
                continue
            lat = "—" if r.get("latency_s") is None else f"{r['latency_s']:.3g}"
            gap = fmt(r.get("gap"), pct=True)
            n_gap = sum(1 for v in r.get("values", []) if v.get("gap") is not None)
            if gap != "—" and n_gap < r.get("runs", 0):
                gap += f" ({n_gap} of {r['runs']} runs have a reference)"
            L.append(
                f"| {r['method']} | {r.get('runs', '')} | {fmt(r.get('total'))} | {fmt(r.get('return'))} | "
                f"{fmt(r.get('dis'))} | {gap} | {lat} | {r.get('note', '')} |"
            )
        L.append("")
        if st["set"] == "paper-table2" and out is not None:
            from paper import ceiling, readings

            L += ceiling.markdown(Path(out))
            L += readings.markdown(Path(out))  # the readings as trained variants, when readings.csv exists
    return "\n".join(L)


def csv_text(data) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "set",
            "env",
            "method",
            "status",
            "runs",
            "seeds",
            "metric",
            "mean",
            "std",
            "seed_std",
            "paper",
            "paper_std",
            "latency_s",
            "note",
        ]
    )
    for st in data["sets"]:
        for r in st["rows"]:
            for metric in ("total", "return", "dis", "gap"):
                s = r.get(metric) or {}
                p = PAPER.get(st["env"], {}).get(r["method"], {}).get(metric) if st["calibrated"] else None
                w.writerow(
                    [
                        st["set"],
                        st["env"],
                        r["method"],
                        r["status"],
                        r.get("runs", ""),
                        " ".join(map(str, r.get("seeds", []))),
                        metric,
                        _num(s.get("mean")),
                        _num(s.get("std")),
                        _num(s.get("seed_std")),
                        "" if p is None else p[0],
                        "" if p is None or p[1] is None else p[1],
                        _num(r.get("latency_s")),
                        r.get("note", ""),
                    ]
                )
    return buf.getvalue()


def _num(x) -> str:
    return "" if x is None else f"{x:.6g}"


def _tex_escape(s: str) -> str:
    return re.sub(r"([&%$#_{}])", r"\\\1", s).replace("±", r"$\pm$").replace("−", "-").replace("×", r"$\times$")


def tex(data) -> str:
    out = []
    for st in data["sets"]:
        out += [
            f"% {st['title']}",
            r"\begin{tabular}{lrrrrr}",
            r"\hline",
            r"method & total return & return & dis cost & gap (\%) & latency (s) \\",
            r"\hline",
        ]
        for r in st["rows"]:
            if r["status"] != "ok":
                out.append(f"{_tex_escape(r['method'])} & \\multicolumn{{5}}{{l}}{{{_tex_escape(r['status'])}}} \\\\")
                continue
            lat = "--" if r.get("latency_s") is None else f"{r['latency_s']:.3g}"
            cells = [
                _tex_escape(fmt(r.get(k), pct=(k == "gap"))).replace("—", "--").replace(" %", "")
                for k in ("total", "return", "dis", "gap")
            ]
            out.append(f"{_tex_escape(r['method'])} & " + " & ".join(cells) + f" & {lat} \\\\")
        out += [r"\hline", r"\end{tabular}", ""]
    return "\n".join(out)


def write_outputs(data, out: Path) -> None:
    write_atomic(out / "table2.json", json.dumps(data, indent=1, allow_nan=False))
    write_atomic(out / "table2.md", markdown(data, out) + "\n")
    write_atomic(out / "table2.csv", csv_text(data))
    write_atomic(out / "table2.tex", tex(data))
