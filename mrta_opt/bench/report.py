"""``mrta report``: report.md, a self-contained index.html (figures embedded as data URIs) and
the PNG figures, written into a temporary folder and renamed into place."""

from __future__ import annotations

import base64
import html
import json
import os
import shutil
import tempfile
from collections import Counter
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from mrta_opt.bench import plots
from mrta_opt.bench.gaps import (Reference, distance_gap_table, gap, gap_table, integrity_failures,
                                 published_distances, references, solver_order, with_gaps)
from mrta_opt.bench.latency import latency_table
from mrta_opt.bench.store import Store
from mrta_opt.errors import InputError


@dataclass
class ReportData:
    db: str
    runs: list[dict[str, Any]]
    rows: list[dict[str, Any]]  # static runs with gaps
    refs: dict[str, Reference]
    gaps: list[dict[str, Any]]
    latency: list[dict[str, Any]]
    order: list[str]
    failures: list[str]
    episodes: list[dict[str, Any]]
    distance_gaps: list[dict[str, Any]]


def variant_labels(rows: list[dict[str, Any]]) -> None:
    """Name each solver variant apart when a store holds one solver at several time limits
    or parameter sets (``ga@1s``, ``ga{"pop_size":50}@5s``); a lone variant keeps the bare name."""
    variants: dict[str, set] = {}
    for r in rows:
        variants.setdefault(r["solver"], set()).add((json.dumps(r["params"], sort_keys=True), r["time_limit"]))
    for r in rows:
        vs = variants[r["solver"]]
        if len(vs) > 1:
            params = json.dumps(r["params"], sort_keys=True, separators=(",", ":"))
            multi_params = len({p for p, _ in vs}) > 1
            multi_tl = len({t for _, t in vs}) > 1
            r["solver"] = (r["solver"] + (params if multi_params else "")
                           + (f"@{r['time_limit']:g}s" if multi_tl else ""))


def collect(store: Store, *, bounds: bool = True, sets: Sequence[str] | None = None) -> ReportData:
    """Everything a report shows; ``sets`` limits it to runs on those instance sets (the
    references still use every stored run, so a best-known value is the best anywhere)."""
    all_runs = store.runs()
    runs = all_runs if not sets else [r for r in all_runs if r["instance_set"] in sets]
    if sets and not runs:
        raise InputError("--set", f"no runs on instance set(s) {', '.join(sets)} in {store.path}")
    refs = references(store, all_runs, bounds=bounds)
    shas = {r["instance_sha256"] for r in runs}
    refs = {sha: ref for sha, ref in refs.items() if sha in shas}
    rows = with_gaps(runs, refs)
    variant_labels(rows)
    return ReportData(db=str(store.path), runs=runs, rows=rows, refs=refs, gaps=gap_table(rows),
                      latency=latency_table(rows), order=solver_order(rows),
                      failures=integrity_failures(store, runs, refs),
                      episodes=[r for r in runs if r["kind"] == "dynamic"],
                      distance_gaps=distance_gap_table(rows, published_distances(store)))


# ---------------------------------------------------------------- tables
def _f(x: Any, fmt: str = "{:.3g}") -> str:
    if x is None:
        return "–"
    return fmt.format(x)


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.2f}%"


def ranking_rows(data: ReportData) -> tuple[list[str], list[list[str]]]:
    head = ["rank", "solver", "median gap", "p95 gap", "solved to ref.", "feasible runs", "refused",
            "errors", "infeasible", "median time (s)"]
    out = []
    for i, s in enumerate(data.order, 1):
        rs = [r for r in data.rows if r["solver"] == s]
        ran = [r for r in rs if r["status"] != "refused"]
        g = sorted(r["gap"] for r in rs if r["gap"] is not None)
        times = sorted(r["runtime"] for r in rs if r["status"] == "ok" and r["runtime"] is not None)
        out.append([str(i), s, _pct(float(np.median(g)) if g else None),
                    _pct(float(np.percentile(g, 95)) if g else None),
                    _pct(sum(x <= 1e-6 for x in g) / len(ran) if ran else None), str(len(g)),
                    str(len(rs) - len(ran)), str(sum(r["status"] == "error" for r in rs)),
                    str(sum(r["status"] == "ok" and not r["feasible"] for r in rs)),
                    _f(float(np.median(times)) if times else None)])
    return head, out


def gap_rows(data: ReportData) -> tuple[list[str], list[list[str]]]:
    head = ["solver", "n", "jobs", "median gap", "p95 gap", "solved to ref.", "refused", "errors",
            "infeasible", "reference kinds"]
    rank = {s: i for i, s in enumerate(data.order)}
    out = []
    for e in sorted(data.gaps, key=lambda e: (e["n"], rank.get(e["solver"], 99))):
        kinds = ", ".join(f"{k} {v}" for k, v in sorted(e["ref_kinds"].items()))
        out.append([e["solver"], str(e["n"]), str(e["jobs"]), _pct(e["median_gap"]), _pct(e["p95_gap"]),
                    _pct(e["solved"]), str(e["refused"]), str(e["errors"]), str(e["infeasible"]), kinds or "–"])
    return head, out


def latency_rows(data: ReportData) -> tuple[list[str], list[list[str]]]:
    head = ["solver", "n", "runs", "p50 (s)", "p95 (s)", "max (s)", "to 5% (s, median)", "reached 5%",
            "to 1% (s, median)", "reached 1%"]
    rank = {s: i for i, s in enumerate(data.order)}
    out = []
    for e in sorted(data.latency, key=lambda e: (e["n"], rank.get(e["solver"], 99))):
        out.append([e["solver"], str(e["n"]), str(e["runs"]), _f(e["p50"]), _f(e["p95"]), _f(e["max"]),
                    _f(e["ttt5_median"]), _pct(e["ttt5_share"]), _f(e["ttt1_median"]), _pct(e["ttt1_share"])])
    return head, out


def distance_gap_rows(data: ReportData) -> tuple[list[str], list[list[str]]]:
    head = ["instance", "solver", "published optimum", "median distance", "median distance gap", "runs",
            "runs not serving every task"]
    rank = {s: i for i, s in enumerate(data.order)}
    out = [[e["instance"], e["solver"], _f(e["published"], "{:.6g}"), _f(e["median_distance"], "{:.6g}"),
            _pct(e["median_gap"]), str(e["runs"]), str(e["partial"])]
           for e in sorted(data.distance_gaps, key=lambda e: (e["instance"], rank.get(e["solver"], 99)))]
    return head, out


def episode_rows(data: ReportData) -> tuple[list[str], list[list[str]]]:
    head = ["policy", "n", "episodes", "mean return", "median gap to static ref.", "tasks done",
            "round latency p50 (s)", "p95 (s)", "max (s)"]
    groups: dict[tuple[str, int], list[dict]] = {}
    for r in data.episodes:
        if r["status"] == "ok":
            groups.setdefault((r["solver"], r["n"]), []).append(r)
    out = []
    for (pol, n), rs in sorted(groups.items()):
        lat = [x for r in rs for x in (r["metrics"] or {}).get("round_latencies_s", [])]
        done = [(r["metrics"] or {}).get("tasks_completed") for r in rs]
        gaps, kinds = [], Counter()
        for r in rs:
            ref = data.refs.get(r["instance_sha256"])
            if ref is not None and ref.value is not None and r["feasible"]:
                gaps.append(gap(ref.value, r["objective"]))
                kinds[ref.kind] += 1
        gap_txt = (f"{_pct(float(np.median(gaps)))} ({', '.join(f'{k} {v}' for k, v in sorted(kinds.items()))})"
                   if gaps else "–")
        out.append([pol, str(n), str(len(rs)), _f(float(np.mean([r["objective"] for r in rs]))), gap_txt,
                    _f(float(np.mean([d for d in done if d is not None])) if any(d is not None for d in done) else None),
                    _f(float(np.percentile(lat, 50)) if lat else None),
                    _f(float(np.percentile(lat, 95)) if lat else None), _f(max(lat) if lat else None)])
    return head, out


def reference_rows(data: ReportData) -> tuple[list[str], list[list[str]]]:
    head = ["instance", "n", "m", "reference", "value", "source", "upper bound", "bound source",
            "ref. gap to bound"]
    sizes = {r["instance_sha256"]: (r["n"], r["m"]) for r in data.runs}
    out = []
    for ref in sorted(data.refs.values(), key=lambda r: (sizes.get(r.sha256, (0, 0)), r.name)):
        n, m = sizes.get(ref.sha256, ("?", "?"))
        bgap = gap(ref.bound, ref.value) if ref.bound is not None and ref.value is not None else None
        out.append([ref.name, str(n), str(m), ref.kind + (" (disagreement)" if ref.disagreement else ""),
                    _f(ref.value, "{:.6g}"), ref.source, _f(ref.bound, "{:.6g}"), ref.bound_source or "–",
                    _pct(bgap)])
    return head, out


def reference_counts(data: ReportData) -> Counter:
    return Counter(r.kind for r in data.refs.values())


def md_table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def text_table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Aligned plain-text table for the terminal."""
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)]
    fmt = lambda r: "  ".join(c.ljust(w) for c, w in zip(r, widths))  # noqa: E731
    return "\n".join([fmt(head), fmt(["-" * w for w in widths])] + [fmt(r) for r in rows])


def _html_table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    h = "".join(f"<th>{html.escape(c)}</th>" for c in head)
    b = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{b}</tbody></table>"


# ---------------------------------------------------------------- figures
def showcase_instance(data: ReportData) -> str | None:
    """The instance for anytime curves and route maps: the largest with a feasible plan from
    all solvers but at most one."""
    solvers: dict[str, set] = {}
    size: dict[str, int] = {}
    for r in data.rows:
        if r["status"] == "ok" and r["feasible"]:
            solvers.setdefault(r["instance_sha256"], set()).add(r["solver"])
            size[r["instance_sha256"]] = r["n"]
    if not solvers:
        return None
    most = max(len(v) for v in solvers.values())
    # the largest instance that (nearly) every solver took: a solver refusing big instances
    # should not pull the showcase down to the smallest size
    return max(solvers, key=lambda s: (len(solvers[s]) >= most - 1, size[s], len(solvers[s]), s))


def figures(store: Store, data: ReportData) -> dict[str, tuple[str, bytes]]:
    """file name -> (caption, PNG bytes)."""
    colours = plots.solver_colours(data.order)
    out: dict[str, tuple[str, bytes]] = {}
    if any(r["gap"] is not None for r in data.rows):
        out["gap.png"] = ("Optimality gap by solver and size (lower is better)",
                          plots.gap_plot(data.rows, data.order, colours))
    if data.latency:
        out["latency.png"] = ("Wall time per solve vs size (log scale)",
                              plots.latency_plot(data.latency, data.order, colours))
    sha = showcase_instance(data)
    if sha is not None:
        ref = data.refs.get(sha)
        rs = [r for r in data.rows if r["instance_sha256"] == sha]
        name = rs[0]["instance_name"]
        out["anytime.png"] = (f"Anytime curves on {name}",
                              plots.anytime_plot(rs, data.order, colours, name, ref.value if ref else None))
        ok = [r for r in rs if r["status"] == "ok" and r["feasible"]]
        out["routes.png"] = (f"Plans on {name}, one map per solver",
                             plots.routes_plot(store.instance(sha), ok, data.order))
    logged = [r for r in data.episodes if r["status"] == "ok" and (r["metrics"] or {}).get("events")]
    if logged:
        first = min(logged, key=lambda r: r["instance_name"])["instance_sha256"]
        eps = sorted((r for r in logged if r["instance_sha256"] == first), key=lambda r: (r["solver"], r["seed"]))
        seen: dict[str, list] = {}
        for r in eps:
            seen.setdefault(r["solver"], r["metrics"]["events"])  # one episode per policy
        out["timeline.png"] = (f"Robots' activity in one episode per policy on {eps[0]['instance_name']}",
                               plots.timeline_plot(list(seen.items()), eps[0]["instance_name"]))
    return out


# ---------------------------------------------------------------- writing
def render(store: Store, data: ReportData, title: str) -> dict[str, bytes]:
    figs = figures(store, data)
    kinds = reference_counts(data)
    kinds_line = ", ".join(f"{k}: {kinds[k]}" for k in ("certified", "proven", "best-known", "bound", "none")
                           if kinds[k]) or "no instances"
    n_status = Counter(r["status"] for r in data.runs)
    when = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    versions = sorted({json.dumps(r["versions"], sort_keys=True) for r in data.runs if r["versions"]})
    sections: list[tuple[str, str, Any]] = []  # (heading, kind, payload)
    from mrta_opt.bench.failures import error_lines  # solver errors: one line per distinct error
    sections.append(("Integrity", "list", data.failures + error_lines(data.runs)
                     or ["none: every plan feasible, exact solvers agree, no run beats a proven optimum, "
                         "no solver raised"]))
    sections.append(("Ranking (best first, by median gap over the instances each solver took)", "table",
                     ranking_rows(data)))
    sections.append(("Gap by solver and size", "table", gap_rows(data)))
    sections.append(("Latency by solver and size", "table", latency_rows(data)))
    if data.distance_gaps:
        sections.append(("Distance gap to published optima (CVRPLIB; forced service, so the objective "
                         "gap above is diluted by the rewards)", "table", distance_gap_rows(data)))
    if data.episodes:
        sections.append(("Dynamic episodes", "table", episode_rows(data)))
    sections.append(("References per instance", "table", reference_rows(data)))
    intro = [f"Results store: `{data.db}`; generated {when}.",
             f"{len(data.refs)} instances, {len(data.runs)} runs "
             f"({', '.join(f'{k} {v}' for k, v in sorted(n_status.items()))}).",
             f"Reference per instance: {kinds_line}. Gap = (reference − objective) / |reference|; "
             "certified = both exact solvers proved the same optimum; proven = one solver proved it; "
             "best-known = best feasible stored run or best_known.json; bound = relaxation upper bound.",
             f"Integrity failures: **{len(data.failures)}**."]

    md = [f"# {title}", ""] + [line + "  " for line in intro] + [""]
    body = [f"<h1>{html.escape(title)}</h1>"] + [f"<p>{_md_inline(line)}</p>" for line in intro]
    for heading, kind, payload in sections:
        md += [f"## {heading}", ""]
        body.append(f"<h2>{html.escape(heading)}</h2>")
        if kind == "list":
            md += [f"- {x}" for x in payload] + [""]
            cls = "bad" if heading == "Integrity" and (data.failures or error_lines(data.runs)) else "ok"
            body.append(f'<ul class="{cls}">' + "".join(f"<li>{html.escape(x)}</li>" for x in payload) + "</ul>")
        else:
            md += [md_table(*payload), ""]
            body.append(_html_table(*payload))
    md += ["## Figures", ""]
    body.append("<h2>Figures</h2>")
    for fname, (caption, png) in figs.items():
        md += [f"![{caption}]({fname})", ""]
        uri = "data:image/png;base64," + base64.b64encode(png).decode()
        body.append(f'<figure><img src="{uri}" alt="{html.escape(caption)}"><figcaption>'
                    f"{html.escape(caption)}</figcaption></figure>")
    md += ["## Package versions", ""] + [f"- `{v}`" for v in versions] + [""]
    body.append("<h2>Package versions</h2><ul>" + "".join(f"<li><code>{html.escape(v)}</code></li>"
                                                        for v in versions) + "</ul>")
    page = ("<!doctype html><html><head><meta charset='utf-8'><title>" + html.escape(title) +
            "</title><style>" + _CSS + "</style></head><body>" + "\n".join(body) + "</body></html>\n")
    files: dict[str, bytes] = {"report.md": "\n".join(md).encode(), "index.html": page.encode()}
    files.update({name: png for name, (_, png) in figs.items()})
    return files


def _md_inline(text: str) -> str:
    out = html.escape(text)
    parts = out.split("`")
    out = "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))
    parts = out.split("**")
    return "".join(f"<strong>{p}</strong>" if i % 2 else p for i, p in enumerate(parts))


_CSS = """body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:14px}th,td{border:1px solid #ccc;padding:3px 8px;
text-align:right}th{background:#f2f2f2}td:first-child,th:first-child{text-align:left}
ul.bad li{color:#b00}img{max-width:100%}figure{margin:1.5em 0}figcaption{color:#555;font-size:14px}"""


#: Always written by the report writer; every other file it writes is linked from report.md
#: (figures, their PDFs, table CSV/LaTeX), which is how an earlier report's files are told
#: from someone else's.
REPORT_FILES = ("report.md", "index.html")


def _linked_files(report_md: Path) -> set[str]:
    """Plain file names that ``report_md`` links to (``](name)``)."""
    import re

    try:
        with open(report_md, "rb") as fh:
            text = fh.read(64 * 2**20).decode("utf-8", errors="replace")
    except OSError:
        return set()
    return {t for t in re.findall(r"\]\(([^)\s]+)\)", text) if "/" not in t and "\\" not in t}


def report_target(out: str | os.PathLike) -> Path:
    """The folder a report at ``out`` is written to: ``out`` made absolute, or where it points
    when it is a symbolic link (the link itself is left as it is)."""
    path = Path(os.path.abspath(out))
    return path.resolve() if path.is_symlink() else path


def check_report_dir(out: str | os.PathLike, db: str | os.PathLike | None = None,
                     extra: Sequence[str] = ()) -> None:
    """InputError unless ``out`` is free, an empty folder or an earlier report: ``report.md``
    and nothing but regular files it links to, ``REPORT_FILES`` or names in ``extra`` (what
    is about to be written); always when the results store ``db`` lies inside ``out``."""
    target = report_target(out)
    if db is not None:
        store = Path(os.path.abspath(db)).resolve()
        if store == target or target in store.parents:
            raise InputError(str(out), f"holds the results store {db}: the report would replace it; "
                             "choose another --out")
    if target.exists() and not target.is_dir():
        raise InputError(str(out), "exists and is not a directory")
    if not target.is_dir():
        return
    entries = list(target.iterdir())
    if not entries:
        return
    if not (target / "report.md").is_file():
        raise InputError(str(out), "is a folder that holds no earlier report (no report.md); "
                         "choose a new or empty folder")
    known = set(REPORT_FILES) | set(extra) | _linked_files(target / "report.md")
    foreign = sorted(e.name for e in entries if e.is_symlink() or not e.is_file() or e.name not in known)
    if foreign:
        raise InputError(str(out), f"holds files the report does not write ({', '.join(foreign[:3])}"
                         f"{', ...' if len(foreign) > 3 else ''}), which replacing it would delete; "
                         "choose a new or empty folder")


def write_dir(out: Path, files: dict[str, bytes], db: str | os.PathLike | None = None) -> None:
    """Write ``files`` into a temp folder beside ``out`` and swap it into place, so a reader
    never sees a half-written report.

    Only an empty folder or an earlier report (``report.md`` and nothing but report files) is
    replaced: the swap deletes what stood at ``out``, so a mistyped ``--out`` must not take a
    file, the results store or someone's folder with it. A symbolic link at ``out`` stays and
    the report replaces the folder it points to.
    """
    check_report_dir(out, db, extra=list(files))
    target = report_target(out)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(str(out), f"cannot write here ({exc.strerror or exc})") from None
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    try:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        old = None
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
            os.rmdir(old)
            os.replace(target, old)
        os.chmod(tmp, 0o755)  # mkdtemp makes it private; a report is for reading
        os.replace(tmp, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_report(db: str | os.PathLike, out: str | os.PathLike, *, title: str = "mrta-opt benchmark report",
                 bounds: bool = True, sets: Sequence[str] | None = None) -> Path:
    """Read the store read-only (it must be an mrta-opt store of this schema) and write the
    report; relaxation bounds computed on the way are then cached in the store when it is
    writable, and simply not cached when it is not."""
    dbp = Path(db)
    check_report_dir(Path(out), dbp)  # before the (slow) bounds, not after
    if not dbp.is_file():
        raise InputError("--db", f"{dbp}: no such results store")
    with Store(dbp, readonly=True) as store:
        data = collect(store, bounds=bounds, sets=sets)
        files = render(store, data, title)
        pending = list(store.pending_bounds.values())
    out = Path(out)
    write_dir(out, files, dbp)
    if pending:
        _cache_bounds(dbp, pending)
    return out


def _cache_bounds(db: Path, rows: list[tuple]) -> None:
    import sqlite3

    try:
        with Store(db) as store:
            for row in rows:
                store.put_bound(*row[:5])
    except (InputError, sqlite3.Error, OSError):
        pass  # a read-only or busy store: the next report computes them again
